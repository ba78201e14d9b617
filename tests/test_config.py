"""Config validation: every bad value is refused before any job, with the key named."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
import yaml

from hcsflow.config import ConfigError, check_value, iter_cases, load_config, prepare_config


def _study(**over):
    base = {"name": "s", "method": "cfd_dem", "phi": [0.2], "restitution": [0.9],
            "re_t0": [5], "box_length": [8]}
    base.update(over)
    return {"studies": [base]}


# (config, words the message must hold: the key, the value and the range)
BAD = [
    pytest.param(_study(phi=[0.6]), ["phi[0]", "0.6", "(0, 0.5)"], id="phi-high"),
    pytest.param(_study(phi=[0.0]), ["phi[0]", "0.0", "(0, 0.5)"], id="phi-zero"),
    pytest.param(_study(restitution=[1.2]), ["restitution[0]", "1.2", "(0, 1]"], id="e-high"),
    pytest.param(_study(restitution=[0]), ["restitution[0]", "0", "(0, 1]"], id="e-zero"),
    pytest.param(_study(box_length=[8, -2]), ["box_length[1]", "-2", "> 0"], id="box"),
    pytest.param(_study(rho_star=0), ["rho_star", "0", "> 0"], id="rho-star"),
    pytest.param(_study(t_end=-5), ["t_end", "-5", "> 0"], id="t-end"),
    # YAML 1.1 reads 1.0e12 (no exponent sign) as text
    pytest.param(yaml.safe_load("studies: [{name: s, method: tfm, phi: 0.2, restitution: 0.9, "
                                "re_t0: 1, box_length: 8, rho_star: 1.0e12}]"),
                 ["rho_star", "'1.0e12'", "as text", "1.0e+12"], id="yaml-exponent"),
    pytest.param(_study(method="lbm"), ["method", "lbm", "dns", "cfd_dem", "tfm"], id="method"),
    pytest.param(_study(restitutoin=[0.9]), ["restitutoin", "did you mean 'restitution'"],
                 id="misspelt-study-key"),
    pytest.param({"theroy": {}}, ["theroy", "did you mean 'theory'"], id="misspelt-top-key"),
    pytest.param({"theory": {"phi": [0.2, 0.55]}}, ["theory.phi[1]", "0.55", "(0, 0.5)"],
                 id="theory-phi"),
    pytest.param(_study(settings={"cell_size": -1}), ["settings.cell_size", "-1", "> 0"],
                 id="method-setting"),
    pytest.param(_study(settings={"resolution": 8}), ["settings", "resolution"],
                 id="setting-of-other-method"),
    # a CFD-DEM particle whose drag relaxes it within a few coupling steps (explicit drag)
    pytest.param(_study(rho_star=10, re_t0=[5, 0.1]),
                 ["studies[0]", "re_t0 = 0.1", "rho_star = 10", "1.27", "above 0.2"],
                 id="cfd-dem-drag-step"),
    pytest.param({"criteria": {"spectrum": "shell"}},
                 ["criteria.spectrum", "shell", "sum", "average", "floor", "axis"],
                 id="criteria-spectrum"),
    pytest.param({"criteria": {"dns": {"replicate_rule": "median"}}},
                 ["criteria.dns.replicate_rule", "median", "any", "mean"], id="criteria-rule"),
    pytest.param({"criteria": {"tfm": {"time_rule": "by_t_end"}}},
                 ["criteria.tfm.time_rule", "by_t_end", "at_t_end"], id="criteria-tfm-time"),
    pytest.param(_study(method="tfm", criteria={"time_rule": "by_t_end"}),
                 ["studies[0].criteria", "by_t_end", "does not apply", "tfm"],
                 id="study-criteria-tfm-time"),
    pytest.param(_study(criteria={"ratio_threshold": 0}),
                 ["studies[0]", "criteria.ratio_threshold", "0", "> 0"], id="study-threshold"),
]


@pytest.mark.parametrize(("config", "words"), BAD)
def test_bad_values_are_refused_with_key_value_and_range(config, words):
    with pytest.raises(ConfigError) as info:
        prepare_config(config)
    for word in words:
        assert word in str(info.value)


def test_defaults_are_filled_and_scalars_become_lists():
    cfg = prepare_config({"seed": 7, **_study(phi=0.2, box_length=[4, 6])})
    study = cfg["studies"][0]
    assert study["phi"] == [0.2]
    assert study["seed"] == 7 and study["replicates"] == 1 and study["rho_star"] == 1000.0
    assert study["t_end"] == 200.0
    assert cfg["theory"]["k_form"] == "mfix_exa"
    assert cfg["cfd_dem"]["dem_substeps"] == 20
    assert [c.box_length for c in iter_cases(study)] == [4.0, 6.0]


def test_cfd_dem_drag_step_takes_the_thermal_drag_into_account():
    """rho* 1, Re_T0 5 at phi 0.3: the mean drag alone is within the limit (0.18 of the
    relaxation time), with R_diss = 2.3 (1-phi) F it is not (0.398)."""
    prepare_config(_study(phi=[0.3], rho_star=1, re_t0=[5]))
    with pytest.raises(ConfigError, match="0.398 of a particle.s drag relaxation time"):
        prepare_config(_study(phi=[0.3], rho_star=1, re_t0=[5],
                              settings={"thermal_drag": "wylie", "kernel": "trilinear"}))


def test_criteria_are_the_papers_rules_with_study_overrides():
    cfg = prepare_config({"studies": [
        {**_study()["studies"][0], "name": "dem", "t_end": 50},
        {**_study(method="dns")["studies"][0], "name": "dns",
         "criteria": {"spectrum": "floor", "replicate_rule": "mean", "t_end": 40}},
        {**_study(method="tfm")["studies"][0], "name": "tfm"},
    ]})
    dem, dns, tfm = (s["criteria"] for s in cfg["studies"])
    assert (dem["time_rule"], dem["replicate_rule"], dem["spectrum"]) == ("by_t_end", "mean",
                                                                         "sum")
    assert dem["t_end"] == 50 and dem["ratio_threshold"] == 1.0 and not dem["count_initial"]
    assert (dns["spectrum"], dns["replicate_rule"], dns["t_end"]) == ("floor", "mean", 40)
    assert (tfm["time_rule"], tfm["replicate_rule"]) == ("at_t_end", "mean")
    assert tfm["dphi_threshold"] == 0.01 and tfm["slope_window"] == 10.0
    assert prepare_config(cfg)["studies"][1]["criteria"] == dns  # preparing twice changes nothing


def test_schema_choices_are_the_codes():
    from hcsflow.backends import BACKENDS
    from hcsflow.config import full_schema, load_schema
    from hcsflow.criteria import MOMENTUM_PARTS, REPLICATE_RULES, TIME_RULES
    from hcsflow.spectra import VARIANTS

    defs = load_schema()["$defs"]
    assert defs["spectrum_variant"]["enum"] == list(VARIANTS)
    assert defs["momentum_part"]["enum"] == list(MOMENTUM_PARTS)
    assert defs["time_rule"]["enum"] == list(TIME_RULES)
    assert defs["replicate_rule"]["enum"] == list(REPLICATE_RULES)
    method = full_schema()["properties"]["studies"]["items"]["properties"]["method"]
    assert method["enum"] == list(BACKENDS) == ["dns", "cfd_dem", "tfm"]
    defaults = prepare_config({})["criteria"]
    assert defaults["dns"] == {"time_rule": "by_t_end", "replicate_rule": "any"}
    assert defaults["cfd_dem"] == {"time_rule": "by_t_end", "replicate_rule": "mean"}
    assert defaults["tfm"] == {"time_rule": "at_t_end", "replicate_rule": "mean"}


def test_duplicate_study_names_are_refused():
    cfg = _study()
    cfg["studies"].append(dict(cfg["studies"][0]))
    with pytest.raises(ConfigError, match="unique"):
        prepare_config(cfg)


def test_default_config_is_valid(repo):
    cfg = load_config(repo / "config.yaml")
    assert cfg["theory"]["phi"] == [0.1, 0.2, 0.3]


SHIPPED_CONFIGS = sorted(p.name for p in (Path(__file__).parents[1] / "config").glob("*.yaml"))


@pytest.mark.parametrize("name", SHIPPED_CONFIGS)
def test_shipped_study_configs_are_valid(name, repo):
    """Every paper-scale and study config under ``config/`` passes the same checks as a run's
    (a broken one would otherwise be found hours into a sweep), and names at least one study."""
    cfg = load_config(repo / "config" / name)
    assert cfg["studies"], name


def test_check_value_uses_schema_ranges():
    assert check_value("phi", 0.3) == 0.3
    with pytest.raises(ConfigError, match=r"--phi = 0.5 .*\(0, 0.5\)"):
        check_value("phi", 0.5, "--phi")


@pytest.mark.parametrize(
    ("config", "words"),
    [BAD[0], BAD[7], BAD[8]],
)
def test_snakemake_dry_run_refuses_before_any_job(config, words, repo, python, tmp_path):
    cfgfile = tmp_path / "bad.yaml"
    cfgfile.write_text(yaml.safe_dump(config))
    proc = subprocess.run(
        [python, "-m", "snakemake", "-n", "--cores", "1", "-s", str(repo / "Snakefile"),
         "--directory", str(tmp_path), "--configfile", str(cfgfile)],
        capture_output=True, text=True, cwd=repo, timeout=300,
    )
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0
    for word in words:
        assert word in out
    assert not (tmp_path / "results").exists()


def test_cli_config_check_refuses(repo, python, tmp_path):
    cfgfile = tmp_path / "bad.yaml"
    cfgfile.write_text(yaml.safe_dump(_study(phi=[0.7])))
    proc = subprocess.run([python, "-m", "hcsflow", "config", "check", str(cfgfile)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "phi[0]" in proc.stderr and "0.7" in proc.stderr


def test_case_labels_keep_every_value_exactly():
    """Labels are the short form where it is exact and the exact form otherwise: values that
    agree to six figures get distinct cases, runs and initial states, and the case carries
    the value itself, not the label's."""
    from hcsflow.config import exact_label

    cfg = prepare_config({"studies": [{"name": "s", "method": "cfd_dem",
                                       "phi": [0.2, 0.2000001], "box_length": [8, 12.5],
                                       "restitution": [0.9], "re_t0": [5]}]})
    cases = list(iter_cases(cfg["studies"][0]))
    labels = [c.label for c in cases]
    assert labels == ["phi0.2_e0.9_re5_L8", "phi0.2_e0.9_re5_L12.5",
                      "phi0.2000001_e0.9_re5_L8", "phi0.2000001_e0.9_re5_L12.5"]
    assert cases[2].phi == 0.2000001
    for value in (0.1, 1 / 3, 1e-7, 123456.7, 20.0):
        assert float(exact_label(value)) == value


