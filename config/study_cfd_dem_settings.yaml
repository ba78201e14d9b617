# Issue: why does the CFD-DEM cluster later than the paper's MFiX-DEM? One setting changed at a
# time from the default, at the paper's CFD-DEM point (phi 0.1, e 0.9, Re_T0 5), L* 36, the
# paper's 10 replicates, to t* 500 (the window that decides, t* 200-500, and the paper's
# crossing times 255-493). Shell edges and the replicate rule are re-judged from the default
# study's run files (scripts/study_cfd_dem_settings.py).
seed: 2026
# The baseline every setting changes one thing from: trilinear on cells of 2 d, the default
# when the study ran (the default is now the Gaussian of FWHM 1 d on 1-d cells, its s26_gauss1_cell1)
cfd_dem: {kernel: trilinear, kernel_width: 3.0, cell_size: 2.0}
theory: {phi: [0.1], restitution: [0.9], re_t0: [5]}
studies:
  - {name: s26_default, method: cfd_dem, phi: 0.1, restitution: 0.9, re_t0: 5, box_length: [36],
     replicates: 10, t_end: 500}
  - {name: s26_cell3, method: cfd_dem, phi: 0.1, restitution: 0.9, re_t0: 5, box_length: [36],
     replicates: 10, t_end: 500, settings: {cell_size: 3.0}}
  - {name: s26_cell4, method: cfd_dem, phi: 0.1, restitution: 0.9, re_t0: 5, box_length: [36],
     replicates: 10, t_end: 500, settings: {cell_size: 4.0}}
  - {name: s26_coll20, method: cfd_dem, phi: 0.1, restitution: 0.9, re_t0: 5, box_length: [36],
     replicates: 10, t_end: 500, settings: {coll_fraction: 20.0}}
  - {name: s26_substeps40, method: cfd_dem, phi: 0.1, restitution: 0.9, re_t0: 5,
     box_length: [36], replicates: 10, t_end: 500, settings: {dem_substeps: 40}}
  - {name: s26_no_pressure_force, method: cfd_dem, phi: 0.1, restitution: 0.9, re_t0: 5,
     box_length: [36], replicates: 10, t_end: 500, settings: {pressure_force: false}}
  - {name: s26_gauss3_cell2, method: cfd_dem, phi: 0.1, restitution: 0.9, re_t0: 5,
     box_length: [36], replicates: 10, t_end: 500,
     settings: {kernel: gaussian, kernel_width: 3.0, cell_size: 2.0}}
  - {name: s26_cell15, method: cfd_dem, phi: 0.1, restitution: 0.9, re_t0: 5, box_length: [36],
     replicates: 10, t_end: 500, settings: {cell_size: 1.5}}
  # the kernel closest to the resolved DNS in `hcsflow validate cfd-dem-modes` (docs/cfd_dem.md)
  - {name: s26_gauss1_cell1, method: cfd_dem, phi: 0.1, restitution: 0.9, re_t0: 5,
     box_length: [36], replicates: 10, t_end: 500,
     settings: {kernel: gaussian, kernel_width: 1.0, cell_size: 1.0}}
  # the same Gaussian on a second grid (2.4 times the cells): the default rule needs two grids
  - {name: s26_gauss1_cell075, method: cfd_dem, phi: 0.1, restitution: 0.9, re_t0: 5,
     box_length: [36], replicates: 10, t_end: 500,
     settings: {kernel: gaussian, kernel_width: 1.0, cell_size: 0.75}}
  # the rule's choice at phi 0.3 (Fig. 1's e 0.9 row, the sizes around its L*_c 18, t* 200),
  # paired by replicate with config/paper_cfd_dem_fig3.yaml's trilinear runs (same states)
  - {name: s26_gauss1_cell1_phi03, method: cfd_dem, phi: 0.3, restitution: 0.9, re_t0: 5,
     box_length: [16, 20, 24], replicates: 5, t_end: 200,
     settings: {kernel: gaussian, kernel_width: 1.0, cell_size: 1.0}}
  # the default's second grid at phi 0.3, e 0.8 (Fig. 1's row, the sizes around its L*_c 11),
  # paired by replicate with config/paper_cfd_dem.yaml's runs of that row (same states):
  # scripts/study_cfd_dem_settings.py --pair-sizes
  - {name: s26_gauss1_cell075_phi03_e08, method: cfd_dem, phi: 0.3, restitution: 0.8, re_t0: 5,
     box_length: [10, 12, 16], replicates: 10, t_end: 200,
     settings: {kernel: gaussian, kernel_width: 1.0, cell_size: 0.75}}
  # what a particle sees from its own cell only (no interpolation), as a CFD-DEM can run
  - {name: s26_own_cell, method: cfd_dem, phi: 0.1, restitution: 0.9, re_t0: 5,
     box_length: [36], replicates: 10, t_end: 500, settings: {kernel: cell}}
  # the same kernel on a second grid: it is the candidate default only if it stops moving
  - {name: s26_own_cell3, method: cfd_dem, phi: 0.1, restitution: 0.9, re_t0: 5,
     box_length: [36], replicates: 10, t_end: 500, settings: {kernel: cell, cell_size: 3.0}}
  # L* 32 for the one setting that moved the ratio beyond the scatter (the default at L* 32 is
  # config/paper_cfd_dem.yaml's fig1_cfd_dem_phi01_e09, the same seed and initial states)
  - {name: s26_own_cell3_L32, method: cfd_dem, phi: 0.1, restitution: 0.9, re_t0: 5,
     box_length: [32], replicates: 10, t_end: 500, settings: {kernel: cell, cell_size: 3.0}}
  # the full stress of the volume-averaged equations, div(eps tau), instead of mu lap(eps u)
  - {name: s26_viscous_full, method: cfd_dem, phi: 0.1, restitution: 0.9, re_t0: 5,
     box_length: [36], replicates: 10, t_end: 500, settings: {viscous_stress: volume_averaged}}
figures:
  fig1: {re_t0: 5, restitution: [0.9]}
  fig2: {phi: [0.1], restitution: [0.9]}
  fig3: {phi: 0.1, restitution: 0.9, re_t0: 5}
