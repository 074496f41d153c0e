# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
The graph-load benchmark: the graph's traffic read off a running graph, and its relay floor.

No timing or load is asserted: the figures are the benchmark's (``hexapod-compliance bench``).
These tests prove that the traffic is read right, that a relay publishes it at its rates and
hears what it subscribes, and that the rows are formatted from what was measured.
"""

import threading

from builtin_interfaces.msg import Time
from conftest import fresh_ros_domain
from hexapod_compliance.experiments import graph_load
from hexapod_compliance.nodes.messages import feet_wrench_message
import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import MultiDOFJointState

pytestmark = pytest.mark.graph

SENSOR = {'depth': 10, 'reliability': 1, 'durability': 2}
SAMPLE = serialize_message(feet_wrench_message(Time(sec=1), {
    'front': ((0.0, 0.0, 12.0), (0.0, 0.0, 0.0))})).hex()
FEET = 'sensor_msgs/msg/MultiDOFJointState'
TRAFFIC = {
    'driver': {'publish': [['/feet/force/raw', FEET, 100.0, SENSOR, SAMPLE],
                           ['/joint_states', 'sensor_msgs/msg/JointState', 200.0, SENSOR, '']],
               'subscribe': [['/joint_command', 'sensor_msgs/msg/JointState', SENSOR]]},
    'filter': {'publish': [['/feet/force/filtered', FEET, 100.0, SENSOR, SAMPLE]],
               'subscribe': [['/feet/force/raw', FEET, SENSOR],
                             ['/joint_states', 'sensor_msgs/msg/JointState', SENSOR]]},
    'controller': {'publish': [],
                   'subscribe': [['/feet/force/filtered', FEET, SENSOR],
                                 ['/joint_states', 'sensor_msgs/msg/JointState', SENSOR]]}}


def test_the_traffic_counts_each_message_once_published_and_once_per_reader():
    published, delivered = graph_load.traffic_rates(TRAFFIC)
    assert published == 400.0
    assert delivered == 100.0 + 200.0 * 2 + 100.0


@pytest.fixture(scope='module')
def observer():
    fresh_ros_domain()
    watcher = graph_load.Observer()
    yield watcher
    watcher.close()


def test_relays_publish_the_captured_traffic_which_reads_back_as_it_was(observer):
    """The floor's relays run the traffic; read off them, it is the traffic they were given."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    relays = [graph_load.relay_node(name, traffic, context=observer.context)
              for name, traffic in TRAFFIC.items()]
    executor = SingleThreadedExecutor(context=observer.context)
    for relay in relays:
        executor.add_node(relay)
    heard = []
    observer.node.create_subscription(MultiDOFJointState, '/feet/force/filtered', heard.append,
                                      graph_load.qos_of(SENSOR))
    try:
        assert observer.wait_for_nodes(TRAFFIC, 10.0)
        executor.spin_once(timeout_sec=0.1)
        spinning = [True]

        def spin():
            while spinning[0]:
                executor.spin_once(timeout_sec=0.01)
        thread = threading.Thread(target=spin)
        thread.start()
        try:
            observer.sim_time = None                    # no /clock: rates per wall second
            traffic = observer.capture_traffic(list(TRAFFIC), seconds=2.0)
        finally:
            spinning[0] = False
            thread.join()
    finally:
        for relay in relays:
            relay.destroy_node()
        executor.shutdown()
    assert {name: sorted(t[0] for t in traffic[name]['subscribe']) for name in TRAFFIC} == {
        name: sorted(t[0] for t in TRAFFIC[name]['subscribe']) for name in TRAFFIC}
    published = {t[0]: t for name in TRAFFIC for t in traffic[name]['publish']}
    assert set(published) == {'/feet/force/raw', '/joint_states', '/feet/force/filtered'}
    assert published['/feet/force/raw'][1] == FEET
    assert published['/feet/force/raw'][3] == SENSOR
    assert heard and heard[-1].joint_names == ['front_foot'] and \
        heard[-1].wrench[0].force.z == 12.0
    assert rclpy.ok(context=observer.context)


def test_the_rows_put_the_nodes_beside_their_floor():
    nodes = {'cores': {'driver': 0.30, 'filter': 0.20}, 'idle': 0.45, 'real_time_factor': 0.99}
    floor = {'cores': {'driver': 0.10, 'filter': 0.05}, 'idle': 0.80, 'real_time_factor': None}
    text = graph_load.format_graph_load({('rig_sand', 'processes'): {
        'nodes': nodes, 'floor': floor, 'traffic': TRAFFIC,
        'discovery': [(0.5, 0.01), (3.4, 0.02), (None, None)]}})
    row = next(line for line in text.splitlines() if line.strip().startswith('rig_sand'))
    assert row.split() == ['rig_sand', 'processes', '400', '600', '0.99', '0.50', '45%',
                           '0.15', '80%']
    assert 'driver 0.30/0.10, filter 0.20/0.05' in text
    assert ('every node seen within 3 s in 1 of 3 (slowest 3.4 s), a parameter answer within '
            '1 s in 2 of 3') in text


@pytest.mark.slow
def test_the_rig_graph_and_its_floor_are_measured_and_stop_cleanly():
    fresh_ros_domain()
    result = graph_load.measure_graph('rig_sand', 'grouped', seconds=1.0, settle_s=1.0,
                                      capture_s=2.0, discovery_probes=2)
    assert set(result['nodes']['cores']) == set(result['floor']['cores']) == {
        'hardware', 'control'}
    assert result['nodes']['real_time_factor'] > 0.0
    assert set(result['floor']['exit_codes'].values()) == {0}
    rates = {t[0]: t[2] for node in result['traffic'].values() for t in node['publish']}
    for topic in ('/feet/force/raw', '/joint_command', '/clock', '/joint_states'):
        assert rates[topic] > 0.0, topic
    assert len(result['discovery']) == 2
    for seen, answered in result['discovery']:
        assert seen is not None and seen > 0.0 and answered is not None and answered > 0.0
    controller = result['traffic']['impedance_controller']
    assert '/feet/force/filtered' in [t[0] for t in controller['subscribe']]
