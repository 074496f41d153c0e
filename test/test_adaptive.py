# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Seraji-Colbaugh ground estimator: the law, its exact step, bounds."""

import math

from hexapod_compliance.control.adaptive import GroundEstimator
from hypothesis import given, strategies as st
import pytest
from scipy.integrate import solve_ivp


def continuous_law(xi, beta, x, force):
    """Give the paper's equations in k_e, x_e, for scipy to integrate as the reference."""
    def rates(_t, state):
        k_e, x_e = state
        error = k_e * (x - x_e) - force
        return [-xi * x * error, xi * error / k_e * (x * x_e + beta)]
    return rates


@pytest.mark.parametrize('xi, dt', [(80.0, 0.01), (400.0, 0.01), (80.0, 0.001)])
def test_one_step_equals_the_continuous_law_over_the_period(xi, dt):
    estimator = GroundEstimator(k_e0=1.0e4, beta=1.0)
    estimator.reset(x_e_hat=0.195)
    x, force = 0.2, 12.0
    estimator.update(dt, x, force, xi)
    solution = solve_ivp(continuous_law(xi, 1.0, x, force), (0.0, dt), [1.0e4, 0.195],
                         rtol=1e-11, atol=1e-12)
    assert estimator.k_e_hat == pytest.approx(solution.y[0, -1], rel=1e-8)
    assert estimator.x_e_hat == pytest.approx(solution.y[1, -1], abs=1e-10)


def test_the_step_is_stable_where_forward_euler_is_not():
    """Ts xi (x^2 + beta) = 4 > 2: forward Euler would diverge; the exact step converges."""
    estimator = GroundEstimator(k_e0=1.0e4, beta=1.0)
    estimator.reset(x_e_hat=0.19)
    errors = [abs(estimator.update(0.01, 0.2, 12.0, xi=400.0 / 1.04)) for _ in range(20)]
    assert errors[-1] < 1e-9 < errors[0]


@pytest.mark.parametrize('gain, grows', [(1.5 / 1.04, False), (4.0 / 1.04, True)])
def test_the_paper_s_forward_euler_step_diverges_past_its_bound(gain, grows):
    """
    Step ``theta += -xi Ts W phi (phi^T theta - F)`` with ``step='euler'``.

    The fit error is multiplied by ``1 - Ts xi (x^2 + beta)`` per step: it grows past 2.
    """
    estimator = GroundEstimator(k_e0=1.0e4, beta=1.0, k_e_bounds=(1.0, 1.0e9),
                                x_e_bounds=(-1.0, 1.0), step='euler')
    estimator.reset(x_e_hat=0.1999)
    k_e, p, x, force, xi = 1.0e4, 1.0e4 * 0.1999, 0.2, 0.5, 100.0 * gain
    error = estimator.update(0.01, x, force, xi)
    k_e, p = k_e - xi * 0.01 * x * error, p + xi * 0.01 * 1.0 * error      # the Euler step
    assert estimator.k_e_hat == pytest.approx(k_e, rel=1e-12)
    assert estimator.k_e_hat * estimator.x_e_hat == pytest.approx(p, rel=1e-12)
    errors = [abs(estimator.update(0.01, x, force, xi)) for _ in range(5)]
    assert (errors[-1] > errors[0]) == grows
    with pytest.raises(ValueError, match='estimator step'):
        GroundEstimator(step='backward')


def test_in_si_units_the_law_corrects_the_location_and_barely_the_stiffness():
    """
    Remove the fit error through x_e_hat, since x^2 = 0.04 m^2 << beta = 1 m^2.

    Even while the foot moves by +-15 mm, k_e_hat stays within a few percent of its prior.
    """
    true_k, true_x_e = 3.0e3, 0.18
    estimator = GroundEstimator(k_e0=1.0e4, beta=1.0)
    estimator.reset(x_e_hat=0.2)
    dt, errors = 0.01, []
    for k in range(3000):
        x = 0.2 + 0.015 * math.sin(2.0 * math.pi * 0.5 * k * dt)
        errors.append(estimator.update(dt, x, true_k * (x - true_x_e), xi=80.0))
    assert estimator.k_e_hat == pytest.approx(1.0e4, rel=0.05)
    mismatch_alone = (1.0e4 - true_k) * 0.015   # error if x_e_hat did not follow, N
    assert max(abs(e) for e in errors[-500:]) < 0.1 * mismatch_alone


def test_fit_is_exact_at_the_operating_point_after_convergence():
    estimator = GroundEstimator(k_e0=1.0e5, beta=1.0)
    estimator.reset(x_e_hat=0.22)
    for _ in range(300):
        estimator.update(0.01, 0.2, 12.0, xi=80.0)
    assert estimator.predicted_force(0.2) == pytest.approx(12.0, abs=1e-9)
    k_eq = estimator.equivalent_stiffness(200.0)
    assert k_eq == pytest.approx(estimator.k_e_hat * 200.0 / (estimator.k_e_hat + 200.0))
    assert estimator.reference(12.0, 200.0) == pytest.approx(estimator.x_e_hat + 12.0 / k_eq)


@given(x=st.floats(-0.5, 0.5), force=st.floats(-1e4, 1e4), xi=st.floats(0.0, 1e4),
       dt=st.floats(1e-4, 0.1))
def test_estimates_stay_positive_bounded_and_finite(x, force, xi, dt):
    estimator = GroundEstimator(k_e0=1.0e4, k_e_bounds=(50.0, 1.0e7), x_e_bounds=(-0.1, 0.5))
    estimator.reset(x_e_hat=0.2)
    for _ in range(3):
        estimator.update(dt, x, force, xi)
    assert 50.0 <= estimator.k_e_hat <= 1.0e7
    assert -0.1 <= estimator.x_e_hat <= 0.5
    assert math.isfinite(estimator.reference(12.0, 200.0))


def test_invalid_settings_are_refused():
    with pytest.raises(ValueError, match='k_e bounds'):
        GroundEstimator(k_e_bounds=(0.0, 1.0e6))
    with pytest.raises(ValueError, match='outside'):
        GroundEstimator(k_e0=1.0e8)
    with pytest.raises(ValueError, match='beta'):
        GroundEstimator(beta=-1.0)
    with pytest.raises(ValueError, match='x_e bounds'):
        GroundEstimator(x_e_bounds=(0.3, 0.1))
