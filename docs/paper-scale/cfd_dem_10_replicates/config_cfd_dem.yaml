# The paper's CFD-DEM at the paper's scale, run here (docs/paper-scale/): the Fig. 1 conditions
# (phi 0.1, 0.2, 0.3; e 0.9, 0.8; Re_T0 5) to t* = 200, sizes bracketing the
# critical size, and phi 0.1, e 0.9 to t* = 500 to compare with the paper's text (its crossing
# times at L* 28-40). Ten replicates per size, as the paper: about 3.6 core-hours by
# `hcsflow estimate config/paper_cfd_dem.yaml`; `snakemake --cores 2 --configfile
# config/paper_cfd_dem.yaml`. Fig. 3 and Fig. 2's phi 0.3 rows: paper_cfd_dem_fig3.yaml and
# paper_cfd_dem_fig2.yaml.
seed: 2026
# the default when this ran (the default is now the Gaussian of FWHM 1 d on 1-d cells)
cfd_dem: {kernel: trilinear, cell_size: 2.0}

studies:
  - {name: fig1_cfd_dem_phi01_e09, method: cfd_dem, phi: 0.1, restitution: 0.9, re_t0: 5,
     box_length: [24, 28, 32, 36, 40], replicates: 10, t_end: 500,
     criteria: {t_end: 200}}
  - {name: fig1_cfd_dem_phi01_e08, method: cfd_dem, phi: 0.1, restitution: 0.8, re_t0: 5,
     box_length: [16, 20, 24, 28, 32], replicates: 10, t_end: 200}
  - {name: fig1_cfd_dem_phi02_e09, method: cfd_dem, phi: 0.2, restitution: 0.9, re_t0: 5,
     box_length: [12, 16, 20, 24, 28], replicates: 10, t_end: 200}
  - {name: fig1_cfd_dem_phi02_e08, method: cfd_dem, phi: 0.2, restitution: 0.8, re_t0: 5,
     box_length: [8, 12, 16, 20, 24], replicates: 10, t_end: 200}
  - {name: fig1_cfd_dem_phi03_e09, method: cfd_dem, phi: 0.3, restitution: 0.9, re_t0: 5,
     box_length: [8, 12, 16, 20], replicates: 10, t_end: 200}
  - {name: fig1_cfd_dem_phi03_e08, method: cfd_dem, phi: 0.3, restitution: 0.8, re_t0: 5,
     box_length: [6, 8, 10, 12, 16], replicates: 10, t_end: 200}
