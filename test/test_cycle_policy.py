# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""The cycle policies the nodes and the lockstep run share: hold on stale, command limits, bus."""

from dataclasses import replace
import math

import can
from hexapod_compliance.control.force_tracking import ForceTrackingConfig
from hexapod_compliance.control.leg_controller import LegController
from hexapod_compliance.control.leg_cycle import ERROR, LegCycle, OK, WARN
from hexapod_compliance.hardware.bus import BusSettings
from hexapod_compliance.hardware.bus_link import BusLink, FIRST_BACKOFF_S, MAX_BACKOFF_S
from hexapod_compliance.hardware.protocol import Frame
from hexapod_compliance.locomotion.body import rig_geometry
from hexapod_compliance.locomotion.gait import GaitGenerator, GaitInputs
from hexapod_compliance.locomotion.gait_cycle import (
    GaitCycle, MAX_ACCEL_MPS2, VELOCITY_SOURCES, VELOCITY_TIMEOUT_S, VelocityCommands,
    VelocitySmoother)
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

DT = 0.01


def fresh_leg_cycle(now=0.0):
    geometry = rig_geometry()
    cycle = LegCycle(LegController(geometry.leg('front'), ForceTrackingConfig()),
                     {'sensor_timeout_s': 0.1, 'reference_timeout_s': 0.5})
    joints = geometry.leg('front').kinematics.inverse(
        geometry.nominal_foot('front', 0.2) - geometry.leg('front').mount).joints
    for name, value in (('joints', joints), ('wrench', np.r_[0.0, 0.0, 12.0, 0.0, 0.0, 0.0]),
                        ('contact', True), ('stance', True),
                        ('reference', geometry.nominal_foot('front', 0.2)),
                        ('desired_force', 12.0)):
        cycle.store(name, value, now)
    return cycle


def test_a_leg_tracks_on_fresh_inputs_and_holds_its_last_command_on_stale_ones():
    cycle = fresh_leg_cycle()
    state, began = cycle.step(0.01, DT)
    assert state is not None and not began and cycle.status == (OK, 'tracking')
    tracked = cycle.last_command[1].copy()
    cycle.store('joints', cycle.values['joints'], 0.2)
    state, began = cycle.step(0.2, DT)                    # the force is 0.2 s old
    assert state is None and began
    assert cycle.status == (ERROR, 'holding: no recent filtered force')
    np.testing.assert_array_equal(cycle.last_command[1], tracked)     # sent again, unchanged
    cycle.store('joints', cycle.values['joints'], 0.21)
    state, began = cycle.step(0.21, DT)
    assert state is None and not began and cycle.held_cycles == 2   # one hold, two cycles
    assert cycle.take_report()[1].startswith('holding')


def test_a_hold_before_any_command_warns_and_a_short_one_is_still_reported():
    cycle = fresh_leg_cycle()
    cycle.times.pop('reference')
    cycle.step(0.01, DT)
    assert cycle.status == (WARN, 'holding: no recent foot reference')
    cycle.store('reference', cycle.values['reference'], 0.02)
    cycle.step(0.02, DT)
    assert cycle.status[0] == OK
    assert cycle.take_report() == (WARN, 'holding: no recent foot reference')
    assert cycle.take_report() == (OK, 'tracking')


def test_a_reference_ages_from_when_it_was_sent_and_a_clock_jump_keeps_every_age():
    cycle = fresh_leg_cycle(now=10.0)
    cycle.store('reference', cycle.values['reference'], 10.0, sent=9.3)
    assert cycle.stale(10.01) == 'no recent foot reference'        # sent 0.71 s ago
    cycle = fresh_leg_cycle(now=10.0)
    cycle.shift(-5.0)                                                # the clock went back 5 s
    assert cycle.stale(5.05) is None and cycle.stale(10.0) is not None


def test_a_step_that_raises_holds_with_its_reason():
    cycle = fresh_leg_cycle()
    cycle.store('joints', np.array([math.nan, 0.0, 0.0]), 0.0)
    state, began = cycle.step(0.01, DT)
    assert state is None and began and cycle.status[1].startswith('holding: ')


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(VELOCITY_SOURCES),
                          st.lists(st.floats(-5.0, 5.0), min_size=4, max_size=4)),
                min_size=1, max_size=6))
