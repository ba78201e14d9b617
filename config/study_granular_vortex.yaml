# Issue 27 step 1(a): the granular limit of the linear theory against a DEM measurement. The
# granular HCS (the gas switched off: rho* 1e+12, Re_T0 1, drag and thermal drag below 1e-6 of
# the collisional cooling) in LIGGGHTS, the paper's DEM contact (eqs. 1-2), 5 replicates per
# size to t* 100; a size is vortex-unstable when the replicate-mean P1/P2 (the momentum
# spectra's first two shells) reaches 1 (t_vv of the stability table). The linear theory's
# granular vortex sizes, time-independent without gas: 6.85 (phi 0.3, e 0.7), 9.01 (0.2, 0.7),
# 11.01 (0.2, 0.8) (docs/tfm_theory.md). Mitrano et al. (2011) found kinetic theory and MD to
# agree for the vortex mode. Reduced by scripts/study_granular_vortex.py.
seed: 2026
theory: {phi: [0.2, 0.3], restitution: [0.8, 0.7], re_t0: [1]}
studies:
  - {name: gv_phi03_e07, method: cfd_dem, phi: 0.3, restitution: 0.7, re_t0: 1,
     rho_star: 1.0e+12, box_length: [4, 6, 8, 10], replicates: 5, t_end: 100}
  - {name: gv_phi02_e07, method: cfd_dem, phi: 0.2, restitution: 0.7, re_t0: 1,
     rho_star: 1.0e+12, box_length: [6, 8, 10, 12], replicates: 5, t_end: 100}
  - {name: gv_phi02_e08, method: cfd_dem, phi: 0.2, restitution: 0.8, re_t0: 1,
     rho_star: 1.0e+12, box_length: [8, 10, 12, 14], replicates: 5, t_end: 100}
figures:
  fig1: {re_t0: 1, restitution: [0.8, 0.7]}
  fig2: {phi: [0.2, 0.3], restitution: [0.8, 0.7]}
  fig3: {phi: 0.3, restitution: 0.7, re_t0: 1}
