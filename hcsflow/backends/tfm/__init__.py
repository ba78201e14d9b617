"""KT-TFM backend: the gas-solid HCS as a two-fluid model with kinetic theory (OpenFOAM v1912).

A case is a cubic periodic box of side ``L = box_length d`` (cyclic on all six faces), split
into cubic cells of side ``cell_size d`` (1 d by default, the paper's grid), without gravity,
the gas at rest, solved by ``reactingTwoPhaseEulerFoam`` (the case is rendered from the jinja2
templates under ``hcsflow/templates/tfm/``). Units: OpenFOAM works in SI; the nondimensional
case (``d``, ``rho_s``, ``T0``) is mapped by :func:`hcsflow.units.si_units` (air-like gas and
``d = 100 um`` by default: only ``rho* = rho_s/rho_f`` and ``Re_T0 = rho_f d sqrt(T0)/mu_f``
matter). Time ``t* = t sqrt(T0)/d``.

The modules, one concept each (each module's docstring has its units and equations; a module
imports from the others, never from this package):

- :mod:`~hcsflow.backends.tfm.backend`: the method as a :class:`~hcsflow.backends.base.Backend`
  (``BACKEND``: its criterion, checks, estimate and run);
- :mod:`~hcsflow.backends.tfm.settings`: the numerical settings ``TfmSettings`` (built from the
  config schema's ``tfm`` section), the cells per side, ``TfmError``;
- :mod:`~hcsflow.backends.tfm.closures`: the kinetic-theory closures of ``constant/`` (the
  model choices closest to GTSH, and what v1912 cannot express), the GTSH thermal-drag schedule
  of ``system/fvOptions``, the SI unit system;
- :mod:`~hcsflow.backends.tfm.filter`: the Gaussian filter of a particle state onto the grid;
- :mod:`~hcsflow.backends.tfm.fields`: the initial fields (filtered particle state or uniform)
  and the solids averages of a field;
- :mod:`~hcsflow.backends.tfm.foam_io`: writing and reading OpenFOAM ``internalField`` text;
- :mod:`~hcsflow.backends.tfm.case`: rendering the case, the manual decomposition, the time
  directories (resume), and the two measured v1912 behaviours that shape the case;
- :mod:`~hcsflow.backends.tfm.runner`: the OpenFOAM environment, utilities and solver, one run
  (:func:`~hcsflow.backends.tfm.runner.run_tfm`);
- :mod:`~hcsflow.backends.tfm.diagnostics`: snapshots of the written times, divergence checks,
  the diagnostics and the run file;
- :mod:`~hcsflow.backends.tfm.study`: the clustering case on two grids, the benchmark;
- :mod:`~hcsflow.backends.tfm.cli`: ``hcsflow bench tfm`` (``hcsflow run tfm`` is the generic
  run command, :mod:`hcsflow.run`).
"""
