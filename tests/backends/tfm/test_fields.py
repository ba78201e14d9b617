"""KT-TFM initial fields: the filtered particle state keeps its volume and kinetic energy."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hcsflow.backends.tfm.fields import fields_from_particles

PHI, E, RE = 0.2, 0.9, 5.0


def test_filtered_initial_fields_keep_the_particle_kinetic_energy():
    from hcsflow.placement import random_state

    box = 6.0
    pos, vel = random_state(PHI, box, 7)
    fields = fields_from_particles(pos, vel, box, 6, 4.0)
    assert np.all(fields.theta >= 0.0)
    cell_volume = (box / 6) ** 3
    # sum_c alpha_c (3 Theta_c + |u_c|^2) V_c = V_p sum_i |v_i|^2 (weights sum to 1 per particle)
    lhs = np.sum(fields.alpha * (3 * fields.theta + np.sum(fields.velocity**2, axis=0)))
    rhs = np.pi / 6 * np.sum(vel**2) / cell_volume
    assert lhs == pytest.approx(rhs, rel=1e-10)
    # volume: sum alpha V_c = N pi/6
    assert np.sum(fields.alpha) * cell_volume == pytest.approx(len(pos) * np.pi / 6, rel=1e-12)


def test_generated_state_is_the_shared_state_of_the_replicate(tiny_initial_state):
    """Without an initial-state file the TFM filters the state of its (phi, L*, seed,
    replicate), the same one the other methods read from the shared file: bit for bit."""
    from hcsflow.backends.tfm.fields import load_initial_fields
    from hcsflow.backends.tfm.settings import TfmSettings
    from hcsflow.case import RunCase

    case = RunCase(PHI, E, RE, 6.0, 1.0, seed=11, replicate=2)
    settings = TfmSettings(n_modes=2)
    generated = load_initial_fields("particles", case, settings)
    shared = load_initial_fields(tiny_initial_state, case, settings)
    for name in ("alpha", "velocity", "theta"):
        np.testing.assert_array_equal(getattr(generated, name), getattr(shared, name))
    other = load_initial_fields("particles", RunCase(PHI, E, RE, 6.0, 1.0, seed=11), settings)
    assert not np.array_equal(other.alpha, generated.alpha)
    with pytest.raises(ValueError, match="has replicate = 2, but the run asks for replicate = 0"):
        load_initial_fields(tiny_initial_state, RunCase(PHI, E, RE, 6.0, 1.0, seed=11), settings)


@pytest.mark.parametrize(("box_length", "ratio"), [(16.0, 0.36378), (24.0, 0.63799)])
def test_filter_width_read_as_sigma_damps_the_first_mode_by_the_gaussian_transform(box_length,
                                                                                   ratio):
    """``tfm.filter_width_meaning``: 4 d read as sigma instead of FWHM (sigma 1.699 d) damps the
    box's first Fourier mode of the filtered solids fraction by the Gaussian's transform
    ``exp(-k^2 (4^2 - 1.699^2)/2)``, ``k = 2 pi/L`` (closed form typed here: 0.36378 at L* 16,
    the issue's "about 2.7x smaller", 0.63799 at L* 24); tolerance 1e-4 (measured 1e-8)."""
    from hcsflow.backends.tfm.fields import filter_fwhm
    from hcsflow.backends.tfm.settings import TfmSettings
    from hcsflow.initial import load_state

    sigma_fwhm = 4.0 / (2.0 * math.sqrt(2.0 * math.log(2.0)))
    k = 2.0 * math.pi / box_length
    assert math.exp(-k * k * (16.0 - sigma_fwhm**2) / 2.0) == pytest.approx(ratio, rel=1e-4)
    pos, vel, _ = load_state(0.2, box_length, 2026, 0, None)
    first = {}
    for meaning in ("fwhm", "sigma"):
        s = TfmSettings(filter_width=4.0, filter_width_meaning=meaning)
        alpha = fields_from_particles(pos, vel, box_length, int(box_length), filter_fwhm(s)).alpha
        a = np.fft.fftn(alpha)
        first[meaning] = np.array([abs(a[1, 0, 0]), abs(a[0, 1, 0]), abs(a[0, 0, 1])])
    np.testing.assert_allclose(first["sigma"] / first["fwhm"], ratio, rtol=1e-4)
    assert filter_fwhm(TfmSettings(filter_width=4.0, filter_width_meaning="sigma")) == (
        pytest.approx(9.4193, rel=1e-4))
