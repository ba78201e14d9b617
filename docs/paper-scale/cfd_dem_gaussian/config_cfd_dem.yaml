# The paper's CFD-DEM Fig. 1 rows at Re_T0 5 with the CFD-DEM's default kernel since 2026-12-24 (the
# Gaussian of FWHM 1 d on 1-d cells, given explicitly below), run here
# (docs/paper-scale/cfd_dem_gaussian/): the sizes, seed and replicates of
# config/paper_cfd_dem.yaml. Four rows at commit 0a49ffd; phi 0.1, e 0.9 (t* 500) and
# phi 0.3, e 0.9 (L* 8-24; its L* 8-20 first ran at 0a49ffd) at 58a2213 (L* 36 of phi 0.1,
# e 0.9 not rerun: its ten runs are the settings study's Gaussian row, the same initial states
# and settings, docs/cfd_dem.md).
seed: 2026
cfd_dem: {kernel: gaussian, kernel_width: 1.0, cell_size: 1.0}

studies:
  - {name: fig1_cfd_dem_phi01_e09, method: cfd_dem, phi: 0.1, restitution: 0.9, re_t0: 5,
     box_length: [24, 28, 32, 40], replicates: 10, t_end: 500,
     criteria: {t_end: 200}}
  - {name: fig1_cfd_dem_phi01_e08, method: cfd_dem, phi: 0.1, restitution: 0.8, re_t0: 5,
     box_length: [16, 20, 24, 28, 32], replicates: 10, t_end: 200}
  - {name: fig1_cfd_dem_phi02_e09, method: cfd_dem, phi: 0.2, restitution: 0.9, re_t0: 5,
     box_length: [12, 16, 20, 24, 28], replicates: 10, t_end: 200}
  - {name: fig1_cfd_dem_phi02_e08, method: cfd_dem, phi: 0.2, restitution: 0.8, re_t0: 5,
     box_length: [8, 12, 16, 20, 24], replicates: 10, t_end: 200}
  - {name: fig1_cfd_dem_phi03_e09, method: cfd_dem, phi: 0.3, restitution: 0.9, re_t0: 5,
     box_length: [8, 12, 16, 20, 24], replicates: 10, t_end: 200}
  - {name: fig1_cfd_dem_phi03_e08, method: cfd_dem, phi: 0.3, restitution: 0.8, re_t0: 5,
     box_length: [6, 8, 10, 12, 16], replicates: 10, t_end: 200}