def test_summed_commands_stay_within_the_speed_and_yaw_limits(commands):
    cycle = GaitCycle(GaitGenerator(rig_geometry()), {'max_speed_mps': 0.05, 'max_yaw_rate': 0.2})
    for source, command in commands:
        cycle.commands.offer(source, command, 0.0)
    cycle.follow_operator(0.1, 1e3)                    # long enough to reach the command
    linear, yaw_rate = cycle.body_velocity(0.1)
    assert np.linalg.norm(linear) <= 0.05 + 1e-12 and abs(yaw_rate) <= 0.2
    latest = {source: np.array(command) for source, command in commands}
    total = sum(latest.values())
    if np.linalg.norm(total[:3]) > 1e-9:                         # the direction is kept
        assert np.allclose(np.cross(linear, total[:3]), 0.0, atol=1e-9)


@settings(max_examples=80, deadline=None)
@given(st.lists(st.tuples(st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4),
                          st.floats(1e-4, 0.2)), min_size=1, max_size=30))
def test_the_smoothed_velocity_changes_within_its_limits_and_never_passes_its_target(steps):
    smoother = VelocitySmoother(max_accel=0.2, max_yaw_accel=0.6)
    for target, dt in steps:
        target = np.array(target)
        before = smoother.value.copy()
        after = smoother.step(dt, target)
        assert np.linalg.norm(after[:3] - before[:3]) <= 0.2 * dt + 1e-12
        assert abs(after[3] - before[3]) <= 0.6 * dt + 1e-12
        assert np.linalg.norm(after[:3] - target[:3]) <= \
            np.linalg.norm(before[:3] - target[:3]) + 1e-12
        assert abs(after[3] - target[3]) <= abs(before[3] - target[3]) + 1e-12
    target, _ = steps[-1]
    for _ in range(2000):
        smoother.step(0.01, target)
    np.testing.assert_allclose(smoother.value, target, atol=1e-12)


def test_the_operators_command_ramps_in_and_out_and_a_pause_stands_it():
    """A jump to 0.05 m/s takes 0.25 s at 0.2 m/s^2; dropped, it ramps down as fast."""
    cycle = GaitCycle(GaitGenerator(rig_geometry()))
    cycle.commands.offer('cmd_vel', (0.05, 0.0, 0.0, 0.0), 0.0)    # a burst: only the last
    speeds = []
    for k in range(1, 100):
        cycle.follow_operator(k * DT, DT)
        speeds.append(cycle.body_velocity(k * DT)[0][0])
    assert speeds[0] == pytest.approx(MAX_ACCEL_MPS2 * DT)
    assert np.all(np.diff(speeds) <= MAX_ACCEL_MPS2 * DT + 1e-12)
    assert speeds[24] == pytest.approx(0.05) and max(speeds) <= 0.05 + 1e-12
    now = 1.0
    while now < 1.3:                                                # sent every cycle
        cycle.commands.offer('cmd_vel', (0.05, 0.0, 0.0, 0.0), now)
        cycle.follow_operator(now, DT)
        now += DT
    last = now - DT                                                 # the last one sent
    while cycle.body_velocity(now)[0][0] > 0.0:                   # no new command: dropped
        now += DT
        cycle.follow_operator(now, DT)
    assert now - last == pytest.approx(VELOCITY_TIMEOUT_S + 0.05 / MAX_ACCEL_MPS2,
                                       abs=1.5 * DT)
    cycle.commands.offer('cmd_vel', (0.05, 0.0, 0.0, 0.0), now)
    cycle.follow_operator(now, 1.0)
    cycle.emergency_stopped = True
    cycle.step(now + DT, DT, GaitInputs(contacts={'front': True, 'rear': True}, height=0.2))
    assert not np.any(cycle.operator.value), 'held: the velocity starts again from zero'


