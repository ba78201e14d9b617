"""The kinetic theory of the gas-solid HCS: what the solvers are checked against and what the
KT-TFM solves, in one place (no module here imports a solver or a backend).

- :mod:`.hcst`: the closures every method shares (Carnahan-Starling ``chi``, the Beetstra mean
  drag, the thermal drag ``R_diss``, the Sonine coefficient ``a2``) and the homogeneous cooling
  state: the closed form ``T/T0(t*)``, the frozen state and time of the paper's Table 1;
- :mod:`.gtsh`: the GTSH (Garzó, Tenneti, Subramaniam & Hrenya 2012) transport coefficients,
  cooling and gas-solid terms of the two-fluid model, as numba functions the KT-TFM solver
  compiles into its cell loop (their copies of the shared closures are tested equal to
  :mod:`.hcst`'s);
- :mod:`.linear_stability`: the GTSH balance equations linearised about the HCSt: growth rates,
  critical wavenumbers and sizes, the seeded modes' history.

The KT-TFM backend (:mod:`hcsflow.backends.tfm`) holds only its solvers.
"""
