# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Geared DC motor and the boards' position servo."""

import math

from hexapod_compliance.hardware.motor import JointServo, MotorParameters, RPM
from hypothesis import given, strategies as st
import numpy as np
import pytest


def test_table3_in_si_units():
    motor = MotorParameters()
    assert motor.back_emf_constant == pytest.approx(1.0 / (563.0 * RPM))
    # A motor's back-EMF constant equals its torque constant in SI units: Table 3 agrees.
    assert motor.back_emf_constant == pytest.approx(motor.torque_constant, rel=0.01)
    assert motor.reflected_inertia == pytest.approx(2.19e-7 * 200 ** 2)


def test_limits_follow_from_supply_and_current_limit():
    motor = MotorParameters(supply_voltage=24.0, current_limit=2.0)
    assert motor.stall_torque == pytest.approx(0.7 * 200 * 0.017 * 2.0)
    assert motor.no_load_speed == pytest.approx(24.0 / (motor.back_emf_constant * 200))
    servo = JointServo(motor)
    at_speed = servo.step(target=10.0, position=0.0, velocity=motor.no_load_speed)
    assert at_speed.current == pytest.approx(0.0, abs=1e-9)   # back-EMF eats the supply


@given(target=st.floats(-3, 3), position=st.floats(-3, 3), velocity=st.floats(-20, 20))
def test_servo_never_exceeds_voltage_current_or_torque(target, position, velocity):
    servo = JointServo()
    motor = servo.parameters
    out = servo.step(target, position, velocity)
    assert abs(out.voltage) <= motor.supply_voltage
    assert abs(out.current) <= motor.current_limit + 1e-12
    damping = motor.efficiency * motor.gear_ratio ** 2 * motor.rotor_damping * abs(velocity)
    assert abs(out.torque) <= motor.stall_torque + damping + 1e-9
    assert out.power >= 0.0


def test_servo_pulls_towards_the_target_and_unpowered_only_damps():
    servo = JointServo()
    assert servo.step(1.0, 0.9, 0.0).torque > 0.0
    assert servo.step(1.0, 1.1, 0.0).torque < 0.0
    free = servo.step(1.0, 0.0, 2.0, powered=False)
    assert free.torque < 0.0 and free.power == 0.0 and free.current == 0.0
    assert math.isfinite(free.torque)


@given(st.lists(st.tuples(st.floats(-3, 3), st.floats(-3, 3), st.floats(-20, 20), st.booleans()),
                min_size=1, max_size=18))
def test_one_call_for_all_joints_equals_a_call_per_joint(joints):
    servo = JointServo()
    target, position, velocity, powered = (np.array(column) for column in zip(*joints))
    together = servo.step(target, position, velocity, powered)
    for i, (t, q, w, on) in enumerate(joints):
        alone = servo.step(t, q, w, on)
        for name in ('torque', 'voltage', 'current', 'power'):
            assert getattr(together, name)[i] == pytest.approx(float(getattr(alone, name)))
