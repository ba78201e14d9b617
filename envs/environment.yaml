# For conda users (e.g. on a cluster without Debian's packages): the same Python packages as the
# virtualenv, pinned by requirements.lock beside this file, and the package itself (editable).
#   conda env create -f envs/environment.yaml      # then: conda activate hcsflow
# The solvers are not conda packages here: LIGGGHTS 3.8 (CFD-DEM) and OpenFOAM v1912
# (reactingTwoPhaseEulerFoam, the KT-TFM's second solver) come from the system or the
# cluster's modules; the built-in GTSH solver and the DNS need neither. Paths in the pip
# section are relative to this file. tests/test_envs.py holds this file to the lock.
name: hcsflow
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -r requirements.lock
      - -e ..
