# One simulation run per (study, case, replicate), whatever the method: the method's backend
# (hcsflow.backends.BACKENDS) runs the case and settings of the prepared config, passed as one
# JSON spec, from the shared initial state. Threads, memory, runtime and GPUs come from the
# backend's estimate. A failed run keeps its work directory and solver log beside the output
# (<out>.work/ for CFD-DEM, the hidden OpenFOAM case and <out>.solver.log for the TFM, the
# checkpoint <out>.ckpt.npz for the DNS); running snakemake again resumes it.


rule run:
    input:
        initial=initial_for,
    output:
        run="results/runs/{method}/{study}/{case}/rep{replicate}.nc",
        # the last particle state or solids field, for the 3D pictures and ParaView
        state="results/runs/{method}/{study}/{case}/rep{replicate}.final.nc",
    params:
        spec=spec_for,
    log:
        "logs/runs/{method}/{study}/{case}/rep{replicate}.log",
    benchmark:
        "benchmarks/runs/{method}/{study}/{case}/rep{replicate}.tsv"
    # a cluster can give a run more (e.g. `--set-threads run=8` for LIGGGHTS' MPI ranks)
    threads: lambda wildcards: estimate_for(wildcards).threads
    resources:
        mem_mb=lambda wildcards: estimate_for(wildcards).mem_mb,
        runtime=lambda wildcards: estimate_for(wildcards).runtime,
        gpu=lambda wildcards: estimate_for(wildcards).gpus,
    shell:
        "NUMBA_NUM_THREADS={threads} {HCSFLOW} run-case --spec {params.spec:q}"
        " --initial {input.initial} --out {output.run} --threads {threads} > {log} 2>&1"
