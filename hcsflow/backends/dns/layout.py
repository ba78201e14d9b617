"""Where the populations are stored: one array, streamed in place (the AA pattern).

The DNS keeps one population array ``f[slot, x, y, z]`` and advances it in place, alternating
two layouts (Bailey et al. 2009, "Accelerating lattice Boltzmann fluid flow simulations using
graphics processors", the AA pattern). Between steps the array holds the post-collision
populations ``f*_q(x)`` of the last step in one of them:

- **pushed** (after an odd step, and at the start): ``f*_q(x)`` sits in slot ``q`` of node
  ``x + c_q``, where the next pull-stream would bring it. The next step collides every node on
  its own slots and writes the result back in the local layout.
- **local** (after an even step): ``f*_q(x)`` sits in slot ``qbar`` of node ``x`` itself. The
  next step reads each node's incoming populations from its neighbours, collides, and writes
  them to where the pushed layout keeps them.

A step from the pushed layout reads and writes, for node ``x``, only the 19 slots of ``x``; a
step from the local layout only slot ``q`` of ``x + c_q`` for every ``q`` (what it reads there,
``f*_qbar(x + c_q)``, is replaced by ``f*_q(x)``). In either step no two nodes touch one place,
so a step needs no second array and no two threads write one place: half the memory of a
two-array scheme and a third less memory traffic (the stores go to lines just read, so none is
fetched for them). Everything else that reads or writes
post-collision populations (bounce-back, refill, momentum of covered nodes, drift removal)
finds ``f*_q(x)`` through :func:`post_slot`; host copies (checkpoints, outputs) are in the
canonical layout ``f[q, x, y, z] = f*_q(x)`` (:func:`canonical`, :func:`from_canonical`).
"""

from __future__ import annotations

import numba
import numpy as np

from hcsflow.backends.dns.lattice import OPPOSITE, VELOCITIES
from hcsflow.backends.dns.solid_map import _step_index


@numba.njit(inline="always", cache=True)
def post_slot(q, a, b, c, nx, ny, nz, pushed):
    """Place ``(slot, i, j, k)`` of the post-collision population ``f*_q`` of node ``(a, b, c)``.

    ``pushed``: slot ``q`` of node ``(a, b, c) + c_q`` (periodic); otherwise (local layout) slot
    ``qbar`` of the node itself. One definition for the CPU kernels and, compiled as a device
    function, the CUDA ones.
    """
    if pushed:
        return (q, _step_index(a + VELOCITIES[q, 0], nx), _step_index(b + VELOCITIES[q, 1], ny),
                _step_index(c + VELOCITIES[q, 2], nz))
    return OPPOSITE[q], a, b, c


def canonical(f: np.ndarray, pushed: bool) -> np.ndarray:
    """A new array ``g[q, x, y, z] = f*_q(x)`` from a host population array in either layout."""
    f = np.asarray(f)
    if not pushed:
        return np.ascontiguousarray(f[OPPOSITE])
    out = np.empty(f.shape, f.dtype)
    for q in range(f.shape[0]):
        out[q] = np.roll(f[q], tuple(-VELOCITIES[q]), axis=(0, 1, 2))
    return out


def from_canonical(g: np.ndarray) -> np.ndarray:
    """A new array in the pushed layout from ``g[q, x, y, z] = f*_q(x)`` (inverse of
    :func:`canonical` with ``pushed``): the layout a :class:`.solver.Simulation` starts from."""
    g = np.asarray(g)
    out = np.empty(g.shape, g.dtype)
    for q in range(g.shape[0]):
        out[q] = np.roll(g[q], tuple(VELOCITIES[q]), axis=(0, 1, 2))
    return out
