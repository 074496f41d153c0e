# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Force distribution: least norm, balance, friction cones, graceful degradation."""

import math

from hexapod_compliance.control.force_distribution import (
    ForceDistribution, inside_cone, support_margin)
from hexapod_compliance.locomotion.body import hexapod_geometry
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
from scipy.optimize import minimize

GEOMETRY = hexapod_geometry(spread=0.0)                # feet under the mounts: round numbers
FEET = {leg: GEOMETRY.nominal_foot(leg) - np.array([0.0, 0.0, 0.015])
        for leg in GEOMETRY.leg_names}
TRIPOD = ('lf', 'rm', 'lr')


def wrench_of(forces, positions):
    total = sum(forces.values(), np.zeros(3))
    moment = sum((np.cross(positions[leg], f) for leg, f in forces.items()), np.zeros(3))
    return total, moment


def test_without_a_moment_the_load_is_shared_by_the_weights():
    weights = {'lf': 1.0, 'lm': 0.5, 'lr': 0.25, 'rf': 1.0, 'rm': 0.5, 'rr': 0.25}
    distribution = ForceDistribution(balance_moments=False)
    result = distribution.solve(FEET, weights, (0.0, 0.0, 35.0))
    assert result.balanced
    for leg, w in weights.items():
        assert result.forces[leg] == pytest.approx([0.0, 0.0, 35.0 * w / 3.5], abs=1e-4)


def test_a_tripod_balances_weight_and_moment_exactly():
    """Three vertical forces, three equations (F_z, M_x, M_y): one answer."""
    moment = np.array([0.3, -0.5, 0.0])
    result = ForceDistribution().solve(FEET, dict.fromkeys(TRIPOD, 1.0), (0, 0, 48.3), moment)
    matrix = np.array([[1.0] * 3, [FEET[leg][1] for leg in TRIPOD],
                       [-FEET[leg][0] for leg in TRIPOD]])
    expected = np.linalg.solve(matrix, [48.3, moment[0], moment[1]])
    assert result.balanced and result.margin_m > 0.0
    assert [result.forces[leg][2] for leg in TRIPOD] == pytest.approx(expected, abs=1e-3)
    total, achieved = wrench_of(result.forces, FEET)
    assert total == pytest.approx([0.0, 0.0, 48.3], abs=1e-3)
    assert achieved == pytest.approx(moment, abs=1e-3)


def pyramid_qp(positions, weights, force, moment, mu, f_max, floors):
    """Pose the same problem to a general solver (SLSQP), the pyramid as constraints."""
    legs = list(weights)

    def split(x):
        return {leg: x[3 * i:3 * i + 3] for i, leg in enumerate(legs)}

    def balance(x):
        total, achieved = wrench_of(split(x), positions)
        return np.r_[total - force, achieved - moment]

    def cones(x):
        rows = []
        for i, leg in enumerate(legs):
            fx, fy, fz = x[3 * i:3 * i + 3]
            floor = floors.get(leg, 0.0)
            rows += [mu * (fz - floor) - sx * fx - sy * fy for sx in (-1, 1) for sy in (-1, 1)]
            rows += [fz - floor, f_max - fz]
        return np.array(rows)
    # Both constraints are linear: their matrices, read column by column, are exact gradients
    # (SLSQP's finite differences once stalled it: "positive directional derivative").
    size = 3 * len(legs)
    columns = np.eye(size)
    a_eq = np.column_stack([balance(e) - balance(np.zeros(size)) for e in columns])
    a_in = np.column_stack([cones(e) - cones(np.zeros(size)) for e in columns])
    scale = np.repeat([1.0 / weights[leg] for leg in legs], 3)
    x0 = np.tile([0.0, 0.0, force[2] / len(legs)], len(legs))
    result = minimize(lambda x: float(x @ (scale * x)), x0, jac=lambda x: 2.0 * scale * x,
                      method='SLSQP',
                      constraints=[{'type': 'eq', 'fun': balance, 'jac': lambda x: a_eq},
                                   {'type': 'ineq', 'fun': cones, 'jac': lambda x: a_in}],
                      options={'ftol': 1e-12, 'maxiter': 500})
    assert result.success
    return split(result.x), result.fun


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(0.2, 1.0), min_size=6, max_size=6),
       st.floats(-1.5, 1.5), st.floats(-1.5, 1.5), st.floats(-3.0, 3.0), st.floats(-3.0, 3.0))
