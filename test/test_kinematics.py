# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Leg kinematics: closed form against the D-H chain, FK/IK round trip, Jacobian, limits."""

import math

from hexapod_compliance.locomotion.body import geometry_for, hexapod_geometry, rig_geometry
from hexapod_compliance.locomotion.kinematics import (
    dh_forward, JOINT_LIMITS, L2, L3, LegKinematics, UnreachableTarget)
from hypothesis import given, settings, strategies as st
import numpy as np
from numpy.testing import assert_allclose
import pytest

LIMITS = JOINT_LIMITS


def joints_in_limits():
    return st.tuples(*(st.floats(float(lo), float(hi)) for lo, hi in LIMITS))


@given(joints_in_limits())
def test_closed_form_equals_the_dh_chain(joints):
    assert_allclose(LegKinematics(side=1).forward(joints), dh_forward(joints), atol=1e-12)


@given(joints_in_limits())
def test_right_leg_is_the_mirror_of_the_left(joints):
    left = LegKinematics(side=1).forward(joints)
    right = LegKinematics(side=-1).forward(joints)
    assert_allclose(right, left * np.array([1.0, -1.0, 1.0]), atol=1e-15)


@settings(max_examples=300)
@given(joints_in_limits(), st.sampled_from([1, -1]))
def test_inverse_recovers_every_pose_in_the_joint_limit_box(joints, side):
    leg = LegKinematics(side=side)
    foot = leg.forward(joints)
    solution = leg.inverse(foot)
    assert solution.reachable
    assert leg.within_limits(solution.joints)
    assert_allclose(leg.forward(solution.joints), foot, atol=1e-9)
    assert_allclose(solution.joints, joints, atol=1e-6)


@given(joints_in_limits(), st.sampled_from([1, -1]))
def test_jacobian_matches_finite_differences(joints, side):
    leg = LegKinematics(side=side)
    q = np.array(joints)
    step = 1e-6
    numeric = np.column_stack([
        (leg.forward(q + step * e) - leg.forward(q - step * e)) / (2 * step) for e in np.eye(3)])
    assert_allclose(leg.jacobian(q), numeric, atol=1e-8)


def test_nominal_rig_stance_is_inside_the_limits():
    """Body height 0.2 m and a 0.15 m stride are reachable (DESIGN section 5)."""
    leg = LegKinematics()
    for x in (-0.075, 0.0, 0.075):
        for height in (0.17, 0.2, 0.22):
            solution = leg.inverse([x, 0.0, -height])
            assert solution.reachable, (x, height)
    straight_down = leg.inverse([0.0, 0.0, -0.2]).joints
    assert_allclose(np.degrees(straight_down), [0.0, 131.77, 109.11], atol=0.01)


@pytest.mark.parametrize('target', [
    [0.0, 0.0, -(L2 + L3) - 0.05],   # beyond full extension
    [0.0, 0.0, -0.02],               # closer than the folded knee allows
    [0.2, 0.0, -0.05],               # in reach, but the hip would leave its limits
    [0.0, 0.2, -0.1],                # root angle beyond 45 deg
])
def test_unreachable_target_gives_a_clamped_pose_and_a_flag(target):
    leg = LegKinematics()
    solution = leg.inverse(target)
    assert not solution.reachable
    assert leg.within_limits(solution.joints)
    assert np.all(np.isfinite(solution.joints))
    assert solution.position_error > 1e-3
    assert_allclose(np.linalg.norm(leg.forward(solution.joints) - target),
                    solution.position_error)
    with pytest.raises(UnreachableTarget, match='out of reach'):
        leg.inverse_or_raise(target)


@pytest.mark.parametrize('bad', [[math.nan, 0.0, -0.2], [0.0, math.inf, -0.2], [0.0, 0.0]])
def test_non_finite_or_malformed_input_is_refused(bad):
    leg = LegKinematics()
    with pytest.raises(ValueError):
        leg.inverse(bad)
    with pytest.raises(ValueError):
        leg.forward(bad)


def test_a_target_beyond_reach_gives_the_longest_leg_not_a_folded_one():
    leg = LegKinematics()
    d_min, d_max = leg.reach()
    far = leg.inverse([0.0, 0.0, -0.3])
    assert not far.reachable
    assert far.joints[2] == pytest.approx(LIMITS[2, 1])             # knee at its most open
    assert np.linalg.norm(leg.forward(far.joints)) == pytest.approx(d_max)
    near = leg.inverse([0.0, 0.0, -0.05])
    assert near.joints[2] == pytest.approx(LIMITS[2, 0])
    assert np.linalg.norm(leg.forward(near.joints)) == pytest.approx(d_min)


def test_clamp_keeps_commands_inside_the_limits():
    leg = LegKinematics()
    clamped = leg.clamp([1.0, 0.0, 4.0])
    assert_allclose(clamped, [LIMITS[0, 1], LIMITS[1, 0], LIMITS[2, 1]])
    with pytest.raises(ValueError):
        leg.clamp([math.nan, 1.5, 1.5])


def test_body_geometry_of_both_robots():
    rig = rig_geometry()
    assert rig.leg_names == ('front', 'rear')
    hexapod = hexapod_geometry()
    assert hexapod.leg_names == ('lf', 'lm', 'lr', 'rf', 'rm', 'rr')
    for body in (rig, hexapod):
        for name in body.leg_names:
            leg = body.leg(name)
            foot = body.nominal_foot(name)
            assert foot[2] == pytest.approx(-0.2)
            solution = leg.kinematics.inverse(leg.body_to_leg(foot))
            assert solution.reachable
            assert_allclose(leg.foot_in_body(solution.joints), foot, atol=1e-12)
    # Right legs abduct towards -y.
    rf = hexapod.leg('rf')
    assert rf.kinematics.forward([0.3, 2.3, 1.9])[1] < 0.0
    with pytest.raises(KeyError, match='legs are'):
        rig.leg('lf')
    with pytest.raises(ValueError):
        geometry_for('quadruped')
