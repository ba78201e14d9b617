# Helpers shared by every rule file: config validation, the hcsflow command, target lists.
import shlex
import sys

from snakemake.exceptions import WorkflowError
from snakemake.utils import validate

from hcsflow.config import SCHEMA_PATH, ConfigError, prepare_config

# Validate before any job (dry runs included): a bad value names its key, value and range.
try:
    _prepared = prepare_config(config)
except ConfigError as _err:
    raise WorkflowError(str(_err)) from None
config.clear()
config.update(_prepared)
validate(config, str(SCHEMA_PATH), set_default=True)

# The package's command line, with this interpreter, so no PATH or activation is needed.
HCSFLOW = f"{shlex.quote(sys.executable)} -m hcsflow"


def theory_args():
    """Command-line arguments of the theory rules, from the config's `theory` section."""
    th = config["theory"]
    return " ".join([
        "--phi", *map(str, th["phi"]),
        "--restitution", *map(str, th["restitution"]),
        "--re-t0", *map(str, th["re_t0"]),
        "--rho-star", str(th["rho_star"]),
        "--k-form", th["k_form"],
        "--eps-m", str(th["eps_m"]),
    ])


def theory_outputs():
    return [
        "results/tables/table1.csv",
        "results/tables/table1.nc",
        "results/figures/hcst_temperature.png",
        "results/figures/hcst_temperature.svg",
    ]


# ----------------------------------------------------------------------------------------------
# Studies, cases and paths: every path is made here, and every value a job needs comes from the
# prepared config (looked up by the wildcards), never parsed back out of a file name.
# ----------------------------------------------------------------------------------------------
from hcsflow.backends import BACKENDS
from hcsflow.config import exact_label, iter_cases, method_settings
from hcsflow.criteria.tables import study_table
from hcsflow.run import run_spec
from hcsflow.snapshot import final_state_path

STUDIES = {s["name"]: s for s in config["studies"]}
#: (study name, case label) -> the case (hcsflow.config.Case)
CASES = {(s["name"], c.label): c for s in config["studies"] for c in iter_cases(s)}

wildcard_constraints:
    method="|".join(BACKENDS),
    study="[A-Za-z0-9_-]+",
    case="phi[^/]+",
    state="phi[^/]+",
    replicate="[0-9]+",


def run_path(study, case, replicate):
    """The run file of one (study, case, replicate)."""
    return f"results/{case.run_stem(replicate)}.nc"


def state_label(phi, box_length, seed, replicate):
    """Name of the shared initial state of (phi, L*, study seed, replicate)."""
    return f"phi{exact_label(phi)}_L{exact_label(box_length)}_seed{seed}_rep{replicate}"


#: state label -> (phi, box_length, seed, replicate), for every state some run reads
STATES = {
    state_label(c.phi, c.box_length, STUDIES[name]["seed"], k): (
        c.phi, c.box_length, STUDIES[name]["seed"], k)
    for (name, _), c in CASES.items()
    for k in range(STUDIES[name]["replicates"])
}


def run_of(wildcards):
    """(study, case, replicate) of a run job."""
    return STUDIES[wildcards.study], CASES[(wildcards.study, wildcards.case)], int(
        wildcards.replicate)


def initial_for(wildcards):
    """Input function: the shared initial state a run reads."""
    study, case, k = run_of(wildcards)
    return f"results/initial/{state_label(case.phi, case.box_length, study['seed'], k)}.nc"


def spec_for(wildcards):
    """The run's JSON spec (hcsflow.run.run_spec): case and settings from the prepared config."""
    study, case, k = run_of(wildcards)
    fields = {"phi": case.phi, "restitution": case.restitution, "re_t0": case.re_t0,
              "box_length": case.box_length, "t_end": case.t_end, "rho_star": case.rho_star,
              "seed": study["seed"], "replicate": k}
    return run_spec(study["method"], fields, method_settings(config, study))


def estimate_for(wildcards):
    """The backend's estimate of what the run needs (hcsflow.backends.base.Estimate)."""
    from hcsflow.run import read_spec

    method, case, settings = read_spec(spec_for(wildcards))
    return BACKENDS[method].estimate(case, settings)


def run_files(study):
    """All run outputs of a study, one per (case, replicate)."""
    return [run_path(study, case, k) for case in iter_cases(study)
            for k in range(study["replicates"])]


