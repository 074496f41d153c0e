# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""leg_driver and sim_hardware on a real rclpy graph in one process, over a virtual CAN bus."""

import itertools
import math
import os
import time

from diagnostic_msgs.msg import DiagnosticArray
from hexapod_compliance.hardware.protocol import BoardState, Fault
from hexapod_compliance.locomotion.kinematics import JOINT_LIMITS
from hexapod_compliance.nodes import sim_hardware
from hexapod_compliance.nodes.leg_driver import LegDriverNode
from hexapod_compliance.nodes.sim_hardware import SimHardwareNode
from hexapod_compliance.nodes.topics import LATCHED_QOS
from hexapod_compliance.robot_messages import feet_wrenches
import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from ros_graph import Graph, joint_command, Probe
from sensor_msgs.msg import JointState, MultiDOFJointState
from std_msgs.msg import Bool
from std_srvs.srv import SetBool, Trigger

pytestmark = pytest.mark.graph

channels = (f'hw-{os.getpid()}-{i}' for i in itertools.count())
FRONT = 'leg_driver: front board'
BUS = 'leg_driver: CAN bus'
SIMULATION = 'sim_hardware: simulation'


@pytest.fixture(scope='module', autouse=True)
def ros():
    rclpy.init()
    yield
    rclpy.try_shutdown()


def build(driver_parameters=(), sim_parameters=(), sim_arguments=None):
    """Return the graph of a simulator and a driver on a bus of their own, and a probe."""
    channel = next(channels)
    sim = SimHardwareNode(cli_args=sim_arguments,
                          parameter_overrides=[Parameter('can_channel', value=channel),
                                               *sim_parameters])
    driver = LegDriverNode(parameter_overrides=[Parameter('can_channel', value=channel),
                                                Parameter('enable_on_start', value=True),
                                                *driver_parameters])
    probe = Probe()
    for message_type, topic in ((JointState, '/joint_states'),
                                (MultiDOFJointState, '/feet/force/raw'),
                                (DiagnosticArray, '/diagnostics')):
        probe.subscribe(message_type, topic)
    return Graph(sim, driver, probe.node), sim, driver, probe


def start(driver_parameters=(), sim_parameters=()):
    """Build the graph and wait for the boards to be powered."""
    graph, sim, driver, probe = build(driver_parameters, sim_parameters)
    # Enabled, or already holding for want of setpoints (0.5 s later): powered either way.
    if not graph.spin_until(lambda: probe.value(FRONT, 'state') in ('ENABLED', 'HOLDING'),
                            5.0):
        graph.close()                       # no node thread may outlive a failed start
        pytest.fail('the simulated boards were not enabled')
    return graph, sim, driver, probe


@pytest.fixture
def rig():
    graph, sim, driver, probe = start()
    yield graph, sim, driver, probe
    graph.close()


def front_joints(probe):
    return np.array(probe.latest['/joint_states'].position[:3])


def command_loop(graph, probe, target, seconds):
    publisher = probe.node.create_publisher(JointState, '/joint_command', 1)
    graph.spin_until(lambda: False, seconds,
                     every=lambda: publisher.publish(joint_command('front', target)))


def test_a_joint_command_reaches_the_joints_and_comes_back_in_joint_states(rig):
    graph, sim, driver, probe = rig
    start_pose = front_joints(probe)
    target = start_pose + np.radians([2.0, 4.0, -4.0])
    command_loop(graph, probe, target, 1.5)
    np.testing.assert_allclose(front_joints(probe), target, atol=math.radians(1.0))
    names = probe.latest['/joint_states'].name
    assert names[:3] == ['front_root', 'front_hip', 'front_knee'] and len(names) == 6


def test_double_support_on_hard_ground_each_foot_reads_half_the_body_weight(rig):
    graph, sim, driver, probe = rig
    graph.spin_for(1.0)
    feet = probe.latest['/feet/force/raw']
    assert sorted(feet.joint_names) == ['front_foot', 'rear_foot']
    for leg, wrench in feet_wrenches(feet).items():
        assert wrench[2] == pytest.approx(12.0, abs=0.6), leg


def test_setpoints_are_clamped_to_the_joint_limits_and_the_clamp_reported(rig):
    graph, sim, driver, probe = rig
    beyond = front_joints(probe).copy()
    beyond[2] = JOINT_LIMITS[2, 1] + 0.03                  # knee past 148 deg, within 0.05 rad
    command_loop(graph, probe, beyond, 1.5)
    assert front_joints(probe)[2] <= JOINT_LIMITS[2, 1] + math.radians(1.0)
    assert int(probe.value(FRONT, 'clamped_setpoints')) > 0
    assert not sim.simulation.boards['front'].faults      # the board never saw it out of range


