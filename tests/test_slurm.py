"""The workflow on a real SLURM cluster: a one-node cluster on localhost (Debian's slurm-wlm and
munge, installed with apt-get where missing) with its own configuration, key, sockets, state,
spool and logs in a temporary directory, runs a tiny study through the project's profile
(``snakemake --profile profiles/slurm``, i.e. snakemake-executor-plugin-slurm: sbatch, one
``srun`` job step per job, status by ``squeue``), which must give the same tables, byte for
byte, as a local run (``--cores 2``) of the same config. Every daemon is stopped by its process
id when the module ends, however it ends.

The cluster (slurm 22.05 in Debian 12): ``SlurmctldHost=localhost``, one node ``localhost`` with
the CPUs and memory ``slurmd -C`` finds, one default partition, ``select/cons_tres`` with cores
and memory as consumables (so each job's ``--cpus-per-task`` and ``--mem`` are checked against
the node), ``proctrack/linuxproc``, ``task/none``, no cgroups, no accounting database (so the
test passes ``--slurm-status-command squeue``; ``MinJobAge`` keeps finished jobs visible to it),
``MpiDefault=none``. Its configuration is found through ``SLURM_CONF``; the slurm-jobstep plugin
(0.6.1) removes every ``SLURM_*`` variable but the job's ids from the environment of the ``srun``
it starts inside each job, ``SLURM_CONF`` included, so on a cluster whose ``slurm.conf`` is not
at ``/etc/slurm/slurm.conf`` (or ``/run/slurm/conf``, configless) that ``srun`` finds no
configuration. Rather than write either machine-wide path, the test puts a two-line ``srun``
first in the jobs' ``PATH`` that sets ``SLURM_CONF`` again and executes Debian's ``srun``.
"""

from __future__ import annotations

import atexit
import os
import re
import shutil
import signal
import socket
import subprocess
import time
from pathlib import Path

import psutil
import pytest
import yaml

from tests.markers import needs_liggghts, needs_openfoam

pytestmark = [pytest.mark.slurm]

#: what the test needs of each package: (executables, Debian package)
PACKAGES = {
    "slurm-wlm": ("slurmctld", "slurmd", "sbatch", "srun", "squeue", "scancel", "sinfo",
                  "scontrol"),
    "munge": ("munged",),
}
SBIN = ("/usr/sbin", "/sbin")

#: The tiny studies: CFD-DEM and KT-TFM at phi 0.2, L* 7, one replicate (they share the initial
#: state), a fraction of t* 1 each: one initial state, two runs, two stability tables.
TINY = {
    "seed": 3,
    "studies": [
        {"name": "tfm_tiny", "method": "tfm", "phi": 0.2, "restitution": 0.9, "re_t0": 5,
         "box_length": [7], "replicates": 1, "t_end": 0.5,
         "settings": {"output_interval": 0.25}},
        {"name": "dem_tiny", "method": "cfd_dem", "phi": 0.2, "restitution": 0.9, "re_t0": 5,
         "box_length": [7], "replicates": 1, "t_end": 1.0},
    ],
}
TABLES = ("stability.csv", "critical_size.csv", "replicates.csv", "stability.nc")
#: the parts of the workflow a run needs, where present (the package is imported from the
#: repository)
WORKFLOW = ("Snakefile", "config.yaml", "config", "workflow", "templates")


def _which(name: str) -> str | None:
    path = os.pathsep.join([os.environ.get("PATH", ""), *SBIN])
    return shutil.which(name, path=path)


def _missing_packages() -> list[str]:
    return [pkg for pkg, exes in PACKAGES.items() if any(_which(e) is None for e in exes)]


def _install_packages() -> None:
    """Install slurm-wlm and munge with apt-get (as scripts/install_system_packages.sh does;
    the test runs as root, which slurmd needs)."""
    missing = _missing_packages()
    if not missing:
        return
    if shutil.which("apt-get") is None:
        pytest.skip(f"needs Debian's {' and '.join(missing)}, and apt-get is not available")
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    for cmd in (["apt-get", "update", "-qq"],
                ["apt-get", "install", "-y", "-qq", "--no-install-recommends", *missing]):
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=900)
        assert proc.returncode == 0, f"{' '.join(cmd)} failed:\n{proc.stdout}{proc.stderr}"
    assert not _missing_packages(), f"{missing} installed, but {_missing_packages()} missing"


