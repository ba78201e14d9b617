# Snakemake profile for a SLURM cluster (snakemake-executor-plugin-slurm, pinned in
# envs/requirements.lock). Run from the repository on a login node:
#
#     .venv/bin/snakemake --profile profiles/slurm --configfile config/paper.yaml
#
# Every job is one sbatch job. What each asks for comes from its rule, not from here:
#   - the simulation runs (rule `run`, workflow/rules/runs.smk) take threads, mem_mb, runtime
#     and gpu from the backend's estimate (`hcsflow estimate CONFIG` prints them;
#     hcsflow.backends.base.Estimate: runtime = 10 min + 3 x the expected wall time);
#   - the other rules (initial states, criteria, theory, figures) declare 1 thread and a fixed
#     mem_mb and runtime.
# The plugin turns them into `--cpus-per-task={threads} --mem={mem_mb} -t {runtime}` (minutes)
# and, for a DNS on `device: cuda` (gpu = 1), `--gpus=1`. `--set-resources run:runtime=600` or
# `--set-threads run=8` on the command line overrides a rule's value.
#
# Partition and account: without `slurm_partition` the jobs go to the cluster's default
# partition (the one `sinfo` marks with *); without `slurm_account` the plugin tries to guess
# it from `sacct` and otherwise submits without one. Where the cluster needs them, add
# `--default-resources slurm_partition=<partition> slurm_account=<account>` to the command
# (it replaces the fallbacks below, which no rule needs) or uncomment the two lines below.
# The GPU runs elsewhere: `--set-resources run:slurm_partition=<gpu partition>` (every run
# job), or `--slurm-partition-config <file>` (the plugin picks a partition per job).
# A cluster without an accounting database (no `sacct`): `--slurm-status-command squeue`.

executor: slurm
jobs: 100                      # SLURM jobs queued or running at once
max-jobs-per-timespan: 10/1s   # submissions, so as not to flood slurmctld
max-status-checks-per-second: 1
latency-wait: 60               # seconds to wait for outputs to show up on the shared filesystem
rerun-incomplete: true         # a job killed at its time limit is rerun, not trusted
retries: 0                     # a failed run keeps its work directory (see runs.smk): no blind retry
keep-going: true               # independent runs go on when one fails
printshellcmds: true
show-failed-logs: true
local-cores: 1                 # the `all` target only; every job with a command goes to SLURM

# For a rule that declares none of these (every rule of this workflow declares mem_mb and
# runtime, so these are a fallback only).
default-resources:
  mem_mb: 1000
  runtime: 30
  # slurm_partition: compute
  # slurm_account: my_project