def test_a_non_finite_command_is_refused_and_a_stale_one_dropped():
    commands = VelocityCommands(VELOCITY_SOURCES, timeout_s=0.5)
    assert commands.offer('cmd_vel', (0.02, 0.0, 0.0, 0.0), 1.0)
    assert not commands.offer('cmd_vel', (math.nan, 0.0, 0.0, 0.0), 1.1)
    assert commands.refused == {'cmd_vel': 1, 'accommodation': 0}
    assert list(commands.fresh(1.4)) == ['cmd_vel']             # the good one kept
    assert commands.fresh(1.6) == {}


def test_the_gait_pauses_on_a_leg_that_stops_following_and_gives_its_last_plans_again():
    cycle = GaitCycle(GaitGenerator(rig_geometry()), {'walking': True})
    inputs = GaitInputs(contacts={'front': True, 'rear': True}, height=0.2)
    cycle.followed('front', 0.0)
    cycle.followed('rear', 0.0)
    first = cycle.step(0.05, DT, inputs)
    assert cycle.pause is None and first is not None
    cycle.followed('rear', 0.15)
    held = cycle.step(0.15, DT, inputs)                          # front silent for 0.15 s
    assert held is first and cycle.pause.startswith('front not following')
    assert cycle.paused_cycles == 1
    cycle.emergency_stopped = True
    cycle.followed('front', 0.16)
    assert cycle.step(0.16, DT, inputs) is first and cycle.pause == 'emergency stop'


class FlakyBus:
    """What ``open_bus`` returns in these tests: a virtual bus, told to fail on demand."""

    def __init__(self, channel):
        self.bus = can.Bus(interface='virtual', channel=channel)
        self.channel_info = 'flaky'
        self.fail = False

    def recv(self, timeout):
        if self.fail:
            raise can.CanError('bus gone')
        return self.bus.recv(timeout)

    def send(self, message):
        if self.fail:
            raise can.CanError('bus gone')
        self.bus.send(message)

    def shutdown(self):
        self.bus.shutdown()


def test_the_bus_link_reopens_a_lost_bus_and_backs_off_while_it_cannot(monkeypatch):
    opened, waits, events = [], [], []
    refusals = iter([OSError('no such device')] * 3)

    def open_bus(settings):
        error = next(refusals, None)
        if error is not None:
            raise error
        opened.append(FlakyBus(settings.channel))
        return opened[-1]

    monkeypatch.setattr('hexapod_compliance.hardware.bus_link.open_bus', open_bus)
    link = BusLink(BusSettings('virtual', 'link-test'), on_event=lambda *e: events.append(e),
                   sleep=waits.append)
    for _ in range(3):
        assert link.receive(0.0) is None and not link.is_open
    assert waits == [FIRST_BACKOFF_S, 2 * FIRST_BACKOFF_S, 4 * FIRST_BACKOFF_S]
    assert link.errors == 3 and link.last_error == 'cannot open bus: no such device'
    peer = can.Bus(interface='virtual', channel='link-test')
    assert link.ensure_open() and events[-1] == ('open', 'flaky')
    peer.send(can.Message(arbitration_id=0x101, data=b'\x01\x02', is_extended_id=False))
    assert link.receive(0.5) == Frame(0x101, b'\x01\x02')
    opened[-1].fail = True
    assert not link.send([Frame(0x201, b'\x00')]) and not link.is_open
    assert events[-1] == ('lost', 'send failed: bus gone') and link.reopens == 1
    assert link.receive(0.0) is None and link.is_open                 # reopened at once
    assert link.backoff == FIRST_BACKOFF_S <= MAX_BACKOFF_S
    link.close()
    peer.shutdown()