def study_outputs():
    """Stability tables of every study in the config, and the methods side by side."""
    out = []
    for name in STUDIES:
        out += [f"results/tables/{study_table(name, 'sizes')}",
                f"results/tables/{study_table(name, 'summary')}"]
    return out + ["results/tables/methods.csv"]


# ----------------------------------------------------------------------------------------------
# Figures: what each shows, for the report's captions
# ----------------------------------------------------------------------------------------------
def _span(values):
    values = sorted(set(float(v) for v in values))
    return ", ".join(f"{v:g}" for v in values)


def studies_text(keep=lambda study: True):
    """One sentence per study a figure draws on: its sweep, replicates, t_end, grid and
    criterion, and how the paper ran the method (what is reduced)."""
    lines = []
    for study in config["studies"]:
        if not keep(study):
            continue
        backend = BACKENDS[study["method"]]
        settings = backend.settings_type.from_mapping(method_settings(config, study))
        crit = study["criteria"]
        lines.append(
            f"{backend.title} (study {study['name']}): phi {_span(study['phi'])}, "
            f"e {_span(study['restitution'])}, Re_T0 {_span(study['re_t0'])}, "
            f"L* {_span(study['box_length'])}; {study['replicates']} replicate(s) to "
            f"t* {study['t_end']:g}, {backend.resolution(settings)}; criterion: "
            f"{crit['replicate_rule']} replicate rule, {crit['time_rule']} at t* "
            f"{crit['t_end']:g}, {crit['spectrum']} spectra. The paper: "
            f"{backend.paper_setup}.")
    return " ".join(lines)


def _figure_studies():
    """The studies the figures draw: each condition (method, phi, e, Re_T0, rho*) once, from
    the first study that runs it, and only at the first study's rho* (a figure shows one
    density ratio); a later study of the same condition (a sensitivity study) or of another
    rho* (a gas-off limit) keeps its tables but is left out of the figures."""
    seen, keep = set(), []
    rho_star = None
    for name, study in STUDIES.items():
        cases = list(iter_cases(study))
        conditions = {(c.method, c.phi, c.restitution, c.re_t0, c.rho_star) for c in cases}
        rhos = {c.rho_star for c in cases}
        rho_star = next(iter(rhos)) if rho_star is None else rho_star
        if not conditions & seen and rhos == {rho_star}:
            keep.append(name)
        seen |= conditions
    return keep


def critical_size_tables():
    return [f"results/tables/{study_table(name, 'summary')}" for name in _figure_studies()]


def critical_size_time_tables():
    return [f"results/tables/{study_table(name, 'time')}" for name in STUDIES]


def stability_tables():
    return [f"results/tables/{study_table(name, 'sizes')}" for name in STUDIES]


#: (study, condition label) -> the run files of that condition, for the diagnostics figures
CONDITIONS = {}
for _study in config["studies"]:
    for _case in iter_cases(_study):
        CONDITIONS.setdefault((_study["name"], _case.condition), []).extend(
            run_path(_study, _case, k) for k in range(_study["replicates"]))


def final_state_of(run):
    """The final-state file beside a run file (hcsflow.snapshot.final_state_path)."""
    return str(final_state_path(run))


def snapshot_run(method):
    """The run whose last state stands for the method: its first study's first condition, at
    the largest box, replicate 0."""
    study = next(s for s in config["studies"] if s["method"] == method)
    first = next(iter_cases(study)).condition
    case = max((c for c in iter_cases(study) if c.condition == first), key=lambda c: c.box_length)
    return run_path(study, case, 0)


def fig3_has_data():
    """Fig. 3 draws the particle methods' onset times at the condition of figures.fig3: some
    DNS or CFD-DEM study must hold it (a KT-TFM-only config has no Fig. 3)."""
    fig = config["figures"]["fig3"]
    return any(s["method"] in ("dns", "cfd_dem") and fig["phi"] in s["phi"]
               and fig["restitution"] in s["restitution"] and fig["re_t0"] in s["re_t0"]
               for s in config["studies"])


def figure_outputs():
    """Every figure of the config's studies (Fig. 3 where it has data)."""
    out = ["results/figures/fig1_critical_size_phi.png", "results/figures/fig2_critical_size_re.png",
           "results/figures/linear_stability.png", "results/figures/critical_size_time.png"]
    if fig3_has_data():
        out.append("results/figures/fig3_onset_times.png")
    out += [f"results/figures/diagnostics/{study}/{condition}.png"
            for study, condition in CONDITIONS]
    out += [f"results/figures/snapshot_{m}.png"
            for m in sorted({s["method"] for s in config["studies"]})]
    return out
