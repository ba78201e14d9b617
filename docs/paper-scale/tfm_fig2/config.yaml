# Issue 27 step 4: the paper's KT-TFM (GTSH) rows of Fig. 2 at the paper's scale, run here
# (docs/paper-scale/): phi 0.2 and 0.3; e 0.9 and 0.8; Re_T0 10 and 30 (the paper: "results at
# Re_T0 = 30 are comparable to their granular KT analogue"); one run per size to t* 200 on
# cells of 1 d from the shared particle state filtered onto the grid (Gaussian, FWHM 4 d), the
# paper's TFM criterion. Beside them the granular limit: the same solver with the gas switched
# off (rho* 1e12, Re_T0 1: drag and thermal drag below 1e-6 of the collisional cooling), the
# limit the paper compares Re_T0 30 with. `hcsflow estimate config/paper_tfm_fig2.yaml`;
# `snakemake --cores 2 --configfile config/paper_tfm_fig2.yaml`.
seed: 2026
theory: {phi: [0.2, 0.3], restitution: [0.9, 0.8], re_t0: [10, 30]}
studies:
  - {name: fig2_tfm_phi02, method: tfm, phi: 0.2, restitution: [0.9, 0.8], re_t0: [10, 30],
     box_length: [8, 12, 16, 20, 24], replicates: 1, t_end: 200}
  - {name: fig2_tfm_phi03, method: tfm, phi: 0.3, restitution: [0.9, 0.8], re_t0: [10, 30],
     box_length: [8, 12, 16, 20, 24], replicates: 1, t_end: 200}
  - {name: fig2_tfm_granular_phi02, method: tfm, phi: 0.2, restitution: [0.9, 0.8], re_t0: 1,
     rho_star: 1.0e+12, box_length: [8, 12, 16, 20, 24], replicates: 1, t_end: 200}
  - {name: fig2_tfm_granular_phi03, method: tfm, phi: 0.3, restitution: [0.9, 0.8], re_t0: 1,
     rho_star: 1.0e+12, box_length: [8, 12, 16, 20, 24], replicates: 1, t_end: 200}
figures:
  fig1: {re_t0: 10, restitution: [0.9, 0.8]}
  fig2: {phi: [0.2, 0.3], restitution: [0.9, 0.8]}
  fig3: {phi: 0.3, restitution: 0.9, re_t0: 10}
