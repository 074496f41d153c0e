# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Fault campaign, the CAN bus and the topics: garbage put on them while the rig walks.

CAN frames come from a second socketcand client of the simulator's server, as a faulty node
on the bus would send them; topic faults from a rogue publisher in the test. Board commands
and setpoints are not forged on the bus: a forged setpoint is obeyed by any real board, and
that is the bus's trust model, not the driver's to defend.
"""

import math
import time

import campaign
from campaign import record, SOCKETCAND_PORT, walks_on
import can
from geometry_msgs.msg import Twist
from hexapod_compliance import names
from hexapod_compliance.hardware.bus import BusSettings, open_bus
from hexapod_compliance.hardware.protocol import Function
from hexapod_compliance.locomotion.kinematics import JOINT_LIMITS
from hexapod_compliance.nodes import topics
from hexapod_compliance.nodes.messages import feet_reference_message, time_message
from hexapod_compliance.robot_messages import feet_references
from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
import pytest
from ros_graph import joint_command
from sensor_msgs.msg import MultiDOFJointState

pytestmark = [pytest.mark.graph, pytest.mark.slow]
rig_fixture, nothing_broke_fixture = campaign.fixtures()
FORGED = (Function.COMMAND, Function.SETPOINT)
BUS = 'leg_driver: CAN bus'


@pytest.fixture(scope='module')
def injector(rig):
    bus = open_bus(BusSettings('socketcand', port=SOCKETCAND_PORT))
    yield bus
    bus.shutdown()


def send(bus, frames, seconds):
    """Send ``frames`` (id, data) spread over ``seconds``."""
    period = seconds / max(1, len(frames))
    for arbitration_id, data in frames:
        bus.send(can.Message(arbitration_id=arbitration_id, data=data, is_extended_id=False))
        time.sleep(period)


def rejected(rig):
    return int(rig.watch.latest(BUS).values['rejected_frames'])


def random_frames(rng, count):
    """Frames of random ids (none that commands or sets points) and random lengths."""
    frames = []
    while len(frames) < count:
        arbitration_id = int(rng.integers(0, 0x800))
        if (arbitration_id >> 4) in [int(f) for f in FORGED]:
            continue
        frames.append((arbitration_id, rng.bytes(int(rng.integers(0, 9)))))
    return frames


def test_random_frames_on_the_bus_are_rejected_and_reported(rig, injector):
    before = rejected(rig)
    injected = rig.now()
    send(injector, random_frames(np.random.default_rng(7), 300), 1.0)
    seen = rig.wait_for_status(injected, BUS, lambda s: 'rejected' in s.message)
    assert seen is not None, rig.describe()
    rig.spin_until(lambda: rejected(rig) - before > 200, 5.0)
    count = rejected(rig) - before
    assert count > 200, f'{count} rejected: {rig.watch.latest(BUS).values}'   # most are
    record('CAN', '300 random frames in 1 s (random ids and lengths)', injected, seen,
           f'walks on; {count} rejected', 'nothing')
    walks_on(rig)


def test_truncated_frames_and_unknown_ids_are_counted_and_reported(rig, injector):
    before = dict(rig.watch.latest(BUS).values)
    injected = rig.now()
    truncated = [((int(Function.FEEDBACK_POSITION) << 4) | node, bytes(length))
                 for node in (1, 2) for length in range(8)]
    unknown_function = [((0x50 << 4) | 1, bytes(8))] * 20
    unknown_node = [((int(Function.FEEDBACK_POSITION) << 4) | 9, bytes(8))] * 20
    send(injector, truncated + unknown_function + unknown_node, 0.5)
    seen = rig.wait_for_status(injected, BUS, lambda s: 'rejected' in s.message)
    assert rig.spin_until(lambda: int(rig.watch.latest(BUS).values['rejected_unknown_node']) >=
                          int(before.get('rejected_unknown_node', 0)) + 20, 5.0)
    after = rig.watch.latest(BUS).values
    assert int(after['rejected_malformed']) >= int(before['rejected_malformed']) + 36
    record('CAN', 'truncated frames (DLC 0-7), unknown function and node ids', injected, seen,
           'walks on; each counted by reason', 'nothing')
    walks_on(rig)


def test_a_flood_of_frames_does_not_stop_the_control(rig, injector):
    node = 1
    injected = rig.now()
    flood = [((int(Function.FEEDBACK_POSITION) << 4) | 9, bytes(8))] * 3000
    send(injector, flood, 1.0)
    ended = time.monotonic()
    seen = rig.wait_for_status(injected, BUS, lambda s: 'rejected' in s.message)
    seconds = ended - injected.wall
    rate = rig.monitor.setpoints_between(node, injected.wall, ended) / seconds
    before = rig.monitor.setpoints_between(node, injected.wall - seconds, injected.wall) / \
        seconds
    assert rate > 0.5 * before, f'{rate:.0f} setpoints/s to a board in the flood, ' \
        f'{before:.0f} before it'
    record('CAN', 'flood: 3000 frames in 1 s from an unknown node', injected, seen,
           f'commands went on: {rate:.0f} setpoints/s to a board ({before:.0f} before; wall '
           'time)', 'nothing')
    walks_on(rig)


# Just past three limits (within clamp_tolerance_rad 0.05): clamped; far past them: refused.
JUST_PAST = tuple(round(float(v), 4) for v in (
    JOINT_LIMITS[0, 1] + 0.03, JOINT_LIMITS[1, 0] - 0.03, JOINT_LIMITS[2, 1] + 0.03))


@pytest.mark.parametrize('bad, what', [((math.nan, 0.5, 1.2), 'refused'),
                                       ((3.0, -3.0, 3.0), 'refused'),
                                       (JUST_PAST, 'clamped')])
def test_bad_joint_commands_never_leave_the_joint_limits(rig, bad, what):
    publisher = rig.node.create_publisher(type(joint_command('front', bad)),
                                          names.JOINT_COMMAND, topics.COMMAND_QOS)
    rig.spin_until(lambda: False, 1.0)              # let it be discovered
    injected = rig.now()
    for _ in range(20):
        publisher.publish(joint_command('front', bad))
        rig.graph.spin_for(0.01)
    seen = rig.wait_for_status(injected, 'leg_driver: front board',
                               lambda s: what in s.message)
    rig.node.destroy_publisher(publisher)
    rig.spin_until(lambda: False, 0.5)
    x = np.array([x for wall, _, x in rig.watch.odom if wall >= injected.wall])
    slid = np.max(np.maximum.accumulate(x) - x)
    record('topic', f'20 joint commands {bad} for front on /joint_command', injected, seen,
           f'{what}; no setpoint outside the limits on the bus; the body slid back '
           f'{slid * 1000:.0f} mm at most in the 0.7 s after', 'nothing')
    walks_on(rig)


def test_a_flood_of_wild_velocity_commands_is_limited_and_the_bad_ones_refused(rig):
    publisher = rig.node.create_publisher(Twist, names.CMD_VEL, topics.COMMAND_QOS)
    rig.spin_until(lambda: False, 1.0)
    rng = np.random.default_rng(11)
    status = 'gait_generator: commands'
    injected = rig.now()
    for index in range(2000):
        command = Twist()
        command.linear.x, command.linear.y, command.angular.z = (
            float(v) for v in rng.normal(0.0, 100.0, 3))
        if index % 10 == 0:
            command.linear.x = math.nan if index % 20 else math.inf
        publisher.publish(command)
        if index % 20 == 0:
            rig.graph.spin_for(0.001)
    seen = rig.wait_for_status(injected, status, lambda s: 'refused' in s.message)
    rig.node.destroy_publisher(publisher)
    speeds = [np.linalg.norm([float(v) for v in s.values['body_velocity_mps'].split()])
              for s in rig.watch.statuses if s.name == status and s.time >= injected.wall]
    gait = {name: rig.get_parameter('gait_generator', name)
            for name in ('max_speed_mps', 'stride_m', 'duty_factor', 'cycle_s')}
    # A stride per stance at most: 0.025 m/s on the rig. The 0.1 m/s of max_speed_mps once put
    # the landing point 0.3 m ahead, and the body lunged 17 cm in 0.25 s.
    limit = min(gait['max_speed_mps'], gait['stride_m'] / (gait['duty_factor'] * gait['cycle_s']))
    assert max(speeds) <= limit + 5e-4, f'{max(speeds)} > {limit}'     # 4 decimals reported
    calm = rig.wait_for_status(injected.wall + 0.5, status, lambda s: 'cmd_vel' not in
                               s.values['fresh'], 10.0)
    assert calm is not None, rig.describe()
    moved = [x for wall, _, x in rig.watch.odom if injected.wall <= wall <= calm.time]
    elapsed = calm.stamp - injected.sim
    # On failure the history says what the graph did: the bound alone does not tell why.
    assert np.ptp(moved) <= limit * elapsed + 0.01, \
        f'the body moved {np.ptp(moved) * 1000:.0f} mm in {elapsed:.1f} s:\n' + \
        rig.history(injected.wall - 1.0)
    record('topic', '2000 /cmd_vel at once, speeds ~100 m/s, 10 % NaN or inf', injected, seen,
           f'body velocity <= {limit:.3f} m/s throughout (a stride per stance); the body moved '
           f'{np.ptp(moved) * 1000:.0f} mm; stale after {elapsed:.1f} s', 'nothing')
    walks_on(rig)


def test_stale_foot_references_make_the_controller_hold_and_not_follow_them(rig):
    """
    References for the front foot stamped 2 s ago, 5 cm ahead of the gait's, on /feet/reference.

    A lagging or replayed publisher sends such. The controller counts a reference's age from
    its stamp: it holds while they come, rather than drive the foot to them, and follows the
    gait's own again after.
    """
    gait_references = []
    rig.node.create_subscription(MultiDOFJointState, names.FOOT_REFERENCES,
                                 gait_references.append, topics.STATE_QOS)
    publisher = rig.node.create_publisher(MultiDOFJointState, names.FOOT_REFERENCES,
                                          topics.STATE_QOS)
    rig.spin_until(lambda: False, 1.0)              # let it be discovered
    status = 'impedance_controller: front'
    position, force = feet_references(gait_references[-1])['front']
    injected = rig.now()
    for _ in range(50):                              # 1 s at 50 Hz
        publisher.publish(feet_reference_message(time_message(rig.watch.clock - 2.0),
                                                 {'front': (position + [0.05, 0, 0], force)}))
        rig.graph.spin_for(0.02)
    ended = rig.now()
    rig.node.destroy_publisher(publisher)
    seen = rig.wait_for_status(injected, status,
                               lambda s: s.message == 'holding: no recent foot reference')
    back = rig.wait_for_status(ended.wall, status, lambda s: s.message == 'tracking')
    assert back is not None, rig.describe()
    record('topic', '50 front foot references stamped 2 s old, 5 cm off, on /feet/reference',
           injected, seen, f'the controller held, not following them; tracking '
           f'{back.stamp - ended.sim:.2f} s after they stopped', 'nothing')
    walks_on(rig)


@pytest.mark.parametrize('jump_s', [-5.0, 5.0])
def test_a_clock_that_jumps_is_reported_and_the_graph_walks_on(rig, jump_s):
    """
    The simulator's clock jumps (as a looping bag's does) and runs on from there.

    Back: every node keeps each input's age, so the flood's last /cmd_vel (its sender gone, just
    before) is not obeyed again when the clock catches up with it, 2-3 s later (the rig would
    walk backwards on it). Ahead: the inputs age by the jump, the driver holds.
    """
    offset = rig.get_parameter('sim_hardware', 'clock_offset_s')
    injected = rig.now()
    [(successful, reason)] = rig.set_parameters('sim_hardware',
                                                {'clock_offset_s': offset + jump_s})
    assert successful, reason
    seen = rig.wait_for_status(injected, 'leg_driver: clock', lambda s: 'jumped' in s.message)
    back = rig.wait_for_status(injected.wall + 0.2, 'impedance_controller: front',
                               lambda s: s.message == 'tracking', 20.0)
    assert back is not None, rig.describe()
    assert seen is not None, f'nothing in /diagnostics: {rig.describe()}'
    seen_after = seen.stamp - (injected.sim + jump_s)
    campaign.ROWS.append(campaign.Row(
        'topic', f'/clock jumps {jump_s:+g} s and runs on (use_sim_time)', seen_after,
        f'{seen.name}: {seen.message}', f'tracking again {back.time - injected.wall:.1f} s '
        '(wall) after', 'nothing'))
    assert seen_after < campaign.VISIBLE_WITHIN_S
    walks_on(rig, seconds=4.0 if jump_s < 0 else 1.5)
    revived = [s.values['body_velocity_mps'] for s in rig.watch.statuses
               if s.time > back.time and s.name == 'gait_generator: commands' and
               'cmd_vel' in s.values['fresh']]
    assert not revived, f'a stale /cmd_vel obeyed again: {revived}'


def test_a_bus_that_goes_away_and_comes_back_is_reported_and_the_rig_walks_on(rig):
    """The simulator's socketcand server drops every client for 1 s (after the injector's)."""
    injected = rig.inject('bus:outage:1.0')
    seen = rig.wait_for_status(injected, BUS, lambda s: s.level == 2, 10.0)
    assert seen is not None, rig.describe()
    back = rig.wait_for_status(seen.time, BUS, lambda s: s.message == 'bus open', 30.0)
    assert back is not None, rig.describe()
    enabled = rig.wait_for_status(back.time, 'leg_driver: front board',
                                  lambda s: s.message == 'ENABLED', 30.0)
    assert enabled is not None, rig.describe()
    record('CAN', 'the socketcand server goes away for 1 s and comes back', injected, seen,
           f'bus open again {back.time - injected.wall:.1f} s (wall) after, boards ENABLED',
           'feedback and commands during the outage (the boards held)')
    walks_on(rig)


def node_specs():
    """Return ``{node: {parameter: ParameterSpec}}`` of the nodes the fuzzing goes through."""
    from hexapod_compliance.nodes import (body_accommodation, diagnostics_monitor, force_filter,
                                          gait_generator, impedance_controller, leg_driver)
    modules = {'leg_driver': leg_driver, 'force_filter': force_filter,
               'impedance_controller': impedance_controller, 'gait_generator': gait_generator,
               'body_accommodation': body_accommodation,
               'diagnostics_monitor': diagnostics_monitor}
    return {name: {spec.name: spec
                   for spec in getattr(module, 'STRUCTURAL', []) + module.TUNABLE}
            for name, module in modules.items()}


SPECS = node_specs()
ANY_VALUE = st.one_of(
    st.floats(), st.integers(-10**9, 10**9), st.booleans(), st.text(max_size=12),
    st.lists(st.floats(), min_size=1, max_size=4),
    st.lists(st.text(max_size=6), min_size=1, max_size=3))


def plausible(spec):
    """Values near what ``spec`` accepts: its range and just beyond, its choices and others."""
    default = spec.default
    if spec.choices:
        return st.sampled_from(list(spec.choices) + ['', 'none of them'])
    if isinstance(default, bool):
        return st.booleans()
    if isinstance(default, (int, float)) and spec.low is not None:
        span = spec.high - spec.low
        odd = st.sampled_from([float('nan'), float('inf'), -float('inf')])
        if isinstance(default, int):
            margin = max(1, int(0.1 * span))
            return st.integers(int(spec.low) - margin, int(spec.high) + margin) | odd
        return st.floats(spec.low - 0.1 * span, spec.high + 0.1 * span) | \
            st.sampled_from([spec.low, spec.high]) | odd
    if isinstance(default, list) and default and isinstance(default[0], float):
        return st.lists(st.floats(), min_size=len(default), max_size=len(default))
    return ANY_VALUE


def changes():
    """Draw a node and one to three of its parameters with values, plausible or anything."""
    return st.sampled_from(sorted(SPECS)).flatmap(lambda node: st.tuples(
        st.just(node), st.lists(st.sampled_from(sorted(SPECS[node])), min_size=1, max_size=3,
                                unique=True).flatmap(lambda names: st.tuples(*[
                                    st.tuples(st.just(n), plausible(SPECS[node][n]) | ANY_VALUE)
                                    for n in names]))))


def invalid(spec, value, start):
    """Return why a value a node holds is not one its ``spec`` accepts, or None."""
    if spec.read_only and value != start:
        return f'read-only {spec.name} changed from {start!r} to {value!r}'
    if type(value) is not type(start):
        return f'{spec.name} changed type to {type(value).__name__}'
    numbers = value if isinstance(value, list) else [value]
    if any(isinstance(v, float) and not math.isfinite(v) for v in numbers):
        return f'{spec.name} holds {value!r}'
    if spec.low is not None and not spec.low <= value <= spec.high:
        return f'{spec.name} = {value!r} outside {spec.low}..{spec.high}'
    return spec.check(value)


def refusals_reported(rig, node):
    """Return how many refused parameter sets ``node`` last reported on /diagnostics."""
    status = rig.watch.latest(f'{node}: parameters')
    return None if status is None else int(status.values['refused'])


def test_random_parameter_sets_never_crash_a_node_nor_leave_an_invalid_value(rig):
    start = {node: rig.get_parameters(node, sorted(specs)) for node, specs in SPECS.items()}
    assert rig.spin_until(lambda: all(refusals_reported(rig, n) is not None for n in SPECS),
                          5.0), rig.describe()
    refused = {node: refusals_reported(rig, node) for node in SPECS}
    refusals = []                                   # (node, when, that node's count by then)
    tried = {'sets': 0, 'refused': 0}

    @settings(max_examples=60, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.function_scoped_fixture])
    @given(changes())
    def try_set(change):
        node, values = change
        sent = rig.now()
        try:
            results = rig.set_parameters(node, dict(values))
        except (TypeError, ValueError):
            return                                  # rclpy cannot even build such a value
        tried['sets'] += 1
        count = sum(not ok for ok, _ in results)
        tried['refused'] += count
        if count:
            refused[node] += count
            refusals.append((node, sent, refused[node]))
        assert all(reason or ok for ok, reason in results), 'a refusal without a reason'
        held = rig.get_parameters(node, [name for name, _ in values])
        for name, value in held.items():
            problem = invalid(SPECS[node][name], value, start[node][name])
            assert problem is None, f'{node}: {problem} after {values}'
        assert not rig.dead(), f'{node} died after {values}: {rig.dead()}'
    try:
        try_set()
    finally:
        for node, values in start.items():
            tunable = {n: v for n, v in values.items() if not SPECS[node][n].read_only}
            rig.set_parameters(node, tunable)
    assert tried['sets'] > 30 and tried['refused'] > 10, tried
    # Each refusal, whoever refused it (rclpy: read-only, type, range; the node's own check),
    # shows in the node's `<node>: parameters` status: the first report counting it.
    rig.graph.spin_for(1.0)
    seen = []
    for node, sent, count in refusals:
        status = rig.watch.first(sent.wall, f'{node}: parameters',
                                 lambda s, count=count: int(s.values['refused']) >= count)
        assert status is not None and status.level == 1, (node, count, rig.describe())
        seen.append((status.stamp - sent.sim, status))
    slowest, status = max(seen, key=lambda pair: pair[0])
    assert slowest < campaign.VISIBLE_WITHIN_S, f'a refusal seen only after {slowest:.2f} s'
    campaign.ROWS.append(campaign.Row(
        'parameters', f'{tried["sets"]} random sets (hypothesis) on {len(SPECS)} nodes',
        slowest, f'{status.name}: {status.message}',
        f'{tried["refused"]} values refused with a reason, each seen in /diagnostics (the '
        'slowest here); none held invalid; restored after', 'nothing'))
