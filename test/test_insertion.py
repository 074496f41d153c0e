# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""The insertion core (eq. 5 and 6, phases, limits) and the funnel's contact, without ROS."""

import math

from hexapod_compliance.control.insertion import (
    axial_position, InsertionController, InsertionParameters, normal_tangent_velocity, Phase)
from hexapod_compliance.hardware import protocol
from hexapod_compliance.sim.boards import SimulatedToolSensor
from hexapod_compliance.sim.funnel import AXIS, Funnel
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

AXIAL = np.array([1.0, 0.0, 0.0])
LINEAR = InsertionParameters(law='linear', gains=(0.0008, 0.002, 0.002),
                             programmed_force=(-25.0, 0.0, 0.0))
forces = st.lists(st.floats(-500.0, 500.0), min_size=3, max_size=3).map(np.array)


def test_eq6_moves_along_the_surface_and_towards_it_by_the_force_error():
    p = InsertionParameters(normal_force_n=5.0, normal_gain_mps_per_n=0.002,
                            contour_speed_mps=0.01)
    alpha = math.radians(30.0)
    normal = np.array([-math.sin(alpha), -math.cos(alpha), 0.0])      # a wall at +y
    tangent = np.array([math.cos(alpha), -math.sin(alpha), 0.0])
    at_force = normal_tangent_velocity(5.0 * normal, normal, AXIAL, p)
    np.testing.assert_allclose(at_force, 0.01 * tangent, atol=1e-12)
    pressing_too_little = normal_tangent_velocity(2.0 * normal, normal, AXIAL, p)
    np.testing.assert_allclose(pressing_too_little - at_force, 0.002 * -3.0 * normal)
    assert np.dot(pressing_too_little, normal) < 0.0            # towards the wall


def test_eq6_has_no_way_along_a_face_square_to_the_tube():
    p = InsertionParameters()
    velocity = normal_tangent_velocity(np.array([-20.0, 0.0, 0.0]), -AXIAL, AXIAL, p)
    np.testing.assert_allclose(velocity, -p.normal_gain_mps_per_n * 15.0 * AXIAL)


def run(controller, force_of_travel, seconds, dt=0.01):
    """Step ``controller`` on forces that depend on its travel; return the statuses."""
    statuses, travel = [], 0.0
    for _ in range(int(seconds / dt)):
        status = controller.update(dt, force_of_travel(travel), travel)
        travel += float(status.velocity[0]) * dt
        statuses.append(status)
    return statuses


def funnel_like(travel):
    """Free until 1 cm, a 24 deg cone wall (at +y) to 5 cm, then the bore's wall only."""
    if travel < 0.01:
        return np.zeros(3)
    if travel < 0.05:
        return 5.0 * np.array([-0.41, -0.91, 0.0])
    return np.array([-0.2, -2.0, 0.0])


@pytest.mark.parametrize('parameters', [InsertionParameters(), LINEAR], ids=['eq6', 'eq5'])
def test_the_phases_run_from_approach_to_done(parameters):
    controller = InsertionController(parameters)
    assert controller.phase is Phase.IDLE
    controller.start()
    statuses = run(controller, funnel_like, 30.0)
    phases = [s.phase for s in statuses]
    order = [phase for i, phase in enumerate(phases) if i == 0 or phases[i - 1] is not phase]
    assert order == [Phase.APPROACH, Phase.FOLLOWING, Phase.ENTRY, Phase.DONE]
    approach = statuses[0].velocity
    assert approach[0] > 0.0 and approach[1] == approach[2] == 0.0   # along the axis
    assert np.all(statuses[-1].velocity == 0.0)
    assert controller.reason == 'inserted'


def test_approach_speed_is_set_by_the_programmed_force():
    p = InsertionParameters(normal_force_n=4.0, normal_gain_mps_per_n=0.002)
    controller = InsertionController(p)
    controller.start()
    status = controller.update(0.01, np.zeros(3), 0.0)
    np.testing.assert_allclose(status.velocity, [0.008, 0.0, 0.0])