def _free_ports(n: int) -> list[int]:
    socks = []
    try:
        for _ in range(n):
            s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            s.bind(("127.0.0.1", 0))
            socks.append(s)
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


def _clean_env() -> dict[str, str]:
    """This process's environment without any SLURM settings (e.g. of an enclosing job)."""
    return {k: v for k, v in os.environ.items()
            if not k.startswith(("SLURM_", "SBATCH_", "SRUN_", "SALLOC_"))}


def _node_line() -> str:
    """``NodeName=localhost`` with the CPUs, sockets, cores and memory slurmd finds here."""
    proc = subprocess.run([_which("slurmd"), "-C"], capture_output=True, text=True,
                          env=_clean_env(), timeout=60)
    assert proc.returncode == 0, proc.stderr
    line = next(ln for ln in proc.stdout.splitlines() if ln.startswith("NodeName="))
    hardware = [kv for kv in line.split() if not kv.startswith("NodeName=")]
    return " ".join(["NodeName=localhost", "NodeAddr=127.0.0.1", *hardware, "State=UNKNOWN"])


def _slurm_conf(root: Path, munge_socket: Path, ports: list[int]) -> str:
    return "\n".join([
        "ClusterName=hcsflowtest",
        "SlurmctldHost=localhost",
        f"SlurmctldPort={ports[0]}",
        f"SlurmdPort={ports[1]}",
        "SlurmUser=root",
        "AuthType=auth/munge",
        "CredType=cred/munge",
        f"AuthInfo=socket={munge_socket}",
        f"StateSaveLocation={root / 'state'}",
        f"SlurmdSpoolDir={root / 'spool'}",
        f"SlurmctldPidFile={root / 'slurmctld.pid'}",
        f"SlurmdPidFile={root / 'slurmd.pid'}",
        f"SlurmctldLogFile={root / 'log/slurmctld.log'}",
        f"SlurmdLogFile={root / 'log/slurmd.log'}",
        f"PlugStackConfig={root / 'plugstack.conf'}",
        "ProctrackType=proctrack/linuxproc",
        "TaskPlugin=task/none",
        "JobAcctGatherType=jobacct_gather/none",
        "AccountingStorageType=accounting_storage/none",
        "JobCompType=jobcomp/none",
        "SchedulerType=sched/backfill",
        "SelectType=select/cons_tres",
        "SelectTypeParameters=CR_Core_Memory",
        "MpiDefault=none",
        "ReturnToService=2",
        "MinJobAge=600",  # finished jobs stay visible to squeue (the status command) for 10 min
        "KillWait=5",
        "InactiveLimit=0",
        _node_line(),
        "PartitionName=hcsflow Nodes=localhost Default=YES MaxTime=INFINITE State=UP",
        "",
    ])


