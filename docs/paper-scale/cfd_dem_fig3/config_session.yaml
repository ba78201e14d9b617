# The config that ran Fig. 2's phi 0.3, e 0.8 rows (config/paper_cfd_dem_fig2.yaml, whose e 0.9
# rows had run before) and Fig. 3 (config/paper_cfd_dem_fig3.yaml) together: the same study
# names, seed and settings as those two configs.
seed: 2026
# the default when this ran (the default is now the Gaussian of FWHM 1 d on 1-d cells)
cfd_dem: {kernel: trilinear, cell_size: 2.0}
figures:
  fig2: {phi: [0.3], restitution: [0.8]}
  fig3: {phi: 0.3, restitution: 0.9, re_t0: 5}
studies:
  - {name: fig2_cfd_dem_phi03, method: cfd_dem, phi: 0.3, restitution: [0.8],
     re_t0: [10, 30], box_length: [8, 12, 16, 20, 24], replicates: 5, t_end: 200}
  - {name: fig3_cfd_dem_phi03_e09, method: cfd_dem, phi: 0.3, restitution: 0.9, re_t0: 5,
     box_length: [8, 12, 16, 20, 24, 28, 32], replicates: 5, t_end: 500,
     criteria: {t_end: 200}}
