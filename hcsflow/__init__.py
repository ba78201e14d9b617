"""hcsflow: critical system size for the onset of clustering in the gas-solid HCS.

Everything is nondimensional in the particle diameter ``d``, the particle density
``rho_s`` and the initial granular temperature ``T0`` (``t* = t sqrt(T0)/d``,
``L* = L/d``) unless a docstring says otherwise.

Numba's threading layer: GNU OpenMP first, then TBB, then numba's work queue (unless the
environment sets ``NUMBA_THREADING_LAYER`` or ``NUMBA_THREADING_LAYER_PRIORITY``). With
Debian's TBB (``libtbb12``, pulled in by OpenFOAM) numba chooses TBB by default, and a test
process was seen spinning for minutes in TBB's finalisation at interpreter exit (numba issues
5983 and 10556 describe the same ``sched_yield`` loop); no hcsflow process forks without exec
after a parallel region, so OpenMP's fork restriction does not apply.

Numba's on-disk cache: unless ``NUMBA_CACHE_DIR`` is set, compiled kernels go to
``$XDG_CACHE_HOME/hcsflow/numba/<stamp>`` (``~/.cache`` by default), ``<stamp>`` a hash of the
path, size and modification time of every module of the package. Numba checks a cached function
against its own file only: a kernel of one module that calls a kernel of another (the GTSH
solver's closures call :mod:`hcsflow.kinetic.gtsh`) kept the callee's old code after the callee's
file
changed, and once loaded that old code was also what a fresh compilation of the callee's own
callers linked to (seen: a wrong GTSH conductivity in the test suite). A new stamp for any
change of any module avoids both.
"""

import hashlib
import os
import sys
from pathlib import Path


def _source_stamp() -> str:
    """Hash of (relative path, size, mtime) of every ``.py`` file of the package."""
    root = Path(__file__).resolve().parent
    digest = hashlib.sha1(str(root).encode())
    for path in sorted(root.rglob("*.py")):
        st = path.stat()
        digest.update(f"{path.relative_to(root)}:{st.st_size}:{st.st_mtime_ns};".encode())
    return digest.hexdigest()[:16]


if "NUMBA_CACHE_DIR" not in os.environ and "numba" not in sys.modules:
    _cache_home = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"),
                                                                    ".cache")
    os.environ["NUMBA_CACHE_DIR"] = os.path.join(_cache_home, "hcsflow", "numba",
                                                 _source_stamp())

if "NUMBA_THREADING_LAYER_PRIORITY" not in os.environ:
    os.environ["NUMBA_THREADING_LAYER_PRIORITY"] = "omp tbb workqueue"
    if "numba" in sys.modules:  # imported before hcsflow: its config is already read
        sys.modules["numba"].config.THREADING_LAYER_PRIORITY = ["omp", "tbb", "workqueue"]

__version__ = "0.1.0"
