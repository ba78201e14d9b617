# The figures of the study (hcsflow.figures), each flagged for the report with a caption that
# states what it shows, the criterion, t_end, replicates, grid and what is reduced against the
# paper. Figs. 1-3 draw whatever conditions the studies hold (config key `figures`).


rule fig1_critical_size_phi:
    input:
        critical_size_tables(),
    output:
        png=report("results/figures/fig1_critical_size_phi.png", category="Figures",
                   caption="../report/fig1.rst"),
        svg="results/figures/fig1_critical_size_phi.svg",
        csv="results/figures/fig1_critical_size_phi.csv",
    params:
        fig=config["figures"]["fig1"],
        caption=lambda w: studies_text(lambda s: config["figures"]["fig1"]["re_t0"] in s["re_t0"]),
    log:
        "logs/figures/fig1.log",
    benchmark:
        "benchmarks/figures/fig1.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    shell:
        "{HCSFLOW} figure critical-size --summaries {input} --kind phi"
        " --re-t0 {params.fig[re_t0]} --restitution {params.fig[restitution]}"
        " --out {output.png} {output.svg} --data {output.csv} > {log} 2>&1"


rule linear_stability:
    input:
        critical_size_tables(),
    output:
        png=report("results/figures/linear_stability.png", category="Figures",
                   caption="../report/linear_stability.rst"),
        svg="results/figures/linear_stability.svg",
        nc="results/figures/linear_stability.nc",
    params:
        fig=config["figures"]["fig1"],
        theory=config["figures"]["stability"],
    log:
        "logs/figures/linear_stability.log",
    benchmark:
        "benchmarks/figures/linear_stability.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    shell:
        "{HCSFLOW} figure stability --summaries {input}"
        " --re-t0 {params.fig[re_t0]} --restitution {params.fig[restitution]}"
        " --t-star {params.theory[t_star]} --rho-star {params.theory[rho_star]}"
        " --gas {params.theory[gas]} --out {output.png} {output.svg} --data {output.nc}"
        " > {log} 2>&1"


rule fig2_critical_size_re:
    input:
        critical_size_tables(),
    output:
        png=report("results/figures/fig2_critical_size_re.png", category="Figures",
                   caption="../report/fig2.rst"),
        svg="results/figures/fig2_critical_size_re.svg",
        csv="results/figures/fig2_critical_size_re.csv",
    params:
        fig=config["figures"]["fig2"],
        caption=lambda w: studies_text(
            lambda s: set(s["phi"]) & set(config["figures"]["fig2"]["phi"])),
    log:
        "logs/figures/fig2.log",
    benchmark:
        "benchmarks/figures/fig2.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    shell:
        "{HCSFLOW} figure critical-size --summaries {input} --kind re"
        " --phi {params.fig[phi]} --restitution {params.fig[restitution]}"
        " --out {output.png} {output.svg} --data {output.csv} > {log} 2>&1"


rule critical_size_time:
    input:
        critical_size_time_tables(),
    output:
        png=report("results/figures/critical_size_time.png", category="Figures",
                   caption="../report/critical_size_time.rst"),
        svg="results/figures/critical_size_time.svg",
        csv="results/figures/critical_size_time.csv",
    params:
        caption=lambda w: studies_text(),
    log:
        "logs/figures/critical_size_time.log",
    benchmark:
        "benchmarks/figures/critical_size_time.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    shell:
        "{HCSFLOW} figure critical-size-time --tables {input}"
        " --out {output.png} {output.svg} --data {output.csv} > {log} 2>&1"


rule fig3_onset_times:
    input:
        stability_tables(),
    output:
        png=report("results/figures/fig3_onset_times.png", category="Figures",
                   caption="../report/fig3.rst"),
        svg="results/figures/fig3_onset_times.svg",
        csv="results/figures/fig3_onset_times.csv",
    params:
        fig=config["figures"]["fig3"],
        caption=lambda w: studies_text(
            lambda s: s["method"] in ("dns", "cfd_dem")
            and config["figures"]["fig3"]["phi"] in s["phi"]),
    log:
        "logs/figures/fig3.log",
    benchmark:
        "benchmarks/figures/fig3.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    shell:
        "{HCSFLOW} figure onset-times --sizes {input} --phi {params.fig[phi]}"
        " --restitution {params.fig[restitution]} --re-t0 {params.fig[re_t0]}"
        " --out {output.png} {output.svg} --data {output.csv} > {log} 2>&1"


rule diagnostics:
    input:
        lambda w: CONDITIONS[(w.study, w.condition)],
    output:
        png=report("results/figures/diagnostics/{study}/{condition}.png",
                   category="Diagnostics", subcategory="{study}",
                   caption="../report/diagnostics.rst"),
        svg="results/figures/diagnostics/{study}/{condition}.svg",
        nc="results/figures/diagnostics/{study}/{condition}.nc",
    params:
        caption=lambda w: studies_text(lambda s: s["name"] == w.study),
        t_end=lambda w: STUDIES[w.study]["criteria"]["t_end"],
        growth_window=lambda w: STUDIES[w.study]["criteria"]["growth_window"],
    log:
        "logs/figures/diagnostics/{study}/{condition}.log",
    benchmark:
        "benchmarks/figures/diagnostics/{study}/{condition}.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    shell:
        "{HCSFLOW} figure diagnostics --runs {input} --out {output.png} {output.svg}"
        " --data {output.nc} --t-end {params.t_end} --growth-window {params.growth_window}"
        " > {log} 2>&1"


rule snapshot:
    input:
        lambda w: final_state_of(snapshot_run(w.method)),
    output:
        png=report("results/figures/snapshot_{method}.png", category="3D pictures",
                   caption="../report/snapshot.rst"),
        vtk=directory("results/figures/snapshot_{method}_vtk"),
    params:
        radius=config["figures"]["snapshot_radius"],
        # .vtp for particles, .vti for a field (the kind of the method's final state)
        vtk_name=lambda w: "state." + {"particles": "vtp", "field": "vti"}[
            BACKENDS[w.method].state_kind],
        caption=lambda w: studies_text(lambda s: s["method"] == w.method),
    log:
        "logs/figures/snapshot_{method}.log",
    benchmark:
        "benchmarks/figures/snapshot_{method}.tsv"
    threads: 1
    resources:
        mem_mb=4000,
        runtime=10,
    shell:
        "mkdir -p {output.vtk} && {HCSFLOW} figure snapshot --state {input}"
        " --radius {params.radius} --out {output.png} --vtk {output.vtk}/{params.vtk_name}"
        " > {log} 2>&1"