@pytest.mark.parametrize('joint, bad', [(0, math.nan), (2, JOINT_LIMITS[2, 1] + 0.5)],
                         ids=['nan root', 'knee 0.5 rad past its limit'])
def test_a_nan_or_far_out_of_range_command_is_refused_and_nothing_moves(rig, joint, bad):
    graph, sim, driver, probe = rig
    before = front_joints(probe)
    command = before.copy()
    command[joint] = bad
    refused = int(probe.value(FRONT, 'refused_commands') or 0)
    command_loop(graph, probe, command, 0.6)
    assert graph.spin_until(
        lambda: int(probe.value(FRONT, 'refused_commands') or 0) > refused, 2.0)
    np.testing.assert_allclose(front_joints(probe), before, atol=math.radians(0.5))


def test_one_command_sets_every_leg_it_names_and_a_leg_it_names_in_part_is_refused(rig):
    """Both legs in one /joint_command; then the rear named by two joints of three."""
    graph, sim, driver, probe = rig
    start = np.array(probe.latest['/joint_states'].position)
    target = start + np.radians([0.0, 3.0, -3.0] * 2)
    both = JointState(name=[*joint_command('front', target[:3]).name,
                            *joint_command('rear', target[3:]).name],
                      position=[float(q) for q in target])
    publisher = probe.node.create_publisher(JointState, '/joint_command', 1)
    graph.spin_until(lambda: False, 1.5, every=lambda: publisher.publish(both))
    np.testing.assert_allclose(probe.latest['/joint_states'].position, target,
                               atol=math.radians(1.0))
    refused = int(probe.value('leg_driver: rear board', 'refused_commands') or 0)
    part = JointState(name=[*both.name[:5]], position=[*both.position[:5]])
    part.position[0] += math.radians(2.0)
    graph.spin_until(lambda: False, 0.8, every=lambda: publisher.publish(part))
    rear = 'leg_driver: rear board'
    assert graph.spin_until(
        lambda: int(probe.value(rear, 'refused_commands') or 0) > refused, 2.0)
    assert front_joints(probe)[0] == pytest.approx(target[0] + math.radians(2.0),
                                                   abs=math.radians(1.0))
    unnamed = JointState(position=[*both.position[:3]])       # 3 values for 6 joints
    refused = int(probe.value(FRONT, 'refused_commands') or 0)
    graph.spin_until(lambda: False, 0.3, every=lambda: publisher.publish(unnamed))
    assert graph.spin_until(
        lambda: int(probe.value(FRONT, 'refused_commands') or 0) > refused, 2.0)


def test_watchdog_holds_the_boards_when_commands_stop(rig):
    graph, sim, driver, probe = rig
    command_loop(graph, probe, front_joints(probe), 0.5)
    assert sim.simulation.boards['front'].state is BoardState.ENABLED
    assert graph.spin_until(
        lambda: sim.simulation.boards['front'].state is BoardState.HOLDING, 1.0)
    assert graph.spin_until(lambda: probe.diagnostics()[FRONT].level == b'\x01', 1.5)
    assert 'no joint command' in probe.diagnostics()[FRONT].message


def test_the_driver_holds_on_wall_time_while_its_executor_is_held_up(rig):
    """
    No spin at all after the last command (its executor stalled in a DDS write, say).

    The second watchdog (wall time, its own thread) holds the boards after command_timeout_s:
    by its HOLD, not by their own setpoint timeout (0.5 s, which flags SETPOINT_TIMEOUT); the
    executor reports it once it runs again.
    """
    graph, sim, driver, probe = rig
    command_loop(graph, probe, front_joints(probe), 0.5)
    board = sim.simulation.boards['front']
    assert board.state is BoardState.ENABLED
    while board.state is BoardState.ENABLED and time.monotonic() - driver.last_command_wall < 2:
        time.sleep(0.005)
    held_after = time.monotonic() - driver.last_command_wall
    assert driver.driver.timed_out and held_after >= 0.2, held_after
    assert board.state is BoardState.HOLDING and not board.faults & Fault.SETPOINT_TIMEOUT, \
        (board.state, board.faults, held_after)
    assert graph.spin_until(lambda: 'no joint command' in getattr(
        probe.diagnostics().get(FRONT), 'message', ''), 1.0)


