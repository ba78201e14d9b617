"""CFD-DEM backend: LIGGGHTS soft spheres coupled in-process to a periodic gas solver.

- :mod:`.backend`: the method as a :class:`~hcsflow.backends.base.Backend` (``BACKEND``);
- :mod:`.settings`: the numerical settings (from the config schema) and the case;
- :mod:`.supervisor`: the worker process, its log and its failure;
- :mod:`.liggghts`: the LIGGGHTS C library through ctypes;
- :mod:`.gas`: the volume-averaged gas on a coarse periodic grid and the Beetstra coupling;
- :mod:`.solver`: the coupled time loop, outputs, checkpoints;
- :mod:`.worker`: the child process a run executes in;
- :mod:`.validate`: the binary-collision check of the contact model.

A run (``hcsflow run cfd-dem``, or the workflow's run rule) writes its spec into a work directory
beside the output (``<out>.work/``), starts the worker, relays its progress and, if LIGGGHTS or
the loop fails, exits non-zero with the tail of LIGGGHTS' log, keeping the work directory (logs
and the last checkpoint). Started again with the same arguments, it resumes from the checkpoint.
"""
