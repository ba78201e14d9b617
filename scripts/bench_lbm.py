"""Benchmark of the DNS lattice kernel against lbmpy's best configuration and the memory bandwidth.

Prints one JSON object. For each precision and thread count (1 and 2 by default): MLUPS of
hcsflow's fused D3Q19 TRT kernel (fluid only, periodic ``size^3`` box) and of every lbmpy 2.0
configuration tried on the same box in the same process (D3Q19 TRT, the same relaxation rates;
built-in periodicity; compressible and incompressible; both memory layouts, ``fzyx`` = structure
of arrays and ``zyxf`` = array of structures, each with arrays allocated in the layout lbmpy
expects; field size fixed at code generation or left generic), the best lbmpy configuration and
hcsflow's ratio to it. Every kernel's time is the best of ``--repeats`` runs of ``--steps``
steps. Memory bandwidth: stream-like copy and triad loops (numba, the same thread count) on
arrays of 256 MiB (main memory) and on arrays of the float64 kernel's footprint (together one
float64 population array, as hcsflow streams in place; measured once per thread count and used
for both precisions; lbmpy's two arrays are twice that); each kernel's
effective bandwidth (304 and 152 bytes per node update) is given as a fraction of both. Then
the full DNS step with particles at ``--phi`` (cost of the coupling).
Usage: ``python scripts/bench_lbm.py [--size 64] [--steps 20] [--threads 1 2]``.
lbmpy is optional: without it its entries are null.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import itertools
import json
import math
import time

import numba
import numpy as np

from hcsflow.backends.dns import lattice
from hcsflow.backends.dns.bench import BYTES_PER_UPDATE, fluid_mlups, full_step_mlups


def _best(fn, repeats: int) -> float:
    fn()
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


@numba.njit(parallel=True, cache=True)
def _triad(a, b, c, s):
    for i in numba.prange(a.size):
        a[i] = b[i] + s * c[i]


@numba.njit(parallel=True, cache=True)
def _copy(a, b):
    for i in numba.prange(a.size):
        a[i] = b[i]


def bandwidth(n_bytes: int, repeats: int = 5) -> dict[str, float]:
    """GB/s of copy (16 B per element) and triad (24 B per element), ``n_bytes`` per array."""
    n = max(1, n_bytes // 8)
    a, b, c = np.zeros(n), np.ones(n), np.full(n, 2.0)
    return {"copy_gb_s": 16 * n / _best(lambda: _copy(a, b), repeats) / 1e9,
            "triad_gb_s": 24 * n / _best(lambda: _triad(a, b, c, 3.0), repeats) / 1e9}


def _version(package: str) -> str | None:
    """The installed version of ``package``, or None (lbmpy and pystencils are optional)."""
    try:
        return importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
        return None


def _lbmpy_arrays(size: int, layout: str, dtype: str) -> list[np.ndarray]:
    """Two population arrays with one ghost layer, in the memory order lbmpy's kernel expects.

    pystencils numbers the spatial axes with x fastest: ``fzyx`` wants strides
    ``(1, n, n^2, n^3)`` (Fortran order of ``(x, y, z, f)``), ``zyxf`` wants ``(19, 19 n, ...)``.
    """
    shape = (size + 2,) * 3
    out = []
    for _ in range(2):
        if layout == "fzyx":
            arr = np.full((*shape, 19), 1.0 / 19, dtype=dtype, order="F")
        else:
            arr = np.moveaxis(np.full((19, *shape), 1.0 / 19, dtype=dtype, order="F"), 0, -1)
        out.append(arr)
    return out


def lbmpy_sweep(size: int, dtype: str, threads: int, steps: int,
                repeats: int) -> list[dict[str, object]] | None:
    """MLUPS of every lbmpy configuration tried (see the module docstring), or None."""
    try:
        import pystencils as ps
        from lbmpy import (
            LBMConfig,
            LBMOptimisation,
            LBStencil,
            Method,
            Stencil,
            create_lb_function,
        )
    except ImportError:
        return None
    lam_e, lam_o = lattice.relaxation_rates(1.0 / 6.0)
    results = []
    for compressible, layout, fixed in itertools.product((False, True), ("fzyx", "zyxf"),
                                                         (True, False)):
        config = LBMConfig(stencil=LBStencil(Stencil.D3Q19), method=Method.TRT,
                           relaxation_rates=[lam_e, lam_o], compressible=compressible)
        opt = LBMOptimisation(builtin_periodicity=(True, True, True), field_layout=layout,
                              field_size=(size,) * 3 if fixed else None, cse_global=True)
        kcfg = ps.CreateKernelConfig(default_dtype=dtype)
        if threads > 1:
            kcfg.cpu.openmp.enable = True
            kcfg.cpu.openmp.num_threads = threads
        kernel = create_lb_function(lbm_config=config, lbm_optimisation=opt, config=kcfg)
        arrays = _lbmpy_arrays(size, layout, dtype)

        def run(arrays: list[np.ndarray] = arrays, kernel=kernel) -> None:
            for _ in range(steps):
                kernel(src=arrays[0], dst=arrays[1])
                arrays.reverse()

        results.append({"compressible": compressible, "layout": layout,
                        "field_size": "fixed" if fixed else "generic",
                        "mlups": size**3 * steps / _best(run, repeats) / 1e6})
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=64)
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--phi", type=float, default=0.2)
    parser.add_argument("--resolution", type=int, default=8)
    args = parser.parse_args()
    out: dict[str, object] = {
        "size": args.size, "steps": args.steps, "repeats": args.repeats,
        "lbmpy": _version("lbmpy"), "pystencils": _version("pystencils"), "runs": [],
    }
    for threads in args.threads:
        numba.set_num_threads(threads)
        footprint = 19 * args.size**3 * 8  # one float64 population array (streamed in place)
        bw = {"main_memory": bandwidth(1 << 28), "kernel_footprint": bandwidth(footprint // 2)}
        for dtype in ("float64", "float32"):
            ours = fluid_mlups(args.size, dtype, steps=args.steps, repeats=args.repeats)
            theirs = lbmpy_sweep(args.size, dtype, threads, args.steps, args.repeats)
            per_update = BYTES_PER_UPDATE[dtype]
            entry: dict[str, object] = {
                "threads": threads, "dtype": dtype, "bandwidth_gb_s": bw,
                "hcsflow_mlups": ours, "hcsflow_gb_s": ours * per_update / 1e3,
                "hcsflow_fraction_of_main_memory": ours * per_update / 1e3
                / max(bw["main_memory"].values()),
                "hcsflow_fraction_of_footprint_copy": ours * per_update / 1e3
                / max(bw["kernel_footprint"].values()),
                "lbmpy_configurations": theirs,
            }
            if theirs:
                best = max(theirs, key=lambda r: r["mlups"])
                entry["lbmpy_best"] = best
                entry["speedup_vs_lbmpy_best"] = ours / best["mlups"]
            out["runs"].append(entry)
            print(f"# threads {threads} {dtype}: hcsflow {ours:.1f} MLUPS, lbmpy best "
                  f"{entry.get('lbmpy_best', {}).get('mlups', float('nan')):.1f}", flush=True)
    numba.set_num_threads(max(args.threads))
    full = full_step_mlups(args.size, args.phi, args.resolution, "float64", steps=args.steps)
    fluid = next(r["hcsflow_mlups"] for r in out["runs"]
                 if r["threads"] == max(args.threads) and r["dtype"] == "float64")
    out["with_particles"] = {**full, "phi": args.phi, "resolution": args.resolution,
                             "dtype": "float64", "threads": max(args.threads),
                             "coupling_cost": fluid / full["mlups"] - 1.0}
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