def test_the_bus_link_skips_and_reports_malformed_frames_and_loses_a_silent_bus():
    now, events = [0.0], []
    link = BusLink(BusSettings('virtual', 'link-silence'), silence_s=1.0,
                   on_event=lambda *e: events.append(e), clock=lambda: now[0])
    assert link.ensure_open()
    peer = can.Bus(interface='virtual', channel='link-silence')
    peer.send(can.Message(arbitration_id=0x101, is_remote_frame=True, is_extended_id=False))
    peer.send(can.Message(arbitration_id=0x1234567, data=b'\x00', is_extended_id=True))
    peer.send(can.Message(arbitration_id=0x102, data=b'\x07', is_extended_id=False))
    assert link.receive(0.5) == Frame(0x102, b'\x07')
    assert [kind for kind, _ in events] == ['open', 'malformed', 'malformed']
    now[0] = 0.9
    assert link.receive(0.0) is None and link.is_open
    now[0] = 1.2
    assert link.receive(0.0) is None and not link.is_open
    assert events[-1] == ('lost', 'no frame from any board for 1.0 s')
    link.close()
    peer.shutdown()


@pytest.mark.graph
def test_lockstep_and_the_gait_node_apply_the_same_limits_and_timeouts():
    """Both are configured from the scenario's file, and clip the same commands alike."""
    import rclpy
    from hexapod_compliance.experiments.lockstep import LockstepExperiment
    from hexapod_compliance.experiments.scenarios import scenario
    from hexapod_compliance.nodes.gait_generator import GaitGeneratorNode
    from hexapod_compliance.nodes.impedance_controller import ImpedanceControllerNode
    from rclpy.parameter import Parameter

    base = scenario('hexapod_flat')
    chosen = replace(base, overrides={
        **base.overrides,
        'gait_generator': {**base.overrides.get('gait_generator', {}), 'max_speed_mps': 0.03,
                           'max_yaw_rate': 0.1, 'velocity_timeout_s': 0.3,
                           'controller_timeout_s': 0.2, 'max_accel_mps2': 0.05,
                           'max_yaw_accel': 0.2},
        'impedance_controller': {**base.overrides.get('impedance_controller', {}),
                                 'sensor_timeout_s': 0.07}})

    def node_parameters(node):
        return [Parameter(name, value=value) for name, value in chosen.parameters(node).items()
                if not isinstance(value, dict)]

    rclpy.init()
    try:
        gait = GaitGeneratorNode(parameter_overrides=node_parameters('gait_generator'))
        control = ImpedanceControllerNode(
            parameter_overrides=node_parameters('impedance_controller'))
        with LockstepExperiment(chosen, 'fuzzy_adaptive') as lockstep:
            graph_cycle, lockstep_cycle = gait.cycle, lockstep.gait_cycle
            for name in ('max_speed_mps', 'max_yaw_rate', 'controller_timeout_s', 'walking'):
                assert getattr(graph_cycle, name) == getattr(lockstep_cycle, name), name
            assert (graph_cycle.operator.max_accel, graph_cycle.operator.max_yaw_accel) == \
                (lockstep_cycle.operator.max_accel, lockstep_cycle.operator.max_yaw_accel) == \
                (0.05, 0.2)
            assert graph_cycle.max_speed_mps == 0.03
            assert graph_cycle.commands.timeout_s == lockstep_cycle.commands.timeout_s == 0.3
            for leg in lockstep.legs:
                assert (control.cycles[leg].sensor_timeout_s,
                        control.cycles[leg].reference_timeout_s) == (
                    lockstep.cycles[leg].sensor_timeout_s,
                    lockstep.cycles[leg].reference_timeout_s) == (0.07, 0.5)
            for command in ((1.0, 0.0, 0.0, 0.0), (0.02, 0.02, 0.01, 2.0), (-3.0, 1.0, 0, -1)):
                for cycle in (graph_cycle, lockstep_cycle):
                    cycle.commands.offer('cmd_vel', command, 0.0)
                    cycle.follow_operator(0.1, 1e3)
                graph, stepped = graph_cycle.body_velocity(0.1), lockstep_cycle.body_velocity(0.1)
                np.testing.assert_array_equal(graph[0], stepped[0])
                assert graph[1] == stepped[1] and np.linalg.norm(graph[0]) <= 0.03 + 1e-12
        gait.destroy_node()
        control.destroy_node()
    finally:
        rclpy.try_shutdown()
