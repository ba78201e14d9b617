# The paper's Fig. 3 with the CFD-DEM at the paper's scale, run here (docs/paper-scale/): the
# onset times of the velocity vortex (t*_vv, P1/P2 = 1) and of clustering (t*_c, the replicate
# mean R1/R2 = 1) against L* at phi 0.3, e 0.9, Re_T0 5, where the paper sees both saturate with
# L*; L* 8-32, five replicates per size (the paper's text: "extended slightly in the L*-t*
# parameter space"), to t* 500; the verdicts at the paper's t* 200. About 4.5 core-hours by
# `hcsflow estimate config/paper_cfd_dem_fig3.yaml`; `snakemake --cores 2 --configfile
# config/paper_cfd_dem_fig3.yaml`.
seed: 2026
# the default when this ran (the default is now the Gaussian of FWHM 1 d on 1-d cells)
cfd_dem: {kernel: trilinear, cell_size: 2.0}
figures:
  fig3: {phi: 0.3, restitution: 0.9, re_t0: 5}
studies:
  - {name: fig3_cfd_dem_phi03_e09, method: cfd_dem, phi: 0.3, restitution: 0.9, re_t0: 5,
     box_length: [8, 12, 16, 20, 24, 28, 32], replicates: 5, t_end: 500,
     criteria: {t_end: 200}}
