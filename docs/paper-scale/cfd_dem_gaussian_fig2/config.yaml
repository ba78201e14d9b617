# The paper's Fig. 2 rows at phi 0.3 with the CFD-DEM at the paper's scale, run here
# (docs/paper-scale/): e 0.9 and 0.8, Re_T0 10 and 30 (Re_T0 5 is Fig. 1's row,
# paper_cfd_dem.yaml); sizes bracketing L*_c, five replicates per size, to t* 200, the paper's
# criterion. The paper finds the CFD-DEM L*_c at Re_T0 30 above the granular MD value and
# explains it by the short t* 200 (its Fig. 3). About 3.8 core-hours by
# `hcsflow estimate config/paper_cfd_dem_fig2.yaml`; `snakemake --cores 2 --configfile
# config/paper_cfd_dem_fig2.yaml`.
seed: 2026
figures:
  fig2: {phi: [0.3], restitution: [0.9, 0.8]}
studies:
  - {name: fig2_cfd_dem_phi03, method: cfd_dem, phi: 0.3, restitution: [0.9, 0.8],
     re_t0: [10, 30], box_length: [8, 12, 16, 20, 24], replicates: 5, t_end: 200}
