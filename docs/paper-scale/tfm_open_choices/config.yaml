# Issue 27 step 3: the paper's open choices of the KT-TFM, one at a time from the default, on
# the Fig. 1 rows (phi 0.1, 0.2, 0.3; e 0.9, 0.8; Re_T0 5; one run per size to t* 200 on cells
# of 1 d; the sizes that bracket each row's L*_c in docs/paper-scale/fig1_tfm.csv, to L* 24 at
# phi 0.1, whose brackets lie below it):
#   default   volume-averaged gas stress, full R_diss, filter width 4 d read as FWHM
#   gas_mfix  tfm.gas_stress: mfix (MFiX's gas stress, no eps_g; the default before issue 27)
#   k2113     tfm.k_form: mfix_21_3 (MFiX 21.3's thermal drag: K = 0, dilute R0 at phi <= 0.1)
#   sigma     tfm.filter_width_meaning: sigma (4 d read as the Gaussian's sigma)
# `hcsflow estimate config/study_tfm_open_choices.yaml`; reduced by
# scripts/study_tfm_open_choices.py into docs/paper-scale/tfm_open_choices.csv.
seed: 2026
theory: {phi: [0.1, 0.2, 0.3], restitution: [0.9, 0.8], re_t0: [5]}
studies:
  - {name: s27_default_phi01, method: tfm, phi: 0.1, restitution: [0.9, 0.8], re_t0: 5,
     box_length: [12, 16, 20, 24], replicates: 1, t_end: 200}
  - {name: s27_default_phi02, method: tfm, phi: 0.2, restitution: [0.9, 0.8], re_t0: 5,
     box_length: [8, 12, 16, 20], replicates: 1, t_end: 200}
  - {name: s27_default_phi03, method: tfm, phi: 0.3, restitution: [0.9, 0.8], re_t0: 5,
     box_length: [8, 12, 16], replicates: 1, t_end: 200}
  - {name: s27_gas_mfix_phi01, method: tfm, phi: 0.1, restitution: [0.9, 0.8], re_t0: 5,
     box_length: [12, 16, 20, 24], replicates: 1, t_end: 200,
     settings: {gas_stress: mfix}}
  - {name: s27_gas_mfix_phi02, method: tfm, phi: 0.2, restitution: [0.9, 0.8], re_t0: 5,
     box_length: [8, 12, 16, 20], replicates: 1, t_end: 200,
     settings: {gas_stress: mfix}}
  - {name: s27_gas_mfix_phi03, method: tfm, phi: 0.3, restitution: [0.9, 0.8], re_t0: 5,
     box_length: [8, 12, 16], replicates: 1, t_end: 200,
     settings: {gas_stress: mfix}}
  - {name: s27_k2113_phi01, method: tfm, phi: 0.1, restitution: [0.9, 0.8], re_t0: 5,
     box_length: [12, 16, 20, 24], replicates: 1, t_end: 200,
     settings: {k_form: mfix_21_3}}
  - {name: s27_k2113_phi02, method: tfm, phi: 0.2, restitution: [0.9, 0.8], re_t0: 5,
     box_length: [8, 12, 16, 20], replicates: 1, t_end: 200,
     settings: {k_form: mfix_21_3}}
  - {name: s27_k2113_phi03, method: tfm, phi: 0.3, restitution: [0.9, 0.8], re_t0: 5,
     box_length: [8, 12, 16], replicates: 1, t_end: 200,
     settings: {k_form: mfix_21_3}}
  - {name: s27_sigma_phi01, method: tfm, phi: 0.1, restitution: [0.9, 0.8], re_t0: 5,
     box_length: [12, 16, 20, 24], replicates: 1, t_end: 200,
     settings: {filter_width_meaning: sigma}}
  - {name: s27_sigma_phi02, method: tfm, phi: 0.2, restitution: [0.9, 0.8], re_t0: 5,
     box_length: [8, 12, 16, 20], replicates: 1, t_end: 200,
     settings: {filter_width_meaning: sigma}}
  - {name: s27_sigma_phi03, method: tfm, phi: 0.3, restitution: [0.9, 0.8], re_t0: 5,
     box_length: [8, 12, 16], replicates: 1, t_end: 200,
     settings: {filter_width_meaning: sigma}}
figures:
  fig1: {re_t0: 5, restitution: [0.9, 0.8]}
  fig2: {phi: [0.2, 0.3], restitution: [0.9, 0.8]}
  fig3: {phi: 0.3, restitution: 0.9, re_t0: 5}
