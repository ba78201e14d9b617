# Stability by the paper's criterion of each study's method, and L*_c per condition; L*_c(t*)
# under that rule and the fraction rule, the onset times and the fractions clustered. The
# options come from the config's `criteria` section and the study's overrides; every run file
# holds all spectrum variants, so `hcsflow criteria` can re-judge them without rerunning.


def criteria_args(wildcards):
    """Command-line options of `hcsflow criteria` from the study's resolved criteria."""
    c = STUDIES[wildcards.study]["criteria"]
    args = [
        "--t-end", c["t_end"], "--spectrum", c["spectrum"], "--momentum", c["momentum"],
        "--ratio-threshold", c["ratio_threshold"], "--time-rule", c["time_rule"],
        "--replicate-rule", c["replicate_rule"], "--dphi-threshold", c["dphi_threshold"],
        "--slope-window", c["slope_window"], "--fraction-threshold", c["fraction_threshold"],
        "--confidence", c["confidence"], "--bootstrap-samples", c["bootstrap_samples"],
        "--bootstrap-seed", c["bootstrap_seed"], "--growth-window", c["growth_window"],
    ]
    if c["count_initial"]:
        args.append("--count-initial")
    return " ".join(map(str, args))


rule stability:
    input:
        lambda w: run_files(STUDIES[w.study]),
    output:
        sizes=report("results/tables/" + study_table("{study}", "sizes"), category="Stability",
                     subcategory="{study}", caption="../report/stability.rst"),
        summary=report("results/tables/" + study_table("{study}", "summary"), category="Stability",
                       subcategory="{study}", caption="../report/critical_size.rst"),
        nc="results/tables/{study}_stability.nc",
        replicates="results/tables/{study}_replicates.csv",
        time=report("results/tables/" + study_table("{study}", "time"), category="Stability",
                    subcategory="{study}", caption="../report/critical_size_time_table.rst"),
        onsets="results/tables/{study}_onsets.csv",
        fractions="results/tables/{study}_fraction_clustered.csv",
    params:
        args=criteria_args,
    log:
        "logs/criteria/{study}.log",
    benchmark:
        "benchmarks/criteria/{study}.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    shell:
        "{HCSFLOW} criteria {input} {params.args} --sizes-csv {output.sizes}"
        " --summary-csv {output.summary} --replicates-csv {output.replicates}"
        " --netcdf {output.nc} --time-csv {output.time} --with-fraction-rule"
        " --onsets-csv {output.onsets} --fractions-csv {output.fractions} > {log} 2>&1"


rule methods_table:
    input:
        [f"results/tables/{name}_critical_size.csv" for name in STUDIES],
    output:
        csv=report("results/tables/methods.csv", category="Stability",
                   caption="../report/methods.rst"),
        md="results/tables/methods.md",
    log:
        "logs/tables/methods.log",
    benchmark:
        "benchmarks/tables/methods.tsv"
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    shell:
        "{HCSFLOW} methods-table --summaries {input} --out {output.csv}"
        " --markdown {output.md} > {log} 2>&1"