@pytest.mark.parametrize('cause, force_of_travel, reason', [
    ('excessive force', lambda travel: np.array([-60.0, 0.0, 0.0]) if travel > 0.01
     else np.zeros(3), 'above'),
    ('contact lost', lambda travel: np.array([-3.0, -3.0, 0.0]) if 0.01 < travel < 0.015
     else np.zeros(3), 'contact lost'),
    ('no hole', lambda travel: np.zeros(3), 'no hole'),
])
def test_an_abort_backs_off_along_the_axis_and_stops(cause, force_of_travel, reason):
    controller = InsertionController(InsertionParameters(max_travel_m=0.05))
    controller.start()
    statuses = run(controller, force_of_travel, 60.0)
    backing = [s for s in statuses if s.phase is Phase.BACKING_OFF]
    assert backing, cause
    np.testing.assert_allclose(backing[0].velocity, [-0.02, 0.0, 0.0])
    assert reason in backing[0].reason
    assert statuses[-1].phase is Phase.ABORTED
    assert np.all(statuses[-1].velocity == 0.0)


def test_abort_and_start_answer_what_they_did():
    controller = InsertionController()
    assert controller.abort() is False                     # nothing to abort
    controller.start()
    with pytest.raises(ValueError, match='already running'):
        controller.start()
    assert controller.abort('operator') is True
    assert controller.phase is Phase.BACKING_OFF and 'operator' in controller.reason


def test_an_emergency_stop_aborts_where_the_body_is_even_while_backing_off():
    controller = InsertionController()
    controller.start()
    assert controller.abort('emergency stop', back_off=False) is True
    assert controller.phase is Phase.ABORTED
    status = controller.update(0.01, [-10.0, 0.0, 0.0])
    assert np.allclose(status.velocity, 0.0)              # no back-off motion
    controller = InsertionController()
    controller.start()
    controller.abort('asked')
    assert controller.abort('asked') is False              # backing off already
    assert controller.abort('emergency stop', back_off=False) is True
    assert controller.phase is Phase.ABORTED


def test_linear_law_that_would_not_move_is_refused_at_start():
    controller = InsertionController(InsertionParameters(law='linear'))
    with pytest.raises(ValueError, match='do not move the body'):
        controller.start()
    assert controller.phase is Phase.IDLE


@pytest.mark.parametrize('bad', [math.nan, math.inf])
def test_a_non_finite_force_is_refused_and_changes_nothing(bad):
    controller = InsertionController()
    controller.start()
    with pytest.raises(ValueError):
        controller.update(0.01, np.array([bad, 0.0, 0.0]), 0.0)
    assert controller.phase is Phase.APPROACH
    assert controller.update(0.01, np.zeros(3), 0.0).velocity[0] > 0.0


@pytest.mark.parametrize('changes, message', [
    ({'law': 'spiral'}, 'law'), ({'max_force_n': 0.5}, 'max_force_n'),
    ({'normal_force_n': 50.0}, 'below max_force_n'),
    ({'contour_speed_mps': -0.1}, r'contour_speed_mps must lie in \[0, 0.1\]'),
    ({'gains': (0.1, -0.1, 0.0)}, 'gains')])
def test_invalid_parameters_are_refused_and_the_old_ones_stay(changes, message):
    controller = InsertionController()
    with pytest.raises(ValueError, match=message):
        controller.configure(**changes)
    assert controller.parameters == InsertionParameters()


@settings(max_examples=200, deadline=None)
@given(st.lists(forces, min_size=1, max_size=40), st.sampled_from(['normal_tangent', 'linear']))
def test_no_force_sequence_gives_a_speed_above_the_limit(sequence, law):
    """Whatever the sensor says, the body is never asked to move faster than max_speed."""
    parameters = InsertionParameters(law=law, gains=(0.01, 0.05, 0.05),
                                     programmed_force=(-30.0, 0.0, 0.0), max_speed_mps=0.02)
    controller = InsertionController(parameters)
    controller.start()
    for force in sequence:
        status = controller.update(0.01, force)
        assert np.linalg.norm(status.velocity) <= 0.02 + 1e-12
        if np.linalg.norm(force) > parameters.max_force_n:
            assert status.phase in (Phase.BACKING_OFF, Phase.ABORTED)


def test_axial_position_follows_the_body_yaw():
    half = math.radians(90.0) / 2.0
    turned = (0.0, 0.0, math.sin(half), math.cos(half))       # facing +y
    assert axial_position((1.0, 2.0, 0.3), turned) == pytest.approx(2.0)
    assert axial_position((1.0, 2.0, 0.3), (0.0, 0.0, 0.0, 1.0)) == pytest.approx(1.0)


FUNNEL = Funnel(mouth=np.array([0.5, 0.0, 0.2]))


