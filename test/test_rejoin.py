# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
A node deaf to a publisher still in the graph rejoins it on a new DDS participant.

The rule (:class:`~hexapod_compliance.freshness.SilentInputs`) without ROS, then a
``force_filter`` process whose raw samples stop while their publisher stays: it rejoins once,
keeps the parameters it was given at run time, says so in ``/diagnostics`` and filters again
when the samples come back. No publisher at all is no reason to rejoin.
"""

import re

from diagnostic_msgs.msg import DiagnosticArray
from hexapod_compliance import names
from hexapod_compliance.bringup import stop_processes
from hexapod_compliance.experiments import replay_timing
from hexapod_compliance.freshness import SilentInputs
from hexapod_compliance.nodes import rejoin, topics
from hexapod_compliance.nodes.messages import feet_wrench_message
from hypothesis import given, strategies as st
import pytest
import rclpy
from rclpy.duration import Duration
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from ros_graph import Graph, Probe
from sensor_msgs.msg import MultiDOFJointState

pytestmark = pytest.mark.graph

AFTER_S = 20.0
TOPIC = '/feet/force/raw'


def test_an_input_silent_for_long_from_a_present_publisher_is_reported_with_its_silence():
    inputs = SilentInputs(AFTER_S)
    inputs.heard(TOPIC, 5.0, 5.0)
    assert inputs.silent(25.0, 30.0, lambda topic: 1) == []
    assert inputs.silent(25.5, 30.0, lambda topic: 1) == [(TOPIC, 20.5)]
    inputs.after_s = 30.0                              # rejoin_after_s changed at run time
    assert inputs.silent(25.5, 30.0, lambda topic: 1) == []


@given(silence=st.floats(0.0, 1e6), clock_ran=st.floats(0.0, 1e3), publishers=st.integers(0, 3),
       after_s=st.one_of(st.floats(0.0, 100.0), st.just(float('nan'))))
def test_only_a_silence_past_the_bar_with_a_publisher_and_a_running_clock_is_reported(
        silence, clock_ran, publishers, after_s):
    inputs = SilentInputs(after_s)
    inputs.heard(TOPIC, 0.0, 0.0)
    reported = inputs.silent(silence, clock_ran, lambda topic: publishers)
    expected = after_s > 0.0 and silence > after_s and clock_ran > 0.0 and publishers > 0
    assert reported == ([(TOPIC, silence)] if expected else [])


def test_after_a_rejoin_only_a_sample_stamped_since_clears_the_warning(
        monkeypatch, ros_in_a_domain_of_its_own):
    monkeypatch.setitem(rejoin.REJOINS, 'rejoined', ['nothing on /feet/force/raw for 3 s'])
    node = rclpy.create_node('rejoined')
    try:
        watch = rejoin.RejoinWatch(node)
        subscription = watch.subscribe(MultiDOFJointState, TOPIC, lambda message: None,
                                       topics.SENSOR_QOS)
        now = node.get_clock().now()

        def sample(seconds_from_now):
            stamp = (now + Duration(seconds=seconds_from_now)).to_msg()
            return feet_wrench_message(stamp, {'front': ([0.0, 0.0, 10.0], [0.0] * 3)})
        subscription.callback(sample(-1.0))           # from the writer's history
        assert watch.status().level == b'\x01'
        assert watch.status().message.endswith('; not heard since: /feet/force/raw')
        subscription.callback(sample(0.0))
        assert watch.status().level == b'\x00'
        assert watch.status().message == ('rejoined the graph 1 time, the last for nothing on '
                                          '/feet/force/raw for 3 s')
    finally:
        node.destroy_node()


@pytest.mark.slow
def test_a_filter_deaf_to_a_live_publisher_rejoins_keeps_its_parameters_and_filters_again(
        tmp_path, ros_in_a_domain_of_its_own):
    process = replay_timing.node_process('force_filter', tmp_path / 'force_filter.log',
                                         'rejoin_after_s:=3.0')
    probe = Probe()
    probe.subscribe(DiagnosticArray, names.DIAGNOSTICS)
    probe.subscribe(MultiDOFJointState, '/feet/force/filtered')
    graph = Graph(probe.node)
    links = 'force_filter: graph links'

    def status():
        return probe.diagnostics().get(links)
    try:
        assert graph.spin_until(lambda: status() is not None, 30.0), 'force_filter did not start'
        graph.spin_for(4.5)               # longer than rejoin_after_s, but no publisher at all
        assert (status().level, status().message) == (b'\x00', 'ok')
        client = AsyncParameterClient(probe.node, 'force_filter')
        assert client.wait_for_services(timeout_sec=5.0)
        future = client.set_parameters([Parameter('cutoff_hz', value=15.0)])
        assert graph.spin_until(future.done, 5.0) and future.result().results[0].successful

        publisher = probe.node.create_publisher(MultiDOFJointState, names.FORCE_RAW,
                                                topics.SENSOR_QOS)

        def send():
            stamp = probe.node.get_clock().now().to_msg()
            publisher.publish(feet_wrench_message(stamp, {
                leg: ([0.0, 0.0, 10.0], [0.0] * 3) for leg in ('front', 'rear')}))

        def filtered_count():
            return probe.counts.get('/feet/force/filtered', 0)
        assert graph.spin_until(lambda: filtered_count() > 50, 10.0, every=send), \
            'no filtered force'
        [before] = probe.node.get_publishers_info_by_topic('/feet/force/filtered')

        # The publishers stay, silent: the filter hears nothing for rejoin_after_s.
        assert graph.spin_until(lambda: status().message.startswith('rejoined'), 10.0), \
            status().message
        assert status().level == b'\x01', status().message
        assert re.search(r'for nothing on /feet/force/raw for [34] s from the 1 publisher '
                         'in the graph; not heard since: /feet/force/raw$',
                         status().message), status().message
        assert {v.key: v.value for v in status().values}['rejoins'] == '1'

        def new_participant():
            found = probe.node.get_publishers_info_by_topic('/feet/force/filtered')
            return len(found) == 1 and found[0].endpoint_gid != before.endpoint_gid
        assert graph.spin_until(new_participant, 10.0)
        future = client.get_parameters(['cutoff_hz', 'rejoin_after_s'])
        assert graph.spin_until(future.done, 5.0)
        assert [v.double_value for v in future.result().values] == [15.0, 3.0]

        count = filtered_count()
        assert graph.spin_until(lambda: filtered_count() > count + 50, 10.0, every=send)
        assert graph.spin_until(lambda: status().level == b'\x00', 5.0, every=send)
        assert status().message.startswith('rejoined the graph 1 time, the last for nothing on ')
        assert 'not heard since' not in status().message
        assert process.poll() is None
    finally:
        codes = stop_processes({'force_filter': process})
    assert codes == {'force_filter': 0}
    assert 'rejoining the graph: nothing on /' in (tmp_path / 'force_filter.log').read_text()
