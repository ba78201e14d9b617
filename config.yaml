# Default study: runs end to end on a laptop with `snakemake --cores 2`.
# Every key, its range and its default are described in workflow/schemas/config.schema.yaml;
# `hcsflow config check config.yaml --show` prints this file with all defaults filled in.

# Study seed: replicate k of a case uses a seed derived from this seed and k.
seed: 2026

# HCSt theory, Table 1 and the T/T0 figure: the paper's 18 conditions.
theory:
  phi: [0.1, 0.2, 0.3]
  restitution: [0.9, 0.8]
  re_t0: [5, 10, 30]
  rho_star: 1000.0
  k_form: mfix_exa     # K(phi) of R_diss: mfix_exa (reproduces Table 1) or mfix
  eps_m: 0.01          # lubrication cut-off in R0(phi)
  t_end: 1000.0        # last t* of the figure

# Sweeps of simulation runs (one method each), small enough for a laptop (`make run` within 20
# minutes on 2 cores). The CFD-DEM at one of the paper's conditions at the paper's decision time
# (phi 0.3, e 0.8, t* 200) with 5 replicates (the paper: 10), at Re_T0 5 and 10 for Fig. 2, the
# sizes bracketing L*_c; the KT-TFM at the same conditions (2 replicates; the paper: 1 run per
# size); the DNS only as a small demonstration (t* 10, far below the paper's 200).
# config/paper.yaml is the paper's study; `hcsflow estimate CONFIG` prints the cost of either.
studies:
  - name: cfd_dem_re5
    method: cfd_dem
    phi: [0.3]
    restitution: [0.8]
    re_t0: [5]
    box_length: [8, 10, 12, 16]
    replicates: 5
    t_end: 200
  - name: cfd_dem_re10
    method: cfd_dem
    phi: [0.3]
    restitution: [0.8]
    re_t0: [10]
    box_length: [10, 12, 16]
    replicates: 5
    t_end: 200
  - name: tfm_phi03_e08
    method: tfm
    phi: [0.3]
    restitution: [0.8]
    re_t0: [5, 10]
    box_length: [8, 12, 16]
    replicates: 2
    t_end: 200
  - name: dns_small
    method: dns
    phi: [0.3]
    restitution: [0.8]
    re_t0: [5]
    box_length: [4, 6]
    replicates: 2
    t_end: 10          # far below the paper's 200, so that it finishes in minutes
    settings: {resolution: 8}

# What the figures show (the paper's: Fig. 1 e 0.9 and 0.8 at Re_T0 5; Fig. 3 phi 0.3, e 0.9, Re_T0 5).
# The default studies hold phi 0.3, e 0.8 only, so the figures show that.
figures:
  fig1: {re_t0: 5, restitution: [0.8]}
  fig2: {phi: [0.3], restitution: [0.8]}
  fig3: {phi: 0.3, restitution: 0.8, re_t0: 5}

# Numerical settings per method (every key: workflow/schemas/config.schema.yaml).
cfd_dem:
  dem_substeps: 20       # dt_dem = dt_coll/20 (paper)
  kernel: gaussian       # particle-gas kernel of a width in d, independent of the grid
  kernel_width: 1.0      # its FWHM in d; with 1-d cells: the rule's choice, docs/cfd_dem.md
  cell_size: 1.0         # gas grid, in d
  drift_interval: 1.0    # t* between removals of the mean momentum
  output_interval: 0.5   # t* between T and spectra outputs

# How stability is decided (defaults: the paper's rule per method; every key in the schema).
# Every run file holds all spectrum variants, so `hcsflow criteria` re-judges runs without
# rerunning them; see docs/criteria.md.
criteria:
  spectrum: sum          # shell sums over round(|n|) = m; floor | average | axis are variants
  # the fraction rule of the L*_c(t*) tables (tables/<study>_critical_size_time.csv):
  fraction_threshold: 0.5   # unstable when half the replicates have clustered by t*
  confidence: 0.9           # level of its bootstrap interval (and of the growth-rate intervals)
  growth_window: 50         # t* of the growth-rate fit of R1 and P1 after t*_vv
  dns: {time_rule: by_t_end, replicate_rule: any}       # any replicate reaches R1/R2 >= 1
  cfd_dem: {time_rule: by_t_end, replicate_rule: mean}  # mean(R1)/mean(R2) reaches 1
  tfm: {replicate_rule: mean}                           # dphi_max > 1% and rising at t_end