def test_the_watchdog_reports_the_hold_at_once(slow_reports):
    """With periodic reports once a minute, the hold still shows right after the timeout."""
    graph, sim, driver, probe = build()
    try:
        assert graph.spin_until(
            lambda: sim.simulation.boards['front'].state is BoardState.ENABLED and
            '/joint_states' in probe.latest, 5.0)
        graph.spin_until(lambda: False, 0.2)      # the boards' start-up reports, if any, in
        probe.statuses.clear()
        command_loop(graph, probe, front_joints(probe), 0.3)
        assert FRONT not in probe.diagnostics()
        assert graph.spin_until(lambda: 'no joint command' in getattr(
            probe.diagnostics().get(FRONT), 'message', ''), 2.0)
    finally:
        graph.close()


def test_heartbeat_loss_reports_the_board_and_stops_commanding_it():
    graph, sim, driver, probe = start(
        sim_parameters=[Parameter('heartbeat_stops', value=['front:1.5'])])
    try:
        publisher = probe.node.create_publisher(JointState, '/joint_command', 1)
        target = front_joints(probe)
        # Past the stop (1.5 s) and the heartbeat timeout in simulated time: a loss seen before
        # is a heartbeat that came late on a loaded machine (seen in CI), then came back.
        silent_since = 1.5 + driver.tunable['heartbeat_timeout_s'] + 0.1
        lost = graph.spin_until(lambda: sim.simulation.time > silent_since and
                                probe.diagnostics()[FRONT].level == b'\x02', 10.0,
                                every=lambda: publisher.publish(joint_command('front', target)))
        assert lost and 'no heartbeat' in probe.diagnostics()[FRONT].message
        sent = driver.driver.boards['front'].frames_sent
        graph.spin_for(0.5)
        for _ in range(20):
            publisher.publish(joint_command('front', target))
            graph.spin_for(0.02)
        assert driver.driver.boards['front'].frames_sent == sent
        assert probe.diagnostics()['leg_driver: rear board'].level != b'\x02'   # rear unharmed
    finally:
        graph.close()


def call(graph, node, service_type, name, request):
    client = node.create_client(service_type, name)
    assert client.wait_for_service(timeout_sec=2.0)
    future = client.call_async(request)
    graph.spin_until(future.done, 3.0)
    return future.result()


def test_emergency_stop_and_enable_services(rig):
    graph, sim, driver, probe = rig
    result = call(graph, probe.node, Trigger, '/emergency_stop', Trigger.Request())
    assert result.success
    assert graph.spin_until(
        lambda: sim.simulation.boards['front'].state is BoardState.EMERGENCY_STOP, 1.0)
    assert graph.spin_until(lambda: probe.diagnostics()[FRONT].level == b'\x02', 1.5)
    result = call(graph, probe.node, SetBool, '/leg_driver/enable', SetBool.Request(data=True))
    assert result.success
    assert graph.spin_until(
        lambda: sim.simulation.boards['front'].state is BoardState.ENABLED, 1.0)


def test_a_driver_restarted_during_an_emergency_stop_stays_stopped_until_enabled(rig):
    """
    The boards keep their stop; the new driver learns it from their heartbeats.

    It used to publish ``/emergency_stopped`` false on start, with every board still stopped,
    and would have gone on so: the gait walked on in its plans while no leg moved.
    """
    graph, sim, driver, probe = rig
    stopped = []
    probe.node.create_subscription(Bool, '/emergency_stopped',
                                   lambda m: stopped.append(m.data), LATCHED_QOS)
    assert call(graph, probe.node, Trigger, '/emergency_stop', Trigger.Request()).success
    assert graph.spin_until(lambda: stopped[-1:] == [True], 1.0)
    heard = len(stopped)
    channel = driver.get_parameter('can_channel').value
    graph.remove(driver)
    restarted = LegDriverNode(parameter_overrides=[Parameter('can_channel', value=channel),
                                                   Parameter('enable_on_start', value=True)])
    graph.add(restarted)
    assert graph.spin_until(lambda: len(stopped) > heard, 2.0), stopped
    graph.spin_for(0.5)
    assert stopped[heard:] == [True] and restarted.driver.emergency_stopped   # never "false"
    sent = restarted.driver.boards['front'].frames_sent
    command_loop(graph, probe, (0.1, 2.0, 1.5), 0.5)
    assert restarted.driver.boards['front'].frames_sent == sent      # no setpoint sent
    assert sim.simulation.boards['front'].state is BoardState.EMERGENCY_STOP
    assert call(graph, probe.node, SetBool, '/leg_driver/enable',
                SetBool.Request(data=True)).success
    assert graph.spin_until(
        lambda: sim.simulation.boards['front'].state is BoardState.ENABLED, 1.0)
    assert graph.spin_until(lambda: stopped[-1:] == [False], 1.0)
    graph.spin_for(1.0)                          # no heartbeat from before the reset stops it
    assert stopped[-1] is False and not restarted.driver.emergency_stopped


