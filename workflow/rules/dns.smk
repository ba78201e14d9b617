# Particle-resolved DNS (D3Q19 TRT lattice Boltzmann with moving spheres): one run per
# (study, case, replicate). Needs the shared initial state; resumes from its checkpoint
# (<output>.ckpt.npz) when a job is restarted. A CUDA run asks for one GPU.


def dns_settings(wildcards):
    return method_settings(study_of(wildcards))


def dns_args(wildcards):
    s = dns_settings(wildcards)
    return (f"--resolution {s['resolution']} --magic {s['magic']} --device {s['device']}"
            f" --dtype {s['dtype']} --velocity-scale {s['velocity_scale']}"
            f" --output-interval {s['output_interval']} --lub-cutoff {s['lub_cutoff']}"
            f" --epsilon {s['epsilon']} --drift-interval {s['drift_interval']}"
            + ("" if s["galilean_correction"] else " --no-galilean-correction"))


def dns_gpus(wildcards):
    return 1 if dns_settings(wildcards)["device"] == "cuda" else 0


def dns_runtime(wildcards):
    # minutes: ~2e6 node updates/s per CPU core measured for the full coupled step
    s = dns_settings(wildcards)
    study = study_of(wildcards)
    nodes = (float(wildcards.box_length) * s["resolution"]) ** 3
    steps = study["t_end"] * s["resolution"] / 0.03
    rate = 2e8 if s["device"] == "cuda" else 2e6
    return int(30 + 3 * nodes * steps / rate / 60)


rule dns_run:
    input:
        initial=initial_for,
    output:
        "results/runs/dns/{study}/" + CASE_PATTERN + "/rep{replicate}.nc",
    params:
        settings=dns_args,
        t_end=lambda wc: study_of(wc)["t_end"],
        rho_star=lambda wc: study_of(wc)["rho_star"],
        seed=lambda wc: study_of(wc)["seed"],
    log:
        "logs/runs/dns/{study}/" + CASE_PATTERN + "/rep{replicate}.log",
    benchmark:
        "benchmarks/runs/dns/{study}/" + CASE_PATTERN + "/rep{replicate}.tsv"
    threads: 2
    resources:
        mem_mb=4000,
        runtime=dns_runtime,
        gpu=dns_gpus,
    conda:
        ENV
    shell:
        "NUMBA_NUM_THREADS={threads} {HCSFLOW} run dns --phi {wildcards.phi}"
        " --restitution {wildcards.restitution} --re-t0 {wildcards.re_t0}"
        " --box-length {wildcards.box_length} --t-end {params.t_end}"
        " --rho-star {params.rho_star} --seed {params.seed} --replicate {wildcards.replicate}"
        " --initial {input.initial} {params.settings} --out {output} > {log} 2>&1"
