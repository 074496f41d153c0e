# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
End to end: the rig walks on sand under fuzzy-adaptive control, every node its own process.

Brought up as ``hexapod-compliance bringup --scenario rig_sand`` does; the test watches the real
topics. Also: run-time parameter changes through the parameter services, and a control node
that stops and comes back.
"""

import math
import time

from conftest import fresh_ros_domain
from diagnostic_msgs.msg import DiagnosticArray
from hexapod_compliance import bringup
from hexapod_compliance.locomotion.body import joint_names
from hexapod_compliance.nodes.messages import joint_positions, stamp_seconds
from hexapod_compliance.robot_messages import feet_references, feet_wrenches
from nav_msgs.msg import Odometry
import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from ros_graph import Graph, Probe
from sensor_msgs.msg import JointState, MultiDOFJointState
from std_msgs.msg import Bool

pytestmark = [pytest.mark.graph, pytest.mark.slow]
LEGS = ('front', 'rear')
FRONT_JOINTS = joint_names('front')
STRIDE, CYCLE, HEIGHT = 0.15, 8.0, 0.2 + 0.015          # mount height above ground


class Recorder(Probe):
    """Keeps time series of the topics the checks need."""

    def __init__(self):
        super().__init__('walking_probe')
        self.series = {name: [] for name in ('odom', 'front', 'rear', 'command')}
        self.node.create_subscription(Odometry, '/body/odom', self._odom, 10)
        self.subscribe(DiagnosticArray, '/diagnostics')
        self.subscribe(MultiDOFJointState, '/feet/reference')
        for leg in LEGS:
            self.subscribe(Bool, f'/{leg}/stance')
        self.node.create_subscription(MultiDOFJointState, '/feet/force/filtered', self._forces,
                                      10)
        self.node.create_subscription(JointState, '/joint_command',
                                      lambda m: self.series['command'].append(
                                          (time.monotonic(), joint_positions(m, FRONT_JOINTS),
                                           stamp_seconds(m.header.stamp))), 10)

    def _odom(self, message):
        stamp = stamp_seconds(message.header.stamp)
        p = message.pose.pose.position
        self.series['odom'].append((stamp, p.x, p.z))

    def _forces(self, message):
        references = self.latest.get('/feet/reference')
        if references is None:
            return
        desired = {leg: force[2] for leg, (_, force) in feet_references(references).items()}
        for leg, wrench in feet_wrenches(message).items():
            stance = self.latest.get(f'/{leg}/stance')
            if leg in desired and stance is not None:
                self.series[leg].append((time.monotonic(), wrench[2], desired[leg], stance.data))


@pytest.fixture(scope='module')
def rig_on_sand(tmp_path_factory):
    fresh_ros_domain()
    rclpy.init()
    processes = bringup.start_processes('rig_sand', tmp_path_factory.mktemp('logs'))
    recorder = Recorder()
    graph = Graph(recorder.node)
    assert graph.spin_until(lambda: len(recorder.series['odom']) > 10 and
                            recorder.value('leg_driver: front board', 'state') == 'ENABLED',
                            60.0), 'the graph did not come up'
    odom = recorder.series['odom']
    assert graph.spin_until(lambda: odom[-1][0] - odom[0][0] >= 2.5 * CYCLE, 120.0), \
        'the simulation did not run 2.5 gait cycles'           # simulated time, however slow
    yield graph, recorder, processes
    graph.close()
    codes = bringup.stop_processes(processes)
    rclpy.try_shutdown()
    assert all(code == 0 for code in codes.values()), \
        'exit codes: ' + ', '.join(f'{name} {code}' for name, code in codes.items())


def test_the_rig_walks_forward_by_a_stride_each_cycle(rig_on_sand, record_property):
    _, recorder, _ = rig_on_sand
    odom = np.array(recorder.series['odom'])
    t, x = odom[:, 0], odom[:, 1]
    late = t >= t[0] + CYCLE / 2                          # after the first half cycle
    speed = np.polyfit(t[late], x[late], 1)[0]
    # A gait that paused (a leg's controller late by controller_timeout_s) walks less: shown.
    paused = recorder.value('gait_generator: pause', 'paused_cycles')
    record_property('gait_paused_cycles', paused)
    assert speed * CYCLE == pytest.approx(STRIDE, rel=0.3), f'paused cycles: {paused}'


def test_body_height_stays_near_the_set_height(rig_on_sand, record_property):
    """Measured: within about 2 cm of the set height, about 1.5 cm peak to peak (margins x1.5)."""
    _, recorder, _ = rig_on_sand
    odom = np.array(recorder.series['odom'])
    height = odom[odom[:, 0] >= odom[0, 0] + 2.0, 2]
    record_property('height_error_max_m', float(np.max(np.abs(height - HEIGHT))))
    record_property('height_peak_to_peak_m', float(np.ptp(height)))
    assert np.all(np.abs(height - HEIGHT) < 0.03)
    assert np.ptp(height) < 0.025


def settled_force_errors(samples, single_support):
    """Return relative force errors of samples whose F_r held within 1 N for 0.5 s in stance."""
    t, force, desired, stance = np.array(samples).T
    errors = []
    for i in range(len(t)):
        window = (t > t[i] - 0.5) & (t <= t[i])
        carries_all = desired[i] > 0.9 * 24.0
        if stance[i] and desired[i] > 5.0 and np.ptp(desired[window]) < 1.0 and \
                np.all(stance[window]) and carries_all == single_support:
            errors.append(abs(force[i] - desired[i]) / desired[i])
    return np.array(errors)


def test_a_foot_carrying_the_body_holds_the_desired_force(rig_on_sand, record_property):
    """
    In single support the stance foot holds F_r (the body's weight).

    Measured: median error about 4 %, 90th percentile about 10 % (the sand under the one loaded
    foot keeps sinking, and the force loop catches up at the rate k_e / k_e_hat per cycle). The
    assertions keep a margin for a loaded machine; the figures are recorded as properties.
    """
    _, recorder, _ = rig_on_sand
    for leg in LEGS:
        errors = settled_force_errors(recorder.series[leg], single_support=True)
        assert len(errors) > 50, f'{leg}: too few settled single-support samples'
        record_property(f'{leg}_single_support_error_median', float(np.median(errors)))
        record_property(f'{leg}_single_support_error_p90', float(np.percentile(errors, 90)))
        assert np.median(errors) < 0.08, f'{leg}: median {np.median(errors):.3f}'
        assert np.percentile(errors, 90) < 0.25, f'{leg}: p90 {np.percentile(errors, 90):.3f}'


def set_parameters(graph, node, target, parameters):
    client = AsyncParameterClient(node, target)
    assert client.wait_for_services(timeout_sec=5.0)
    future = client.set_parameters(parameters)
    assert graph.spin_until(future.done, 5.0)
    return future.result().results


def largest_step_around(commands, moment, seconds=0.3):
    times = np.array([c[0] for c in commands])
    positions = np.array([c[1] for c in commands])
    near = (times > moment - seconds) & (times < moment + seconds)
    return float(np.max(np.abs(np.diff(positions[near], axis=0)))) if near.sum() > 2 else 0.0


def test_mode_and_gain_changes_at_run_time_are_bumpless_and_bad_values_refused(rig_on_sand):
    graph, recorder, _ = rig_on_sand
    changes = [[Parameter('mode', value='adaptive')], [Parameter('k_d', value=260.0)],
               [Parameter('mode', value='fuzzy_adaptive')]]
    for change in changes:
        before = len(recorder.series['command'])
        graph.spin_for(1.0)
        typical = largest_step_around(recorder.series['command'][before:], time.monotonic() - 0.5,
                                      0.5)
        moment = time.monotonic()
        assert set_parameters(graph, recorder.node, 'impedance_controller',
                              change)[0].successful
        graph.spin_for(1.0)
        step = largest_step_around(recorder.series['command'], moment)
        assert step < max(4.0 * typical, math.radians(1.0)), (change, step, typical)
    refused = set_parameters(graph, recorder.node, 'impedance_controller', [
        Parameter('k_d', value=-5.0), Parameter('mode', value='stiff'),
        Parameter('xi0', value=5000.0)])
    assert not any(r.successful for r in refused) and all(r.reason for r in refused)
    current = AsyncParameterClient(recorder.node, 'impedance_controller').get_parameters(
        ['k_d', 'mode'])
    assert graph.spin_until(current.done, 5.0)
    values = [v.double_value if v.type == 3 else v.string_value
              for v in current.result().values]
    assert values == [260.0, 'fuzzy_adaptive']


def test_a_stopped_control_node_makes_the_driver_hold_and_a_restart_resumes(
        rig_on_sand, tmp_path):
    graph, recorder, processes = rig_on_sand
    bringup.stop_processes({'impedance_controller': processes['impedance_controller']})
    held = graph.spin_until(
        lambda: 'no joint command' in getattr(recorder.diagnostics().get(
            'leg_driver: front board'), 'message', ''), 3.0)
    assert held, 'the driver did not report the missing commands'
    restarted = bringup.start_processes('rig_sand', tmp_path,
                                        bringup.each_alone(['impedance_controller']))
    processes.update(restarted)
    resumed = graph.spin_until(
        lambda: getattr(recorder.diagnostics().get('leg_driver: front board'), 'message',
                        '') == 'ENABLED', 30.0)
    assert resumed, 'commands did not resume after the restart'
    count = len(recorder.series['command'])
    assert graph.spin_until(lambda: len(recorder.series['command']) > count + 20, 10.0), \
        'commands do not flow again'


def held_repeats(commands):
    """
    Return how many of the last commands repeat the last one, stamp and positions.

    Two cycles may answer the same force sample (a late one): stamps are not unique, so a hold
    is the final run of identical commands.
    """
    _, held_position, held_stamp = commands[-1]
    repeats = 0
    for _, position, stamp in reversed(commands):
        if stamp != held_stamp or not np.array_equal(position, held_position):
            break
        repeats += 1
    return repeats


def test_stale_references_make_the_controller_hold_its_last_command_and_report(
        rig_on_sand, tmp_path):
    graph, recorder, processes = rig_on_sand
    bringup.stop_processes({'gait_generator': processes['gait_generator']})
    status = 'impedance_controller: front'
    assert graph.spin_until(
        lambda: getattr(recorder.diagnostics().get(status), 'message', '').startswith(
            'holding: no recent foot reference'), 5.0)
    count = len(recorder.series['command'])
    # A command is stamped with the force sample it answers, and a held command is the last one
    # sent again, stamp and all. Commands computed before the hold may still be on their way
    # (in the writer's and the probe's queues) when the report is read: they are older. None
    # may be newer than the held one, and the held one repeats, unchanged, to the end.
    assert graph.spin_until(
        lambda: len(recorder.series['command']) > count + 20
        and held_repeats(recorder.series['command'][count:]) >= 10, 10.0), \
        'the held command is not sent again'
    after_report = recorder.series['command'][count:]
    held_stamp = after_report[-1][2]
    assert max(stamp for _, _, stamp in after_report) == held_stamp, \
        'a command newer than the held one was sent during the hold'
    processes.update(bringup.start_processes('rig_sand', tmp_path,
                                             bringup.each_alone(['gait_generator'])))
    assert graph.spin_until(
        lambda: getattr(recorder.diagnostics().get(status), 'message', '') == 'tracking', 30.0)