def set_parameters(graph, node, parameters, target='leg_driver'):
    client = AsyncParameterClient(node, target)
    assert client.wait_for_services(timeout_sec=2.0)
    future = client.set_parameters(parameters)
    graph.spin_until(future.done, 3.0)
    return future.result().results


def test_parameters_are_validated_and_bad_values_refused_with_a_reason(rig):
    graph, sim, driver, probe = rig
    results = set_parameters(graph, probe.node, [
        Parameter('command_timeout_s', value=50.0),
        Parameter('timeout_action', value='panic'),
        Parameter('can_interface', value='socketcan'),
        Parameter('command_timeout_s', value=0.3)])
    assert [r.successful for r in results] == [False, False, False, True]
    assert all(r.reason for r in results[:3])
    assert 'panic' in results[1].reason or 'timeout_action' in results[1].reason
    assert driver.driver.command_timeout_s == 0.3
    assert driver.get_parameter('can_interface').value == 'virtual'


def test_the_simulator_reports_each_fault_it_injects_with_its_time_on_the_clock(rig):
    """The fault campaign times a fault from when it went in, which the simulator reports."""
    graph, sim, driver, probe = rig
    [refused] = set_parameters(graph, probe.node, [Parameter('fault', value='front:melt:1')],
                               'sim_hardware')
    assert not refused.successful and 'melt' in refused.reason
    before = sim.simulation.time
    results = set_parameters(graph, probe.node, [Parameter('clock_offset_s', value=100.0),
                                                 Parameter('fault', value='front:dropout:0.2')],
                             'sim_hardware')
    after = sim.simulation.time
    assert all(r.successful for r in results), [r.reason for r in results]
    assert graph.spin_until(lambda: probe.value(SIMULATION, 'faults_injected') == '1', 2.0)
    values = {kv.key: kv.value for kv in probe.diagnostics()[SIMULATION].values}
    assert values['last_fault'] == 'front:dropout:0.2'
    assert before + 100.0 <= float(values['last_fault_at_s']) <= after + 100.0 + 1e-3
    assert float(values['real_time_factor']) > 0.0


def test_a_report_at_once_after_another_repeats_the_measured_real_time_factor(
        rig, monkeypatch):
    """A fault reported a millisecond after the periodic report once read 0.000 x real time."""
    graph, sim, driver, probe = rig
    graph.spin_for(3.0 * sim_hardware.FACTOR_WINDOW_S)
    measured = sim.real_time_factor()
    assert measured > 0.0
    # Every call from now on comes sooner than the window after that measure.
    monkeypatch.setattr(sim_hardware, 'FACTOR_WINDOW_S', 60.0)
    assert [sim.real_time_factor() for _ in range(100)] == [measured] * 100
    monkeypatch.undo()
    graph.spin_for(3.0 * sim_hardware.FACTOR_WINDOW_S)
    assert sim.real_time_factor() > 0.0


def test_bus_load_and_frame_counts_are_in_the_diagnostics(rig):
    graph, sim, driver, probe = rig
    graph.spin_for(1.2)
    assert graph.spin_until(lambda: float(probe.value(BUS, 'bus_load') or 0.0) > 0.0, 2.0)
    # Two boards: 3 feedback + 2 force frames per 10 ms of simulated time and a heartbeat
    # per 100 ms each, ~1000 frames per simulated second: per wall second, as fast as the
    # simulation runs on this machine just now.
    wall, simulated = time.monotonic(), sim.simulation.time
    graph.spin_for(1.0)
    speed = (sim.simulation.time - simulated) / (time.monotonic() - wall)
    rate = int(probe.value(BUS, 'frames_per_s'))
    assert 800 * speed <= rate <= 1200 * max(speed, 1.0)
    assert probe.diagnostics()[BUS].message == 'bus open'