def test_the_least_norm_answer_matches_a_general_qp_solver(weights, m_x, m_y, f_x, f_y):
    weights = dict(zip(GEOMETRY.leg_names, weights))
    force, moment = np.array([f_x, f_y, 48.3]), np.array([m_x, m_y, 0.0])
    floors = {'lf': 2.0}
    result = ForceDistribution(0.5, 40.0).solve(FEET, weights, force, moment, floors)
    oracle, best = pyramid_qp(FEET, weights, force, moment, 0.5, 40.0, floors)
    assert result.balanced
    ours = sum(result.forces[leg] @ result.forces[leg] / weights[leg] for leg in weights)
    assert ours == pytest.approx(best, rel=1e-3, abs=1e-3)
    for leg in weights:
        assert result.forces[leg] == pytest.approx(oracle[leg], abs=0.05)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.booleans(), min_size=6, max_size=6),
       st.lists(st.floats(0.0, 1.0), min_size=6, max_size=6),
       st.floats(-20.0, 20.0), st.floats(-20.0, 20.0), st.floats(0.0, 200.0),
       st.floats(-20.0, 20.0), st.floats(-20.0, 20.0), st.floats(-2.0, 2.0))
def test_no_force_ever_leaves_its_cone_or_limit(support, weights, f_x, f_y, f_z, m_x, m_y, m_z):
    """Whatever is asked (also the impossible), the forces stay in the cones and limits."""
    weights = {leg: w if s else 0.0 for leg, s, w in zip(GEOMETRY.leg_names, support, weights)}
    floors = dict.fromkeys(GEOMETRY.leg_names, 1.0)
    distribution = ForceDistribution(0.5, 50.0)
    result = distribution.solve(FEET, weights, (f_x, f_y, f_z), (m_x, m_y, m_z), floors)
    assert set(result.forces) == {leg for leg, w in weights.items() if w > 0.0}
    for leg, f in result.forces.items():
        assert inside_cone(f, 0.5, slack=1e-6), (leg, f)
        assert 1.0 - 1e-6 <= f[2] <= 50.0 + 1e-6
    total, moment = wrench_of(result.forces, FEET)
    achieved = np.r_[total, moment]
    assert np.allclose(result.residual, np.r_[f_x, f_y, f_z, m_x, m_y, m_z] - achieved,
                       atol=1e-6)
    if result.balanced:
        assert np.max(np.abs(result.residual)) < 0.05


def weighted_least_norm(positions, weights, force, moment):
    """Return the equality-constrained answer ``f = W A^T (A W A^T)^-1 (F, M)``, no bounds."""
    legs = list(weights)
    rows = np.zeros((6, 3 * len(legs)))
    for i, leg in enumerate(legs):
        x, y, z = positions[leg]
        rows[:3, 3 * i:3 * i + 3] = np.eye(3)
        rows[3:, 3 * i:3 * i + 3] = [[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]]
    spread = rows * np.repeat([weights[leg] for leg in legs], 3)
    forces = spread.T @ np.linalg.solve(spread @ rows.T, np.r_[force, moment])
    return {leg: forces[3 * i:3 * i + 3] for i, leg in enumerate(legs)}


@settings(max_examples=60)
@given(st.lists(st.floats(0.2, 1.0), min_size=6, max_size=6),
       st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0))