class Cluster:
    """The daemons of the one-node cluster, started in ``root`` and stopped by their ids."""

    def __init__(self, root: Path):
        self.root = root
        self.conf = root / "slurm.conf"
        self.bin = root / "bin"
        self.log = root / "log"
        self.procs: list[tuple[str, subprocess.Popen]] = []
        self.env = dict(_clean_env(), SLURM_CONF=str(self.conf))

    # --- start ---------------------------------------------------------------------------
    def start(self) -> None:
        for sub in ("state", "spool", "log", "bin"):
            (self.root / sub).mkdir()
        munge = self.root / "munge"
        munge.mkdir(mode=0o755)  # munged wants its socket's directory open to all
        os.chmod(munge, 0o755)
        key = munge / "munge.key"
        key.write_bytes(os.urandom(1024))
        os.chmod(key, 0o600)
        sock = munge / "socket"
        assert len(str(sock)) < 100, f"munge socket path too long for AF_UNIX: {sock}"
        (self.root / "plugstack.conf").write_text("")
        self.conf.write_text(_slurm_conf(self.root, sock, _free_ports(2)))
        srun = self.bin / "srun"
        srun.write_text(f"#!/bin/sh\nSLURM_CONF='{self.conf}' exec '{_which('srun')}' \"$@\"\n")
        srun.chmod(0o755)

        # -F: foreground (the process id is the daemon's); -f: go on although the pytest
        # directories above are not open to all (munged's check for a shared socket)
        self._spawn("munged", [_which("munged"), "-F", "-f", f"--socket={sock}",
                               f"--key-file={key}", f"--pid-file={munge / 'munged.pid'}",
                               f"--seed-file={munge / 'munged.seed'}",
                               f"--log-file={munge / 'munged.log'}", "--num-threads=4"])
        self._wait(lambda: sock.exists(), "munged to create its socket", 30)
        self._spawn("slurmctld", [_which("slurmctld"), "-D", "-f", str(self.conf)])
        self._spawn("slurmd", [_which("slurmd"), "-D", "-N", "localhost", "-f", str(self.conf)])
        self._wait(lambda: self.node_state() == "idle", "the node to be idle", 90)

    def _spawn(self, name: str, cmd: list[str]) -> None:
        out = open(self.log / f"{name}.out", "w")  # noqa: SIM115 (the daemon writes to it)
        try:
            proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=self.env,
                                    stdin=subprocess.DEVNULL)
        finally:
            out.close()
        self.procs.append((name, proc))

    def _wait(self, ready, what: str, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while not ready():
            for name, proc in self.procs:
                assert proc.poll() is None, f"{name} exited ({proc.returncode}):\n{self.logs()}"
            assert time.monotonic() < deadline, f"waited {timeout} s for {what}:\n{self.logs()}"
            time.sleep(0.25)

    # --- use -------------------------------------------------------------------------------
    def command(self, *args: str, timeout: float = 60) -> subprocess.CompletedProcess:
        return subprocess.run([_which(args[0]), *args[1:]], capture_output=True, text=True,
                              env=self.env, timeout=timeout)

    def node_state(self) -> str:
        proc = self.command("sinfo", "-h", "-N", "-n", "localhost", "-o", "%T")
        return proc.stdout.strip() if proc.returncode == 0 else ""

    def job(self, job_id: str) -> dict[str, str]:
        """``scontrol show job`` of a job (finished jobs stay for MinJobAge) as a dict."""
        proc = self.command("scontrol", "-o", "show", "job", job_id)
        assert proc.returncode == 0, proc.stderr
        return dict(kv.split("=", 1) for kv in proc.stdout.split() if "=" in kv)

    def snakemake_env(self) -> dict[str, str]:
        return dict(self.env, PATH=os.pathsep.join([str(self.bin), self.env.get("PATH", "")]))

    def logs(self) -> str:
        texts = []
        for path in sorted([*self.log.glob("*"), self.root / "munge/munged.log"]):
            if path.is_file():
                texts.append(f"--- {path.name}\n" + path.read_text(errors="replace")[-2000:])
        return "\n".join(texts)

    # --- stop ------------------------------------------------------------------------------
    def stop(self) -> None:
        """Cancel what is left in the queue, wait for it, then stop slurmd, slurmctld and
        munged (SIGTERM, SIGKILL after 30 s), each by its process id; idempotent."""
        if self._alive("slurmctld"):
            states = "PENDING,RUNNING,CONFIGURING,COMPLETING,SUSPENDED"
            listed = self.command("squeue", "-h", "-o", "%i", "-t", states)
            ids = listed.stdout.split() if listed.returncode == 0 else []
            if ids:
                self.command("scancel", *ids)
                deadline = time.monotonic() + 60
                while time.monotonic() < deadline:
                    left = self.command("squeue", "-h", "-o", "%i", "-t", states)
                    if left.returncode != 0 or not left.stdout.split():
                        break
                    time.sleep(0.5)
        self._stop_job_steps()
        for _name, proc in reversed(self.procs):
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
                try:
                    proc.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait(timeout=30)

    def _alive(self, name: str) -> bool:
        return any(n == name and p.poll() is None for n, p in self.procs)

    def _stop_job_steps(self) -> None:
        """The slurmstepd of this cluster's jobs (each listens on a socket in its spool
        directory) end with their jobs; wait for them, and end any left by its id."""
        spool = str(self.root / "spool") + os.sep

        def ours():
            found = []
            for p in psutil.process_iter(["name"]):
                try:
                    if p.info["name"] == "slurmstepd" and p.status() != psutil.STATUS_ZOMBIE \
                            and any(str(c.laddr).startswith(spool)
                                    for c in p.net_connections(kind="unix")):
                        found.append(p)
                except (psutil.NoSuchProcess, psutil.AccessDenied):
                    continue
            return found

        _gone, alive = psutil.wait_procs(ours(), timeout=10)
        left = []
        for p in alive:  # a step left over (slurmctld gone before the job): it and its tasks
            try:
                left += [*p.children(recursive=True), p]
            except psutil.NoSuchProcess:
                continue
        for p in left:
            try:
                p.kill()
            except psutil.NoSuchProcess:
                continue
        psutil.wait_procs(left, timeout=10)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    if os.geteuid() != 0:
        pytest.fail("slurmd must run as root: it starts each job step as the job's user")
    _install_packages()
    c = Cluster(tmp_path_factory.mktemp("slurm"))
    atexit.register(c.stop)  # also where pytest is interrupted before its finalizers run
    on_term = signal.getsignal(signal.SIGTERM)
    if on_term == signal.SIG_DFL:  # SIGTERM to pytest ends it through this finalizer too

        def _terminated(signum, frame):
            raise KeyboardInterrupt(f"signal {signum}")

        signal.signal(signal.SIGTERM, _terminated)
    try:
        c.start()
        yield c
    finally:
        c.stop()
        signal.signal(signal.SIGTERM, on_term)
        atexit.unregister(c.stop)
        left = [f"{n} ({p.pid})" for n, p in c.procs if p.poll() is None]
        assert not left, f"daemons still running: {left}"


@pytest.fixture(scope="module")
def source(repo, tmp_path_factory) -> Path:
    """A copy of the workflow, so that both runs read the same rules."""
    src = tmp_path_factory.mktemp("workflow")
    for name in WORKFLOW:
        path = repo / name
        if not path.exists():
            continue
        if path.is_dir():
            shutil.copytree(path, src / name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(path, src / name)
    (src / "tiny.yaml").write_text(yaml.safe_dump(TINY))
    return src


def _targets() -> list[str]:
    return [f"results/tables/{s['name']}_{t}" for s in TINY["studies"] for t in TABLES[:2]]


def _snakemake(python, source: Path, wd: Path, *args: str, env=None, timeout=600):
    wd.mkdir()
    return subprocess.run(
        [python, "-m", "snakemake", *_targets(), "-s", str(source / "Snakefile"),
         "--directory", str(wd), "--configfile", str(source / "tiny.yaml"), *args],
        cwd=wd, env=env, capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def local_run(python, source, tmp_path_factory) -> Path:
    """The same studies on this machine (``--cores 2``)."""
    wd = tmp_path_factory.mktemp("local") / "wd"
    proc = _snakemake(python, source, wd, "--cores", "2", "--keep-going")
    wd.joinpath("snakemake.out").write_text(proc.stdout + proc.stderr)
    return wd


@pytest.fixture(scope="module")
def slurm_run(repo, python, source, cluster, tmp_path_factory):
    """The same studies through the profile, every job an sbatch job of the cluster: the
    work directory, Snakemake's output and its SLURM job ids."""
    wd = tmp_path_factory.mktemp("cluster") / "wd"
    proc = _snakemake(
        python, source, wd, "--profile", str(repo / "profiles/slurm"),
        "--slurm-status-command", "squeue",  # no slurmdbd here, so no sacct
        "--slurm-init-seconds-before-status-checks", "2",
        "--slurm-keep-successful-logs",
        env=cluster.snakemake_env())
    out = proc.stdout + proc.stderr
    wd.joinpath("snakemake.out").write_text(out)
    return wd, out, re.findall(r"has been submitted with SLURM jobid (\d+)", out)


def _same_tables(study: str, local: Path, slurm: Path) -> None:
    for table in TABLES:
        rel = f"results/tables/{study}_{table}"
        assert (local / rel).exists(), (local / "snakemake.out").read_text()[-3000:]
        assert (slurm / rel).exists(), (slurm / "snakemake.out").read_text()[-3000:]
        assert (slurm / rel).read_bytes() == (local / rel).read_bytes(), rel


def _slurm_job(cluster, slurm_run, rule: str, wildcards: str) -> dict[str, str]:
    """The SLURM record of the job of ``rule`` (its plugin log directory ``wildcards``), after
    checking that it was a batch job of this cluster with one job step (the jobstep plugin's
    srun)."""
    wd, out, ids = slurm_run
    logs = sorted((wd / ".snakemake/slurm_logs" / f"rule_{rule}" / wildcards).glob("*.log"))
    assert len(logs) == 1, (rule, wildcards, logs, out[-3000:])
    slurm_id = logs[0].stem
    assert slurm_id in ids, (rule, slurm_id, ids)
    slurmd_log = (cluster.log / "slurmd.log").read_text()
    assert f"Launching batch job {slurm_id} " in slurmd_log, (rule, slurmd_log[-2000:])
    assert f"launch task StepId={slurm_id}.0 " in slurmd_log, (rule, slurmd_log[-2000:])
    return cluster.job(slurm_id)


def _declared(out: str, study: str) -> dict[str, int]:
    """runtime and mem_mb of the study's run job as Snakemake printed them (from the rule:
    the backend's estimate)."""
    for block in re.findall(r"\nrule run:\n(.*?)\n\s*\n", out, flags=re.S):
        if f"study={study}," in block:
            return {k: int(v) for k, v in re.findall(r"\b(runtime|mem_mb)=(\d+)", block)}
    raise AssertionError(f"no run job of {study} in Snakemake's output")


def _time_limit(minutes: int) -> str:
    return f"{minutes // 60:02d}:{minutes % 60:02d}:00"


def _check_study_ran_on_slurm(cluster, slurm_run, study: str, method: str) -> None:
    """Every job of the study completed on the cluster; the run job asked for the runtime and
    memory its rule declares, in the default partition."""
    initial = _slurm_job(cluster, slurm_run, "initial_state", "phi0.2_L7_seed3_rep0")
    assert initial["JobState"] == "COMPLETED", initial
    run = _slurm_job(cluster, slurm_run, "run", f"{method}_{study}_phi0.2_e0.9_re5_L7_0")
    declared = _declared(slurm_run[1], study)
    assert run["TimeLimit"] == _time_limit(declared["runtime"]), (run, declared)
    assert run["MinMemoryNode"] == f"{declared['mem_mb']}M", (run, declared)
    assert run["Partition"] == "hcsflow", run
    assert run["JobState"] == "COMPLETED", run
    stability = _slurm_job(cluster, slurm_run, "stability", study)
    assert stability["JobState"] == "COMPLETED", stability


@needs_openfoam
def test_tfm_study_on_slurm_gives_the_local_tables(cluster, local_run, slurm_run):
    _check_study_ran_on_slurm(cluster, slurm_run, "tfm_tiny", "tfm")
    _same_tables("tfm_tiny", local_run, slurm_run[0])


@needs_liggghts
def test_cfd_dem_study_on_slurm_gives_the_local_tables(cluster, local_run, slurm_run):
    # the one-rank worker runs without the job step's SLURM_* variables (supervisor.py): with
    # them, Open MPI took it for a rank started by srun and MPI_Init aborted without PMI
    _check_study_ran_on_slurm(cluster, slurm_run, "dem_tiny", "cfd_dem")
    _same_tables("dem_tiny", local_run, slurm_run[0])
