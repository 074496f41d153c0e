# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Active compliance (hexapod paper eq. 3-4): the law, its stability, the load-sinkage fit."""

import math

from hexapod_compliance.control.active_compliance import compliance_reference, SinkageEstimator
from hexapod_compliance.control.force_tracking import ForceTrackingConfig, ForceTrackingController
from hexapod_compliance.locomotion.body import hexapod_geometry
from hexapod_compliance.locomotion.gait import GaitGenerator, GaitInputs, GaitParameters
from hexapod_compliance.sim.point_foot import simulate_point_foot
from hexapod_compliance.sim.soil import ElasticSoil
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

SURFACE = 0.2
F_P = 12.0
COMPLIANCE = 2.0e-3


def compliant():
    return ForceTrackingController(ForceTrackingConfig(mode='active_compliance',
                                                       compliance_m_per_n=COMPLIANCE))


@pytest.mark.parametrize('k_e', [4.0e2, 3.0e3, 1.0e5])
def test_the_foot_settles_where_eq3_puts_it_without_oscillating(k_e):
    """
    Eq. 3, x = x_p - Lambda (F - F_p), on ground F = k_e (x - surface), foam to hard ground.

    On hard ground the implicit step's press/retreat dead band (a step that would press with
    the pressing stiffness but retreat with the unloading one holds) leaves up to 3 %.
    """
    planned = SURFACE + 0.002
    run = simulate_point_foot(compliant(), ElasticSoil(k_e), SURFACE, F_P, duration=4.0,
                              start_depth=planned)
    expected = k_e * (planned - SURFACE + COMPLIANCE * F_P) / (1.0 + COMPLIANCE * k_e)
    tail = run.force[-100:]
    assert tail.mean() == pytest.approx(expected, rel=0.03)
    assert np.ptp(tail) < 0.02 * expected + 0.05                 # settled, no limit cycle


@pytest.mark.parametrize('k_e', [4.0e2, 3.0e3])
def test_with_the_sinkage_in_the_plan_the_planned_load_is_reached(k_e):
    """Eq. 4: the plan lowered by s_p = F_p / k_e makes the force the planned one."""
    planned = SURFACE + F_P / k_e
    run = simulate_point_foot(compliant(), ElasticSoil(k_e), SURFACE, F_P, duration=6.0,
                              start_depth=SURFACE + 1e-3)
    assert run.force[-1] < 0.9 * F_P                             # not without compensation
    run = simulate_point_foot(compliant(), ElasticSoil(k_e), SURFACE, F_P, duration=6.0,
                              start_depth=planned)
    assert run.force[-100:].mean() == pytest.approx(F_P, rel=0.02)


def test_compliance_reference_is_eq3s_rest_point():
    assert compliance_reference(0.2, 1e-3, 12.0) == pytest.approx(0.212)


@settings(max_examples=30, deadline=None)
@given(st.floats(100.0, 1e5), st.floats(0.05, 0.3))
def test_the_fit_finds_the_compliance_of_linear_soil(stiffness, surface):
    estimator = SinkageEstimator(forgetting=0.99)
    estimator.touch_down(surface)
    for load in np.linspace(0.0, 24.0, 60):
        estimator.update(surface - load / stiffness, load)
    assert estimator.compliance == pytest.approx(1.0 / stiffness, rel=1e-6)
    assert estimator.stiffness == pytest.approx(stiffness, rel=1e-6)
    assert estimator.expected_sinkage(12.0) == pytest.approx(
        min(12.0 / stiffness, estimator.max_sinkage), rel=1e-6)


def test_the_fit_forgets_old_soil_ignores_bad_samples_and_is_bounded():
    estimator = SinkageEstimator(forgetting=0.95, min_load=2.0, max_sinkage=0.03)
    assert estimator.compliance == 0.0 and estimator.stiffness == math.inf
    estimator.update(0.1, 10.0)                       # before any touchdown: nothing to fit
    assert estimator.compliance == 0.0
    estimator.touch_down(0.0)
    for load in np.linspace(2.0, 20.0, 50):           # soft soil: 1 kN/m
        estimator.update(-load / 1.0e3, load)
    for bad in (math.nan, math.inf):
        estimator.update(bad, 10.0)
        estimator.update(-0.01, bad)
    estimator.update(-0.5, 1.0)                       # below the least load: contact noise
    assert estimator.compliance == pytest.approx(1e-3, rel=1e-6)
    assert estimator.expected_sinkage(100.0) == 0.03             # bounded by the leg's reach
    assert estimator.expected_sinkage(-5.0) == 0.0
    estimator.lift_off()
    estimator.touch_down(-0.02)
    for load in np.linspace(2.0, 20.0, 200):          # then hard ground: 100 kN/m
        estimator.update(-0.02 - load / 1.0e5, load)
    assert estimator.compliance < 2e-5
    for bad in ({'forgetting': 0.0}, {'min_load': -1.0}, {'max_sinkage': -0.01}):
        with pytest.raises(ValueError):
            SinkageEstimator(**bad)


def test_the_gait_learns_the_sinkage_lowers_the_stance_feet_and_lifts_the_swing_higher():
    """Feet that sink into 400 N/m foam under their loads: fit, plan lower, clear higher."""
    geometry = hexapod_geometry()
    parameters = GaitParameters(gait='tripod', cycle_s=4.0, duty_factor=0.55, stride_m=0.08,
                                load_ramp_s=0.2, body_weight_n=48.3, max_sinkage_m=0.06)
    gait = GaitGenerator(geometry, parameters)
    height = 0.215
    stiffness = 400.0
    plans = None
    for _ in range(100):                              # stand on foam, sinking under the load
        loads = {leg: 0.0 if plans is None else plans[leg].desired_force
                 for leg in geometry.leg_names}       # touchdown, then the planned loads
        feet = {leg: geometry.nominal_foot(leg) - np.array([0.0, 0.0, loads[leg] / stiffness])
                for leg in geometry.leg_names}
        plans = gait.update(0.01, GaitInputs(
            np.zeros(3), 0.0, dict.fromkeys(geometry.leg_names, True), {}, height, 0.0,
            walking=False, feet=feet, normal_forces=loads))
    for leg, plan in plans.items():
        assert gait.sinkage[leg].stiffness == pytest.approx(stiffness, rel=1e-3)
        assert plan.reference[2] == pytest.approx(
            geometry.nominal_foot(leg)[2] - plan.desired_force / stiffness, abs=1e-6)
    assert gait.loads.clearance('lf') == pytest.approx(
        parameters.clearance_m + 48.3 / 3 / stiffness)
    off = GaitGenerator(geometry, GaitParameters(gait='tripod', cycle_s=4.0, duty_factor=0.55,
                                                 body_weight_n=48.3))
    assert off.parameters.max_sinkage_m == 0.0
    assert off.loads.clearance('lf') == off.parameters.clearance_m