def test_inside_the_cones_the_answer_is_the_weighted_least_norm_one(weights, m_x, m_y,
                                                                    f_x, f_y):
    """A wrench the cones hold with room: the textbook answer, to a micronewton."""
    weights = dict(zip(GEOMETRY.leg_names, weights))
    force, moment = np.array([f_x, f_y, 48.3]), np.array([m_x, m_y, 0.0])
    expected = weighted_least_norm(FEET, weights, force, moment)
    assert all(inside_cone(f, 0.4) and 0.0 < f[2] < 40.0 for f in expected.values())
    result = ForceDistribution(0.5, 40.0).solve(FEET, weights, force, moment)
    assert result.balanced
    for leg in weights:
        assert result.forces[leg] == pytest.approx(expected[leg], abs=1e-6)


def test_a_wrench_one_cone_can_hold_is_held_whole():
    """One foot asked for a force inside its pyramid: all of it (BVLS once stopped 1.1 N short)."""
    force = np.array([8.494, 3.678, 34.93])
    result = ForceDistribution(0.5, 60.0, balance_moments=False).solve(
        FEET, {'lf': 0.44}, force, min_normal={'lf': 0.85})
    assert result.balanced
    assert result.forces['lf'] == pytest.approx(force, abs=1e-6)


def test_a_poor_support_polygon_degrades_to_the_nearest_balance():
    """Two feet on one side cannot hold the body's weight at the centre: say so, stay in cones."""
    feet = {leg: FEET[leg] for leg in ('lf', 'lr')}
    assert support_margin([f[:2] for f in feet.values()]) == pytest.approx(-0.1)
    result = ForceDistribution(0.5, 60.0).solve(feet, dict.fromkeys(feet, 1.0), (0, 0, 48.3))
    assert not result.balanced and result.margin_m < 0.0
    # The feet lean their forces towards the centre as far as friction lets them: the roll
    # moment is nearly balanced, at the price of a sideways force and less lift.
    assert result.residual[1] > 5.0 and result.residual[2] > 5.0
    assert all(inside_cone(f, 0.5) for f in result.forces.values())
    assert all(f[1] == pytest.approx(-0.5 * f[2] / 1.0, rel=0.1) or f[1] < 0.0
               for f in result.forces.values())


def test_a_force_limit_is_never_exceeded():
    result = ForceDistribution(0.5, 10.0).solve(FEET, dict.fromkeys(TRIPOD, 1.0), (0, 0, 48.3))
    assert not result.balanced
    assert all(f[2] <= 10.0 + 1e-9 for f in result.forces.values())
    assert result.residual[2] >= 48.3 - 30.0 - 1e-6          # three legs at the limit at most


def test_support_margin_of_the_tripod_and_of_the_hexagon():
    tripod = [FEET[leg][:2] for leg in TRIPOD]
    # Triangle (0.2, 0.1), (0, -0.1), (-0.2, 0.1): the origin is 0.1 / sqrt(2) from the
    # slanted edges... and 0.1 from the left edge y = 0.1.
    assert support_margin(tripod) == pytest.approx(min(0.1, 0.1 / math.hypot(1.0, 1.0)))
    assert support_margin([f[:2] for f in FEET.values()]) == pytest.approx(0.1)
    assert support_margin([[0.3, 0.1], [0.5, 0.1], [0.4, 0.3]]) < -0.3
    assert support_margin([]) == -math.inf


def test_bad_input_is_refused():
    distribution = ForceDistribution()
    with pytest.raises(ValueError, match='finite'):
        distribution.solve(FEET, dict.fromkeys(TRIPOD, 1.0), (0.0, 0.0, math.nan))
    with pytest.raises(ValueError, match='friction'):
        ForceDistribution(friction_coefficient=0.0)
    with pytest.raises(ValueError, match='max_normal_force'):
        ForceDistribution(max_normal_force=-1.0)
    assert distribution.solve(FEET, {}, (0.0, 0.0, 0.0)).balanced
