# The shared initial particle state: one file per (phi, L*, study seed, replicate), read by
# every method, so DNS, CFD-DEM and KT-TFM start from the same particles.


rule initial_state:
    output:
        "results/initial/{state}.nc",
    params:
        state=lambda w: STATES[w.state],
    log:
        "logs/initial/{state}.log",
    benchmark:
        "benchmarks/initial/{state}.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=30,
    shell:
        "{HCSFLOW} initial --phi {params.state[0]} --box-length {params.state[1]}"
        " --seed {params.state[2]} --replicate {params.state[3]} --out {output} > {log} 2>&1"
