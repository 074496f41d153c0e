# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Position-based impedance on a simulated spring ground."""

import math

from hexapod_compliance.control.impedance import ImpedanceFilter
import numpy as np
import pytest

M_D, B_D, K_D = 1.0, 150.0, 200.0


def press_on_spring(k_e, rate_hz, x_r=0.25, x_e=0.2, seconds=4.0, contact_stiffness=None):
    """Foot follows the command exactly; the ground pushes back with k_e (x - x_e)."""
    impedance = ImpedanceFilter(M_D, B_D, K_D)
    dt = 1.0 / rate_hz
    x = x_e
    impedance.reset(x - x_r)
    stiffness = k_e if contact_stiffness is None else contact_stiffness
    forces = []
    for _ in range(int(seconds * rate_hz)):
        force = k_e * max(0.0, x - x_e)
        forces.append(force)
        x = float(impedance.update(dt, [force], [x_r], [x], stiffness)[0])
    return np.array(forces)


@pytest.mark.parametrize('rate_hz', [100.0, 250.0, 1000.0])
@pytest.mark.parametrize('k_e', [1.0e3, 1.0e4, 1.0e5, 1.0e6])
def test_settles_at_the_equivalent_stiffness_force(k_e, rate_hz):
    """F_ss = k_eq (x_r - x_e), k_eq = k_d k_e / (k_d + k_e), stable from 1 kN/m to 1 MN/m."""
    forces = press_on_spring(k_e, rate_hz, seconds=6.0)
    k_eq = K_D * k_e / (K_D + k_e)
    expected = k_eq * 0.05
    assert forces[-1] == pytest.approx(expected, rel=1e-3)
    tail = forces[-int(rate_hz):]
    assert np.ptp(tail) < 1e-3 * expected
    assert np.all(np.isfinite(forces))


@pytest.mark.parametrize('rate_hz', [100.0, 1000.0])
def test_stability_bound_without_the_stiffness_prediction(rate_hz):
    """With K = 0 the loop is stable below 4 m/Ts^2 + 2 b/Ts + k_d and diverges above it."""
    dt = 1.0 / rate_hz
    bound = 4.0 * M_D / dt ** 2 + 2.0 * B_D / dt + K_D
    stable = press_on_spring(0.8 * bound, rate_hz, seconds=3.0, contact_stiffness=0.0)
    assert np.ptp(stable[-50:]) < 1e-2
    unstable = press_on_spring(1.3 * bound, rate_hz, seconds=3.0, contact_stiffness=0.0)
    assert np.ptp(unstable[-50:]) > 1.0
    # A stiffness estimate of half the real one is enough to stabilise the same ground.
    rescued = press_on_spring(1.3 * bound, rate_hz, seconds=3.0, contact_stiffness=0.65 * bound)
    assert np.ptp(rescued[-50:]) < 1e-2


def test_free_space_deviation_decays_and_the_command_follows_the_reference():
    impedance = ImpedanceFilter(M_D, B_D, K_D)
    impedance.reset(deviation=0.02)
    for k in range(2000):
        reference = 0.2 + 0.01 * math.sin(0.01 * k)
        command = impedance.update(0.01, [0.0], [reference])
    assert command[0] == pytest.approx(reference, abs=1e-6)


def test_several_axes_with_their_own_gains():
    impedance = ImpedanceFilter(m_d=[1.0, 2.0, 1.0], b_d=[150.0, 100.0, 50.0],
                                k_d=[200.0, 400.0, 800.0], axes=3)
    force = np.array([2.0, 4.0, -8.0])
    for _ in range(5000):
        command = impedance.update(0.01, force, np.zeros(3))
    np.testing.assert_allclose(command, -force / np.array([200.0, 400.0, 800.0]), rtol=1e-6)


@pytest.mark.parametrize('gains', [{'m_d': 0.0}, {'b_d': -1.0}, {'k_d': math.nan}])
def test_invalid_gains_are_refused_and_the_old_ones_kept(gains):
    impedance = ImpedanceFilter(M_D, B_D, K_D)
    arguments = {'m_d': M_D, 'b_d': B_D, 'k_d': K_D, **gains}
    with pytest.raises(ValueError, match='positive'):
        impedance.configure(**arguments)
    assert (impedance.m_d[0], impedance.b_d[0], impedance.k_d[0]) == (M_D, B_D, K_D)
    with pytest.raises(ValueError, match='dt'):
        impedance.update(0.0, [0.0], [0.0])
