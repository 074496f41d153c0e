# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""The silence watch, and diagnostics_monitor on a real rclpy graph reporting a silent node."""

from diagnostic_msgs.msg import DiagnosticArray
from hexapod_compliance.freshness import SilenceWatch
from hexapod_compliance.nodes.diagnostics_monitor import DiagnosticsMonitorNode, reporter
from hexapod_compliance.nodes.messages import diagnostic_status
import pytest
import rclpy
from rclpy.parameter import Parameter
from ros_graph import Graph, Probe

pytestmark = pytest.mark.graph

STATUS = 'diagnostics_monitor: fake_node'


def test_a_source_is_silent_once_heard_and_quiet_for_longer_than_the_limit():
    watch = SilenceWatch(1.0)
    assert watch.silent(100.0) == []                      # never heard: nothing to say
    watch.heard('a', 10.0)
    watch.heard('b', 10.5)
    assert watch.silent(10.9) == []
    assert watch.silent(11.3) == ['a']
    assert watch.silences(11.3) == {'a': pytest.approx(1.3), 'b': pytest.approx(0.8)}
    assert watch.silent(9.0) == ['a', 'b']                # heard "in the future": a clock jump
    watch.heard('a', 11.3)
    assert watch.silent(11.3) == []
    assert watch.silent(11.6) == ['b']


def test_a_status_names_its_node_before_the_colon():
    assert reporter('leg_driver: front board') == 'leg_driver'
    assert reporter('gait_generator: pause') == 'gait_generator'
    assert reporter('a name without a colon') == 'a name without a colon'


@pytest.fixture(scope='module', autouse=True)
def ros():
    rclpy.init()
    yield
    rclpy.try_shutdown()


def test_a_node_that_stops_reporting_is_shown_stale_and_ok_when_it_is_back():
    monitor = DiagnosticsMonitorNode(parameter_overrides=[Parameter('stale_after_s', value=0.5)])
    probe = Probe('monitor_probe')
    probe.subscribe(DiagnosticArray, '/diagnostics')
    seen = []
    probe.node.create_subscription(
        DiagnosticArray, '/diagnostics',
        lambda a: seen.extend(s for s in a.status if s.name == STATUS), 100)
    publisher = probe.node.create_publisher(DiagnosticArray, '/diagnostics', 10)
    graph = Graph(monitor, probe.node)

    def report():
        publisher.publish(DiagnosticArray(status=[
            diagnostic_status(0, 'fake_node: item', 'ok', 'x', {})]))

    def latest():
        return seen[-1] if seen else None
    try:
        assert graph.spin_until(lambda: latest() is not None and
                                latest().message == 'reporting', 5.0, every=report, period=0.1)
        assert not any(s.level == b'\x03' for s in seen)
        graph.spin_until(lambda: latest().level == b'\x03', 2.0)      # it stops
        assert latest().level == b'\x03' and 'no report for' in latest().message
        assert float({kv.key: kv.value for kv in latest().values}['last_report_s']) >= 0.5
        assert graph.spin_until(lambda: latest().level == b'\x00', 2.0, every=report,
                                period=0.1)                            # and comes back
        assert not any(s.name.startswith('diagnostics_monitor: diagnostics_monitor')
                       for s in probe.latest['/diagnostics'].status)
    finally:
        graph.close()


def test_a_node_that_goes_silent_is_reported_at_once_not_at_the_next_report(slow_reports):
    """With periodic reports once a minute, STALE still shows right after stale_after_s."""
    import time
    from hexapod_compliance.nodes.diagnostics_monitor import CHECK_PERIOD_S
    monitor = DiagnosticsMonitorNode(parameter_overrides=[Parameter('stale_after_s', value=0.5)])
    probe = Probe('monitor_probe')
    stale = []
    probe.node.create_subscription(
        DiagnosticArray, '/diagnostics', lambda a: stale.extend(
            time.monotonic() for s in a.status if s.name == STATUS and s.level == b'\x03'), 100)
    publisher = probe.node.create_publisher(DiagnosticArray, '/diagnostics', 10)
    graph = Graph(monitor, probe.node)
    try:
        assert graph.spin_until(lambda: publisher.get_subscription_count() > 0, 5.0)
        sent = []

        def report():
            publisher.publish(DiagnosticArray(status=[
                diagnostic_status(0, 'fake_node: item', 'ok', 'x', {})]))
            sent.append(time.monotonic())
        graph.spin_until(lambda: False, 0.5, every=report, period=0.1)
        assert graph.spin_until(lambda: bool(stale), 3.0), 'never reported STALE'
        late = stale[0] - sent[-1]
        assert 0.5 <= late < 0.5 + CHECK_PERIOD_S + 0.25, late
    finally:
        graph.close()
