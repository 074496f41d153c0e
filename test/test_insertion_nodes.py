# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""body_accommodation's insertion on a real rclpy graph: services, phases, limits, bad input."""

import math

from geometry_msgs.msg import TwistStamped, WrenchStamped
from hexapod_compliance.nodes.body_accommodation import BodyAccommodationNode
from hexapod_compliance.nodes.messages import wrench_message
import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from ros_graph import Graph, Probe
from std_msgs.msg import String
from std_srvs.srv import Trigger

pytestmark = pytest.mark.graph


@pytest.fixture(scope='module', autouse=True)
def ros():
    rclpy.init()
    yield
    rclpy.try_shutdown()


class InsertionRig:
    """The node with source tool, a probe, a tool-force publisher and the two services."""

    def __init__(self, **parameters):
        overrides = [Parameter('robot', value='hexapod'), Parameter('source', value='tool'),
                     Parameter('normal_force_n', value=5.0),
                     Parameter('normal_gain_mps_per_n', value=0.002)]
        overrides += [Parameter(name, value=value) for name, value in parameters.items()]
        self.node = BodyAccommodationNode(parameter_overrides=overrides)
        self.probe = Probe('insertion_probe')
        self.probe.subscribe(TwistStamped, '/body/accommodation')
        self.probe.subscribe(String, '/insertion/phase')
        self.tool = self.probe.node.create_publisher(WrenchStamped, '/tool/wrench', 10)
        self.start = self.probe.node.create_client(Trigger, '/insertion/start')
        self.abort = self.probe.node.create_client(Trigger, '/insertion/abort')
        self.graph = Graph(self.node, self.probe.node)
        self.force = (0.0, 0.0, 0.0)
        assert self.graph.spin_until(lambda: self.start.service_is_ready() and
                                     self.abort.service_is_ready(), 5.0)

    def publish(self):
        stamp = self.probe.node.get_clock().now().to_msg()
        self.tool.publish(wrench_message(stamp, 'tool', self.force, (0.0, 0.0, 0.0)))

    def call(self, client):
        future = client.call_async(Trigger.Request())
        assert self.graph.spin_until(future.done, 5.0, every=self.publish)
        return future.result()

    def velocity(self):
        twist = self.probe.latest['/body/accommodation'].twist.linear
        return np.array([twist.x, twist.y, twist.z])

    def until_phase(self, phase, timeout=3.0):
        return self.graph.spin_until(
            lambda: getattr(self.probe.latest.get('/insertion/phase'), 'data', None) == phase,
            timeout, every=self.publish)

    def close(self):
        self.graph.close()


@pytest.fixture
def rig():
    rig = InsertionRig()
    yield rig
    rig.close()


def test_start_needs_a_tool_force_then_approaches_along_the_tube(rig):
    future = rig.start.call_async(Trigger.Request())
    assert rig.graph.spin_until(future.done, 5.0)           # nothing on /tool/wrench yet
    assert not future.result().success and 'tool/wrench' in future.result().message
    assert rig.until_phase('idle')
    answer = rig.call(rig.start)
    assert answer.success, answer.message
    assert rig.until_phase('approach')
    assert rig.graph.spin_until(lambda: rig.velocity()[0] > 0.0, 2.0, every=rig.publish)
    np.testing.assert_allclose(rig.velocity(), [0.01, 0.0, 0.0])        # lambda F_p
    again = rig.call(rig.start)
    assert not again.success and 'already running' in again.message


def test_abort_backs_off_and_says_so(rig):
    assert not rig.call(rig.abort).success                  # nothing running
    assert rig.call(rig.start).success
    rig.force = (-2.0, 3.0, 0.0)                            # on the funnel
    assert rig.until_phase('following')
    answer = rig.call(rig.abort)
    assert answer.success and 'aborted' in answer.message
    assert rig.until_phase('backing_off')
    assert rig.graph.spin_until(lambda: rig.velocity()[0] < 0.0, 2.0, every=rig.publish)
    np.testing.assert_allclose(rig.velocity(), [-0.02, 0.0, 0.0])


def test_an_excessive_tool_force_aborts(rig):
    assert rig.call(rig.start).success
    rig.force = (-80.0, 0.0, 0.0)
    assert rig.until_phase('backing_off')
    assert 'above' in rig.node.insertion.reason


