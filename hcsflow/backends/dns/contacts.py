"""Sphere-sphere interactions: lubrication below a gap cut-off and hard-sphere collisions.

All quantities in lattice units (node spacing 1, time step 1, fluid reference density 1); the
box is periodic with sides ``box`` and pair separations are minimum-image.

Lubrication (Nguyen & Ladd 2002): between spheres of radius ``a`` whose gap ``h = r - 2a`` is
below the cut-off ``h_c`` the under-resolved normal lubrication force is added,

    F_i = -(3 pi mu a^2 / 2) (1/max(h, eps) - 1/h_c) ((V_i - V_j) . n) n,   n = (X_i - X_j)/r,

(``6 pi mu (a_1 a_2/(a_1 + a_2))^2`` for equal spheres), with ``eps`` the roughness cut-off of
the singularity; it is a pair force, so momentum is conserved.

Hard-sphere collisions within a time step (the paper's scheme): positions advance ballistically
over the step; the earliest contact ``|r + v t| = 2a`` of an approaching pair is found, every
sphere moves to that time, the pair collides,

    V_i' = V_i - (1 + e)/2 ((V_i - V_j) . n) n,   V_j' = V_j + (1 + e)/2 ((V_i - V_j) . n) n,

and the search repeats for the rest of the step. Frictionless: spins are not changed.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from hcsflow.backends.dns.solid_map import _wrap

MAX_EVENTS_PER_PARTICLE = 50
"""Collisions per sphere and time step above which :func:`advance_collisions` gives up."""


@numba.njit(cache=True, inline="always")
def contact_reach(sigma, v_max, horizon):
    """Centre distance beyond which two spheres of contact diameter ``sigma``, neither faster
    than ``v_max``, cannot touch within ``horizon``: ``(sigma + 2 v_max horizon)(1 + 1e-6) +
    1e-6`` (lattice units; the margin covers round-off). Shared by the CPU pair list and the
    GPU cell list, so both search the same pairs."""
    return (sigma + 2.0 * v_max * horizon) * (1.0 + 1e-6) + 1e-6


@numba.njit(cache=True, inline="always")
def lubrication_reach(sigma, h_cut):
    """Centre distance within which a pair of contact diameter ``sigma`` feels lubrication of
    cut-off gap ``h_cut``: ``(sigma + h_cut)(1 + 1e-9) + 1e-9`` (lattice units, with a margin
    for round-off). Shared by the CPU and the GPU pair searches."""
    return (sigma + h_cut) * (1.0 + 1e-9) + 1e-9


@numba.njit(cache=True, inline="always")
def lubrication_pair(positions, velocities, i, j, radius, mu, h_cut, eps, bx, by, bz):
    """Lubrication force on sphere ``i`` from sphere ``j`` (zero beyond the cut-off), a tuple.

    ``F_i = -(3 pi mu a^2/2) (1/max(h, eps) - 1/h_cut) ((V_i - V_j).n) n``, ``n = (X_i -
    X_j)/r``, ``h = r - 2a`` for ``h < h_cut``; the force on ``j`` is exactly the negative. The
    one definition of the pair force (CPU :func:`lubrication_forces` and the CUDA path).
    """
    rx = _wrap(positions[i, 0] - positions[j, 0], bx)
    if abs(rx) >= 2.0 * radius + h_cut:
        return 0.0, 0.0, 0.0
    ry = _wrap(positions[i, 1] - positions[j, 1], by)
    rz = _wrap(positions[i, 2] - positions[j, 2], bz)
    r = math.sqrt(rx * rx + ry * ry + rz * rz)
    h = r - 2.0 * radius
    if h >= h_cut:
        return 0.0, 0.0, 0.0
    nx_, ny_, nz_ = rx / r, ry / r, rz / r
    vn = ((velocities[i, 0] - velocities[j, 0]) * nx_
          + (velocities[i, 1] - velocities[j, 1]) * ny_
          + (velocities[i, 2] - velocities[j, 2]) * nz_)
    hh = h if h > eps else eps  # max(h, eps), without the builtin (not on the CUDA target)
    mag = -(1.5 * math.pi * mu * radius * radius) * (1.0 / hh - 1.0 / h_cut) * vn
    return mag * nx_, mag * ny_, mag * nz_


@numba.njit(cache=True)
def near_pairs(positions, cutoff, box):
    """The pairs ``(i, j)``, ``i < j``, closer than ``cutoff`` (minimum image), as an
    ``(M, 2)`` int64 array in the order of ``(i, j)``.

    A cell list with cells of at least ``cutoff`` (27 neighbour cells per sphere), so the cost
    grows with the number of spheres, not its square; with fewer than three cells along an
    axis, every pair is tested. Positions may lie slightly outside the box (periodic).
    """
    n = positions.shape[0]
    c2 = cutoff * cutoff
    nc = np.ones(3, np.int64)
    for a in range(3):
        if cutoff > 0.0:
            nc[a] = max(1, int(box[a] // cutoff))
    keys = np.empty(16 * n + 16, np.int64)  # i n + j of each pair found, grown when full
    count = 0
    if nc.min() < 3:
        for i in range(n):
            for j in range(i + 1, n):
                if _distance2(positions, i, j, box) < c2:
                    keys, count = _append(keys, count, i * n + j)
    else:
        cell = np.empty((n, 3), np.int64)
        head = np.full(nc[0] * nc[1] * nc[2], -1, np.int64)
        nxt = np.empty(n, np.int64)
        for i in range(n):
            for a in range(3):
                cell[i, a] = int(math.floor(positions[i, a] / (box[a] / nc[a]))) % nc[a]
            k = (cell[i, 0] * nc[1] + cell[i, 1]) * nc[2] + cell[i, 2]
            nxt[i] = head[k]
            head[k] = i
        for i in range(n):
            for dx in range(-1, 2):
                for dy in range(-1, 2):
                    for dz in range(-1, 2):
                        k = ((((cell[i, 0] + dx) % nc[0]) * nc[1] + (cell[i, 1] + dy) % nc[1])
                             * nc[2] + (cell[i, 2] + dz) % nc[2])
                        j = head[k]
                        while j >= 0:
                            if j > i and _distance2(positions, i, j, box) < c2:
                                keys, count = _append(keys, count, i * n + j)
                            j = nxt[j]
    keys = np.sort(keys[:count])
    pairs = np.empty((count, 2), np.int64)
    for p in range(count):
        pairs[p, 0] = keys[p] // n
        pairs[p, 1] = keys[p] % n
    return pairs


@numba.njit(cache=True, inline="always")
def _append(keys, count, key):
    """``keys[count] = key`` (doubling ``keys`` when full); returns ``(keys, count + 1)``."""
    if count == keys.shape[0]:
        grown = np.empty(2 * count, np.int64)
        grown[:count] = keys
        keys = grown
    keys[count] = key
    return keys, count + 1


@numba.njit(cache=True, inline="always")
def _distance2(positions, i, j, box):
    """Squared minimum-image distance of spheres ``i`` and ``j``."""
    rx = _wrap(positions[i, 0] - positions[j, 0], box[0])
    ry = _wrap(positions[i, 1] - positions[j, 1], box[1])
    rz = _wrap(positions[i, 2] - positions[j, 2], box[2])
    return rx * rx + ry * ry + rz * rz


@numba.njit(cache=True)
def lubrication_forces(positions, velocities, radius, mu, h_cut, eps, box):
    """Normal lubrication force on every sphere, (N, 3) (pair sum, zero total).

    ``F_i = -(3 pi mu a^2/2) (1/max(h, eps) - 1/h_cut) ((V_i - V_j).n) n`` for ``h < h_cut``
    (:func:`lubrication_pair`), summed over the pairs within the cut-off (:func:`near_pairs`,
    with a margin for round-off) in the order of ``(i, j)``: the same sums as over all pairs.
    """
    n = positions.shape[0]
    force = np.zeros((n, 3))
    pairs = near_pairs(positions, lubrication_reach(2.0 * radius, h_cut), box)
    for p in range(pairs.shape[0]):
        i = pairs[p, 0]
        j = pairs[p, 1]
        fx, fy, fz = lubrication_pair(positions, velocities, i, j, radius, mu, h_cut, eps,
                                      box[0], box[1], box[2])
        force[i, 0] += fx
        force[i, 1] += fy
        force[i, 2] += fz
        force[j, 0] -= fx
        force[j, 1] -= fy
        force[j, 2] -= fz
    return force


@numba.njit(cache=True, inline="always")
def pair_contact_time(positions, velocities, i, j, s2, bx, by, bz):
    """Time ``t >= 0`` at which the approaching pair ``(i, j)`` reaches ``|r| = sigma``
    (``s2 = sigma^2``), ``inf`` if it does not approach or misses; 0 if already touching.

    The one definition of the contact time (CPU :func:`_earliest_contact` and the CUDA path).
    """
    rx = _wrap(positions[i, 0] - positions[j, 0], bx)
    ry = _wrap(positions[i, 1] - positions[j, 1], by)
    rz = _wrap(positions[i, 2] - positions[j, 2], bz)
    vx = velocities[i, 0] - velocities[j, 0]
    vy = velocities[i, 1] - velocities[j, 1]
    vz = velocities[i, 2] - velocities[j, 2]
    b = rx * vx + ry * vy + rz * vz
    if b >= 0.0:
        return math.inf
    v2 = vx * vx + vy * vy + vz * vz
    r2 = rx * rx + ry * ry + rz * rz
    c = r2 - s2
    if c <= 0.0:  # touching (round-off) and approaching: collide now
        return 0.0
    disc = b * b - v2 * c
    if disc <= 0.0:
        return math.inf
    return c / (-b + math.sqrt(disc))  # = (-b - sqrt(disc))/v2, without cancellation


@numba.njit(cache=True, inline="always")
def collide_pair(positions, velocities, i, j, restitution, bx, by, bz):
    """Apply the restitution rule to the touching pair ``(i, j)`` (frictionless)."""
    rx = _wrap(positions[i, 0] - positions[j, 0], bx)
    ry = _wrap(positions[i, 1] - positions[j, 1], by)
    rz = _wrap(positions[i, 2] - positions[j, 2], bz)
    r = math.sqrt(rx * rx + ry * ry + rz * rz)
    nx_, ny_, nz_ = rx / r, ry / r, rz / r
    vn = ((velocities[i, 0] - velocities[j, 0]) * nx_
          + (velocities[i, 1] - velocities[j, 1]) * ny_
          + (velocities[i, 2] - velocities[j, 2]) * nz_)
    dv = 0.5 * (1.0 + restitution) * vn
    velocities[i, 0] -= dv * nx_
    velocities[i, 1] -= dv * ny_
    velocities[i, 2] -= dv * nz_
    velocities[j, 0] += dv * nx_
    velocities[j, 1] += dv * ny_
    velocities[j, 2] += dv * nz_


@numba.njit(cache=True)
def _reach(velocities, sigma, horizon):
    """Centre distance beyond which no pair can touch within ``horizon``, and the largest speed.

    ``sigma`` plus twice the largest speed times ``horizon``, with a safety margin: as long as
    no sphere gets faster, a pair farther apart than this has a contact time above ``horizon``.
    """
    v2_max = 0.0
    for i in range(velocities.shape[0]):
        v2_max = max(v2_max, velocities[i, 0] ** 2 + velocities[i, 1] ** 2
                     + velocities[i, 2] ** 2)
    v_max = math.sqrt(v2_max)
    return contact_reach(sigma, v_max, horizon), v_max


@numba.njit(cache=True)
def _earliest_contact(positions, velocities, pairs, s2, box):
    """Earliest contact time ``t >= 0`` among the candidate ``pairs`` and the pair; ``inf`` if
    none. Ties go to the first pair in the order ``(i, j)`` (the order of ``pairs``)."""
    t_min = np.inf
    pi = -1
    pj = -1
    for p in range(pairs.shape[0]):
        i = pairs[p, 0]
        j = pairs[p, 1]
        t = pair_contact_time(positions, velocities, i, j, s2, box[0], box[1], box[2])
        if t < t_min:
            t_min = t
            pi = i
            pj = j
    return t_min, pi, pj


@numba.njit(cache=True)
def _speed_above(velocities, i, v_lim):
    return velocities[i, 0] ** 2 + velocities[i, 1] ** 2 + velocities[i, 2] ** 2 > v_lim * v_lim


@numba.njit(cache=True)
def advance_collisions(positions, velocities, dt, sigma, restitution, box):
    """Move spheres by ``dt`` with hard-sphere collisions at contact distance ``sigma``.

    Event-driven within the step: find the earliest contact, move everyone to it, apply the
    restitution rule (:func:`collide_pair`), repeat. Positions are wrapped into the box.
    The contacts are looked for among the pairs that can touch within the step
    (:func:`_reach`, :func:`near_pairs`), found once per step and again only when a collision
    makes a sphere faster than every sphere was; the earliest contact among all pairs is
    always among them, so the result is that of a search over all pairs, at a cost that grows
    with the number of spheres. Returns the number of collisions; raises when more than
    ``MAX_EVENTS_PER_PARTICLE * N`` occur in one step (inelastic collapse).
    """
    n = positions.shape[0]
    remaining = dt
    events = 0
    max_events = MAX_EVENTS_PER_PARTICLE * max(n, 1)
    s2 = sigma * sigma
    reach, v_lim = _reach(velocities, sigma, remaining)
    pairs = near_pairs(positions, reach, box)
    while True:
        t, i, j = _earliest_contact(positions, velocities, pairs, s2, box)
        if t > remaining:
            t = remaining
            i = -1
        for p in range(n):
            for a in range(3):
                positions[p, a] += velocities[p, a] * t
        remaining -= t
        if i < 0:
            break
        collide_pair(positions, velocities, i, j, restitution, box[0], box[1], box[2])
        events += 1
        if events > max_events:
            raise RuntimeError("too many collisions in one time step (inelastic collapse)")
        if _speed_above(velocities, i, v_lim) or _speed_above(velocities, j, v_lim):
            reach, v_lim = _reach(velocities, sigma, remaining)
            pairs = near_pairs(positions, reach, box)
    for p in range(n):
        for a in range(3):
            positions[p, a] -= box[a] * math.floor(positions[p, a] / box[a])
    return events


def check_no_overlap(positions: np.ndarray, sigma: float, box: np.ndarray,
                     tol: float = 1e-9) -> float:
    """Smallest centre distance divided by ``sigma``; ValueError if below ``1 - tol``."""
    r = positions[:, None, :] - positions[None, :, :]
    r -= box * np.round(r / box)
    dist = np.sqrt((r * r).sum(-1))
    np.fill_diagonal(dist, np.inf)
    ratio = float(dist.min() / sigma) if positions.shape[0] > 1 else math.inf
    if ratio < 1.0 - tol:
        raise ValueError(f"spheres overlap: smallest distance/contact distance = {ratio:.6g} < 1")
    return ratio