def test_under_sim_time_nothing_is_stamped_zero_before_the_first_clock():
    """A ``use_sim_time`` node reads time 0 until /clock comes: its samples wait, reported."""
    from builtin_interfaces.msg import Time
    from hexapod_compliance.nodes.messages import stamp_seconds
    from hexapod_compliance.names import CLOCK
    from hexapod_compliance.nodes.topics import CLOCK_QOS
    from rosgraph_msgs.msg import Clock
    graph, sim, driver, probe = build(
        [Parameter('use_sim_time', value=True)],
        sim_arguments=['--ros-args', '-r', f'{CLOCK}:=/clock_of_another_graph'])
    try:
        assert graph.spin_until(
            lambda: int(probe.value('leg_driver: clock', 'unstamped_samples') or 0) > 10, 10.0)
        status = probe.diagnostics()['leg_driver: clock']
        assert status.level == b'\x01' and 'no /clock yet' in status.message, status.message
        assert '/feet/force/raw' not in probe.counts
        clock = probe.node.create_publisher(Clock, CLOCK, CLOCK_QOS)
        assert graph.spin_until(lambda: '/feet/force/raw' in probe.counts, 10.0,
                                every=lambda: clock.publish(Clock(clock=Time(sec=100))))
        assert stamp_seconds(probe.latest['/feet/force/raw'].header.stamp) == 100.0
        assert graph.spin_until(lambda: probe.diagnostics()['leg_driver: clock'].message == 'ok',
                                2.0, every=lambda: clock.publish(Clock(clock=Time(sec=100))))
    finally:
        graph.close()


@pytest.mark.slow
def test_a_simulator_that_cannot_keep_its_pace_warns_with_the_factor_and_recovers():
    """An unreachable pace (500 x real time) is WARN after the window, OK once it is dropped."""
    graph, sim, driver, probe = start(sim_parameters=[Parameter('real_time_factor',
                                                                value=500.0)])
    try:
        def level():
            status = probe.diagnostics().get(SIMULATION)
            return None if status is None else status.level[0]
        assert graph.spin_until(lambda: level() == 1, sim.pace.window_s + 3.0)
        status = probe.diagnostics()[SIMULATION]
        values = {kv.key: kv.value for kv in status.values}
        assert 'cannot keep up' in status.message and 'target 500' in status.message
        assert 0.0 < float(values['windowed_real_time_factor']) < 0.95 * 500.0
        assert values['window_s'] == f'{sim.pace.window_s:g}'
        [result] = set_parameters(graph, probe.node, [Parameter('real_time_factor', value=1.0)],
                                  'sim_hardware')
        assert result.successful
        assert graph.spin_until(lambda: level() == 0, 2.0)
    finally:
        graph.close()


def test_a_new_pace_is_kept_from_when_it_is_set_without_a_stall(rig):
    """Slowed from 1 to 0.5, the simulator once slept as long as it had run, to catch up."""
    graph, sim, driver, probe = rig
    graph.spin_for(3.0)
    [result] = set_parameters(graph, probe.node, [Parameter('real_time_factor', value=0.5)],
                              'sim_hardware')
    assert result.successful
    before = sim.simulation.time
    graph.spin_for(1.5)
    assert sim.simulation.time - before > 0.2


def test_a_command_stamped_with_a_force_sample_is_taken_three_board_cycles_after_it(rig):
    graph, sim, driver, probe = rig
    board = sim.simulation.boards['front']
    received, taken = [], []
    receive, take = board.receive, board._take_setpoint

    def receiving(message, now, positions):
        if getattr(message, 'latched_cycle', False) is not False:
            received.append(message.latched_cycle)
        receive(message, now, positions)

    def taking(values):
        taken.append(board.cycle())
        take(values)
    board.receive, board._take_setpoint = receiving, taking
    publisher = probe.node.create_publisher(JointState, '/joint_command', 1)
    target = front_joints(probe)

    def answer_the_latest_sample():
        command = joint_command('front', target)
        command.header.stamp = probe.latest['/feet/force/raw'].header.stamp
        publisher.publish(command)
    graph.spin_until(lambda: len(received) >= 50, 5.0, every=answer_the_latest_sample)
    latched = [cycle for cycle in received if cycle is not None]
    assert len(latched) == len(received), received           # every sample was known
    three_after = {(cycles['front'] + 3) % 128 for cycles in driver.driver.sample_cycles.values()}
    assert set(latched) <= three_after, (latched, three_after)
    # In one process a setpoint comes within a cycle: each is taken at its latched cycle.
    assert sum(cycle in taken for cycle in latched) >= 0.9 * len(latched), (latched, taken)
    assert set_parameters(graph, probe.node, [Parameter('setpoint_latch_cycles', value=0)])[0] \
        .successful
    received.clear()
    graph.spin_until(lambda: len(received) >= 10, 3.0, every=answer_the_latest_sample)
    assert received and all(cycle is None for cycle in received), received
    refused = set_parameters(graph, probe.node, [Parameter('setpoint_latch_cycles', value=16)])
    assert not refused[0].successful and refused[0].reason