def test_an_insertion_holds_while_its_operator_is_gone_and_goes_on_when_it_returns():
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import Header
    rig = InsertionRig(operator_timeout_s=0.3)
    try:
        rig.probe.subscribe(DiagnosticArray, '/diagnostics')
        heartbeat = rig.probe.node.create_publisher(Header, '/operator/heartbeat', 1)
        beating = [True]

        def publish():
            rig.publish()
            if beating[0]:
                heartbeat.publish(Header(frame_id='station'))

        def operator():
            return rig.probe.value('body_accommodation: insertion', 'operator')

        def insertion():
            return rig.probe.diagnostics()['body_accommodation: insertion'].message
        assert rig.graph.spin_until(lambda: operator() == 'present', 5.0, every=publish)
        assert rig.call(rig.start).success
        rig.force = (-2.0, 3.0, 0.0)                            # on the funnel, below F_p
        assert rig.graph.spin_until(
            lambda: rig.probe.latest['/insertion/phase'].data == 'following', 3.0, every=publish)
        assert rig.velocity()[0] > 0.0, 'sliding on towards the hole'
        beating[0] = False                                      # the station is gone
        assert rig.graph.spin_until(lambda: operator() == 'gone', 3.0, every=publish)
        assert rig.graph.spin_until(lambda: 'held, the operator is gone' in insertion(), 2.0,
                                    every=publish)
        np.testing.assert_array_equal(rig.velocity(), [0.0, 0.0, 0.0])   # stands
        assert rig.probe.latest['/insertion/phase'].data == 'following'
        beating[0] = True
        assert rig.graph.spin_until(lambda: rig.velocity()[0] > 0.0, 3.0, every=publish)
        assert rig.probe.latest['/insertion/phase'].data == 'following'
    finally:
        rig.close()


@pytest.mark.parametrize('bad', [math.nan, math.inf])
def test_non_finite_tool_readings_are_dropped_and_a_silent_sensor_aborts(rig, bad):
    assert rig.call(rig.start).success
    rig.force = (bad, 0.0, 0.0)                              # every reading is bad from now
    assert rig.until_phase('backing_off')
    assert 'stale' in rig.node.insertion.reason


def test_the_law_switches_at_run_time_and_bad_values_are_refused(rig):
    results = rig.node.set_parameters([Parameter('law', value='linear')])
    assert results[0].successful
    assert rig.node.insertion.parameters.law == 'linear'
    refused = rig.node.set_parameters([Parameter('law', value='spiral')])
    assert not refused[0].successful and 'law' in refused[0].reason
    too_hard = rig.node.set_parameters([Parameter('normal_force_n', value=45.0)])
    assert not too_hard[0].successful and 'max_force_n' in too_hard[0].reason
    assert rig.node.insertion.parameters.normal_force_n == 5.0
    future = rig.start.call_async(Trigger.Request())        # linear with zero gains: refused
    assert rig.graph.spin_until(future.done, 5.0, every=rig.publish)
    assert not future.result().success and 'do not move' in future.result().message


def test_the_speed_limit_holds_whatever_the_force():
    rig = InsertionRig(max_speed_mps=0.004)
    try:
        assert rig.call(rig.start).success
        rig.force = (-3.0, 25.0, -20.0)
        assert rig.until_phase('following')
        rig.graph.spin_until(lambda: False, 0.3, every=rig.publish)
        assert np.linalg.norm(rig.velocity()) <= 0.004 + 1e-9
    finally:
        rig.close()


def test_a_pause_of_the_tool_force_holds_the_insertion_and_a_longer_one_aborts_it():
    """Stale (older than force_timeout_s): the body stands; older than force_lost_s: abort."""
    from diagnostic_msgs.msg import DiagnosticArray
    rig = InsertionRig(force_timeout_s=0.1, force_lost_s=1.5)
    try:
        rig.probe.subscribe(DiagnosticArray, '/diagnostics')

        def insertion():
            status = rig.probe.diagnostics().get('body_accommodation: insertion')
            return status.message if status is not None else ''
        assert rig.call(rig.start).success
        rig.force = (-2.0, 3.0, 0.0)                            # on the funnel, below F_p
        assert rig.until_phase('following')
        assert rig.velocity()[0] > 0.0, 'sliding on towards the hole'
        assert rig.graph.spin_until(lambda: not np.any(rig.velocity()), 1.0)   # no force: held
        assert rig.graph.spin_until(lambda: 'held, the tool force is' in insertion(), 1.2)
        assert rig.probe.latest['/insertion/phase'].data == 'following'
        assert rig.graph.spin_until(lambda: rig.velocity()[0] > 0.0, 1.0, every=rig.publish)
        assert rig.probe.latest['/insertion/phase'].data == 'following'   # went on
        assert rig.graph.spin_until(
            lambda: rig.probe.latest['/insertion/phase'].data == 'backing_off', 4.0)
        assert 'stale' in rig.node.insertion.reason
    finally:
        rig.close()


def test_force_lost_s_must_exceed_force_timeout_s(rig):
    refused = rig.node.set_parameters([Parameter('force_lost_s', value=0.1)])
    assert not refused[0].successful and 'force_timeout_s' in refused[0].reason
    assert rig.node.values['force_lost_s'] == 1.0
