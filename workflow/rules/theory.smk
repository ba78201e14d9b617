# HCSt theory: Table 1 (frozen times against the paper) and the T/T0 figure.


rule table1:
    output:
        csv=report("results/tables/table1.csv", category="Theory",
                   caption="../report/table1.rst"),
        nc="results/tables/table1.nc",
    params:
        args=theory_args(),
    log:
        "logs/theory/table1.log",
    benchmark:
        "benchmarks/theory/table1.tsv"
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    shell:
        "{HCSFLOW} table1 {params.args} --out {output.csv} --netcdf {output.nc} > {log} 2>&1"


rule hcst_figure:
    output:
        png=report("results/figures/hcst_temperature.png", category="Theory",
                   caption="../report/hcst_temperature.rst"),
        svg="results/figures/hcst_temperature.svg",
        nc="results/theory/hcst_temperature.nc",
    params:
        args=theory_args(),
        t_end=config["theory"]["t_end"],
    log:
        "logs/theory/hcst_figure.log",
    benchmark:
        "benchmarks/theory/hcst_figure.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    shell:
        "{HCSFLOW} figure hcst {params.args} --t-end {params.t_end}"
        " --out {output.png} {output.svg} --netcdf {output.nc} > {log} 2>&1"
