# CFD-DEM runs: LIGGGHTS coupled in-process to the periodic gas solver, one job per
# (case, replicate). A failed run keeps <output>.work/ (logs, checkpoint); rerunning resumes.


def cfd_dem_args(wildcards):
    study = study_of(wildcards)
    s = method_settings(study)
    args = [
        "--re-t0", wildcards.re_t0, "--rho-star", study["rho_star"], "--t-end", study["t_end"],
        "--seed", study["seed"], "--replicate", wildcards.replicate,
        "--dem-substeps", s["dem_substeps"], "--cell-size", s["cell_size"], "--skin", s["skin"],
        "--drift-interval", s["drift_interval"], "--output-interval", s["output_interval"],
        "--snapshot-interval", s["snapshot_interval"],
        "--checkpoint-minutes", s["checkpoint_minutes"], "--coll-fraction", s["coll_fraction"],
        "--thermal-drag", s["thermal_drag"], "--k-form", s["k_form"], "--eps-m", s["eps_m"],
    ]
    if not s["gas_advection"]:
        args.append("--no-gas-advection")
    return " ".join(map(str, args))


rule run_cfd_dem:
    input:
        initial_for,
    output:
        "results/runs/cfd_dem/{study}/" + CASE_PATTERN + "/rep{replicate}.nc",
    params:
        args=cfd_dem_args,
    log:
        "logs/runs/cfd_dem/{study}/" + CASE_PATTERN + "/rep{replicate}.log",
    benchmark:
        "benchmarks/runs/cfd_dem/{study}/" + CASE_PATTERN + "/rep{replicate}.tsv"
    # LIGGGHTS runs on `threads` MPI ranks (mpirun -np); raise it for large boxes, e.g.
    # `--set-threads run_cfd_dem=8` on a cluster
    threads: 1
    resources:
        mem_mb=4000,
        runtime=240,
    conda:
        ENV
    shell:
        "{HCSFLOW} run cfd-dem --phi {wildcards.phi} --restitution {wildcards.restitution}"
        " --box-length {wildcards.box_length} --initial {input} --out {output} {params.args}"
        " --np {threads}"
        " > {log} 2>&1"