def test_the_cone_pushes_back_and_towards_the_axis():
    force, point = FUNNEL.contact([0.52, 0.05, 0.2], 0.03, np.zeros(3))
    alpha = FUNNEL.half_angle
    assert math.degrees(alpha) == pytest.approx(24.44, abs=0.01)
    direction = force / np.linalg.norm(force)
    np.testing.assert_allclose(direction, [-math.sin(alpha), -math.cos(alpha), 0.0], atol=1e-9)
    depth = (0.08 - FUNNEL.wall_radius(0.02)) * math.cos(alpha)
    assert np.linalg.norm(force) == pytest.approx(FUNNEL.stiffness * depth)
    np.testing.assert_allclose(point, [0.52, 0.08, 0.2])


def test_the_bore_pushes_across_the_axis_only_and_a_centred_tube_touches_nothing():
    force, _ = FUNNEL.contact([0.65, 0.0, 0.203], 0.03, np.zeros(3))
    assert force[0] == 0.0 and force[1] == 0.0 and force[2] < 0.0
    assert not FUNNEL.contact([0.65, 0.0, 0.2], 0.03, np.zeros(3))[0].any()
    assert FUNNEL.holds([0.65, 0.0, 0.2], 0.03, 0.02)
    assert not FUNNEL.holds([0.6, 0.0, 0.2], 0.03, 0.02)


def test_the_plate_stops_a_tube_outside_the_mouth_and_one_beside_the_plate_meets_nothing():
    force, _ = FUNNEL.contact([0.505, 0.15, 0.2], 0.03, np.zeros(3))
    np.testing.assert_allclose(force, [-FUNNEL.stiffness * 0.005, 0.0, 0.0])
    assert not FUNNEL.contact([0.505, 0.3, 0.2], 0.03, np.zeros(3))[0].any()


def test_friction_opposes_sliding_within_the_cone():
    still, _ = FUNNEL.contact([0.52, 0.05, 0.2], 0.03, np.zeros(3))
    sliding, _ = FUNNEL.contact([0.52, 0.05, 0.2], 0.03, np.array([0.0, 0.0, 0.05]))
    friction = sliding - still
    assert friction[2] == pytest.approx(-FUNNEL.friction * np.linalg.norm(still))
    assert np.dot(friction, AXIS) == pytest.approx(0.0, abs=1e-9)


def test_the_tool_sensor_sends_both_frames_with_one_sequence_number():
    sensor = SimulatedToolSensor(noise_n=0.0)
    frames = sensor.frames_due(0.0, [1.0, -2.0, 3.0, 0.1, -0.2, 0.3])
    messages = [protocol.decode(frame) for frame in frames]
    assert [type(m) for m in messages] == [protocol.ToolForce, protocol.ToolTorque]
    assert messages[0].seq == messages[1].seq
    np.testing.assert_allclose(messages[0].values, [1.0, -2.0, 3.0])
    np.testing.assert_allclose(messages[1].values, [0.1, -0.2, 0.3])
    assert sensor.frames_due(0.001, [0.0] * 6) == []          # not due yet at 100 Hz
    clipped = protocol.decode(sensor.frames_due(0.01, [900.0, 0, 0, 0, 0, 0])[0])
    assert clipped.values[0] == pytest.approx(300.0)


def sliding_on_the_cone(mu):
    """Return n, tau and the wall's force on a tube sliding along a 24.4 deg cone at +y."""
    alpha = math.atan2(0.05, 0.11)
    normal = np.array([-math.sin(alpha), -math.cos(alpha), 0.0])
    tangent = np.array([math.cos(alpha), -math.sin(alpha), 0.0])
    return normal, tangent, 5.0 * (normal - mu * tangent)


def test_friction_compensation_finds_the_true_normal_of_a_sliding_contact():
    normal, tangent, force = sliding_on_the_cone(0.3)
    plain = InsertionController(InsertionParameters())
    compensated = InsertionController(InsertionParameters(friction_coefficient=0.3))
    for controller in (plain, compensated):
        controller.start()
        for _ in range(30):
            controller.update(0.01, force, 0.0)
    assert np.degrees(np.arccos(np.dot(plain.normal, normal))) == pytest.approx(
        np.degrees(np.arctan(0.3)), abs=0.01)                # tilted by the friction angle
    np.testing.assert_allclose(compensated.normal, normal, atol=1e-9)
    velocity = normal_tangent_velocity(force, compensated.normal, AXIAL, compensated.parameters)
    along = compensated.parameters.contour_speed_mps * tangent
    np.testing.assert_allclose(velocity - along, 0.0, atol=1e-12)       # F_n = F_p here