def test_repeated_sweep_values_are_refused():
    with pytest.raises(ConfigError, match=r"box_length.*same number"):
        prepare_config({"studies": [{"name": "s", "method": "cfd_dem", "box_length": [8, 8.0],
                                     "phi": [0.2], "restitution": [0.9], "re_t0": [5]}]})


def test_fraction_rule_is_a_config_option_everywhere_the_criteria_are():
    """replicate_rule: fraction in the criteria section, per method and per study; with a time
    rule that does not fit it, the config names the key before any job."""
    base = {"studies": [{"name": "a", "method": "cfd_dem", "phi": 0.2, "restitution": 0.9,
                         "re_t0": 5, "box_length": [6], "t_end": 5,
                         "criteria": {"replicate_rule": "fraction", "confidence": 0.8}}],
            "criteria": {"dns": {"replicate_rule": "fraction"}, "bootstrap_samples": 200}}
    cfg = prepare_config(base)
    crit = cfg["studies"][0]["criteria"]
    assert crit["replicate_rule"] == "fraction" and crit["confidence"] == 0.8
    assert crit["bootstrap_samples"] == 200 and crit["fraction_threshold"] == 0.5
    bad = {**base, "studies": [{**base["studies"][0],
                                "criteria": {"replicate_rule": "fraction",
                                             "time_rule": "at_t_end"}}]}
    with pytest.raises(ConfigError, match=r"studies\[0\].criteria.*time_rule = 'at_t_end'"):
        prepare_config(bad)
    with pytest.raises(ConfigError, match="confidence"):
        prepare_config({**base, "criteria": {"confidence": 1.5}})