def test_a_false_entry_on_the_funnel_goes_back_to_following():
    """A moment of bore-like force on the cone starts the entry; the cone's push ends it."""
    controller = InsertionController(InsertionParameters(entry_dwell_s=0.1))
    controller.start()
    _, _, cone = sliding_on_the_cone(0.2)
    bore = np.array([-0.1, -3.0, 0.0])
    phases = []
    for force in [cone] * 20 + [bore] * 12 + [np.zeros(3)] * 5 + [cone] * 15:
        phases.append(controller.update(0.01, force, 0.01 * len(phases) * 0.0).phase)
    assert Phase.ENTRY in phases
    assert phases[-1] is Phase.FOLLOWING and 'pushed back' in controller.reason


def test_contact_chatter_in_the_bore_still_adds_up_to_an_entry():
    controller = InsertionController(InsertionParameters(entry_dwell_s=0.1))
    controller.start()
    bore = np.array([-0.1, -3.0, 0.0])
    phases = [controller.update(0.01, force, 0.0).phase
              for force in [bore, bore, np.zeros(3)] * 10]
    assert phases[-1] is Phase.ENTRY


def test_the_funnel_mesh_follows_the_wall_it_is_drawn_for():
    vertices, indices = FUNNEL.mesh(segments=16)
    points = np.array(vertices) - FUNNEL.mouth
    radii = np.linalg.norm(points[:, 1:], axis=1)
    for s, r in zip(points[:, 0], radii):
        assert r == pytest.approx(FUNNEL.plate_radius if s == 0.0 and r > 0.1
                                  else FUNNEL.wall_radius(s))
    assert len(indices) % 3 == 0 and max(indices) == len(vertices) - 1


def held_run(controller, force_of_travel, seconds, travel, dt=0.01):
    """Step ``controller`` held (its operator gone) from ``travel``; return the statuses."""
    statuses = []
    for _ in range(int(seconds / dt)):
        status = controller.update(dt, force_of_travel(travel), travel, hold=True)
        travel += float(status.velocity[0]) * dt
        statuses.append(status)
    return statuses


@pytest.mark.parametrize('parameters', [InsertionParameters(entry_dwell_s=0.1), LINEAR],
                         ids=['eq6', 'eq5'])
def test_a_held_insertion_stands_in_every_phase_and_a_back_off_goes_on(parameters):
    """Its operator gone: no progress in approach, on the funnel or in the bore."""
    controller = InsertionController(parameters)
    controller.start()
    approach = held_run(controller, funnel_like, 1.0, 0.0)
    assert all(not np.any(s.velocity) and s.phase is Phase.APPROACH for s in approach)
    controller.update(0.01, funnel_like(0.02), 0.02)                 # on the cone
    assert controller.phase is Phase.FOLLOWING
    following = held_run(controller, funnel_like, 1.0, 0.02)
    assert all(not np.any(s.velocity) and s.phase is Phase.FOLLOWING for s in following)
    moving = controller.update(0.01, funnel_like(0.02), 0.02)
    assert np.dot(moving.velocity, AXIAL) > 0.0, 'back with its operator, it slides on'
    for _ in range(30):
        controller.update(0.01, funnel_like(0.06), 0.06)              # the bore's wall
    assert controller.phase is Phase.ENTRY
    entry = held_run(controller, funnel_like, 5.0, 0.06)
    assert all(not np.any(s.velocity) and s.phase is Phase.ENTRY for s in entry)
    controller.abort('asked')
    backing = controller.update(0.01, np.zeros(3), 0.06, hold=True)
    np.testing.assert_allclose(backing.velocity, -parameters.backoff_speed_mps * AXIAL)


def test_a_held_insertion_waits_without_contact_and_a_force_too_high_still_aborts():
    p = InsertionParameters()
    controller = InsertionController(p)
    controller.start()
    controller.update(0.01, funnel_like(0.02), 0.02)
    statuses = [controller.update(0.01, np.zeros(3), 0.02, hold=True)
                for _ in range(int(3 * p.contact_timeout_s / 0.01))]
    assert all(s.phase is Phase.FOLLOWING for s in statuses), 'held: the clock stands'
    back = controller.update(0.01, np.zeros(3), 0.02)
    assert back.phase is Phase.FOLLOWING and np.dot(back.velocity, -back.normal) > 0.0, \
        'its operator back, it presses on towards the funnel'
    controller.update(0.01, (p.max_force_n + 1.0) * -AXIAL, 0.02, hold=True)
    assert controller.phase is Phase.BACKING_OFF and 'above' in controller.reason
