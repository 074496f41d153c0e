# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
End to end: the hexapod inserts the tube through the node graph, every node its own process.

Brought up as ``hexapod-compliance bringup --scenario insertion`` does; the test calls
``/insertion/start`` as ``insertion_teleop`` does and watches the real topics: the tube's
wrench from the CAN bus, the phases, the body's motion.
"""

from conftest import fresh_ros_domain
from geometry_msgs.msg import WrenchStamped
from hexapod_compliance import bringup
from nav_msgs.msg import Odometry
import numpy as np
import pytest
import rclpy
from ros_graph import Graph, Probe
from std_msgs.msg import String
from std_srvs.srv import Trigger

pytestmark = pytest.mark.slow


def test_the_graph_inserts_the_tube_when_asked(tmp_path):
    fresh_ros_domain()
    rclpy.init()
    processes = bringup.start_processes('insertion', tmp_path)
    probe = Probe('insertion_graph_probe')
    phases, forces, odom = [], [], []
    probe.node.create_subscription(
        String, '/insertion/phase',
        lambda m: phases.append(m.data) if not phases or phases[-1] != m.data else None, 10)
    probe.node.create_subscription(
        WrenchStamped, '/tool/wrench',
        lambda m: forces.append(np.linalg.norm([m.wrench.force.x, m.wrench.force.y,
                                                m.wrench.force.z])), 100)
    probe.node.create_subscription(
        Odometry, '/body/odom', lambda m: odom.append((m.header.stamp.sec + 1e-9 *
                                                       m.header.stamp.nanosec,
                                                       m.pose.pose.position.y)), 10)
    start = probe.node.create_client(Trigger, '/insertion/start')
    graph = Graph(probe.node)
    try:
        assert graph.spin_until(lambda: start.service_is_ready() and len(forces) > 10 and
                                phases == ['idle'] and len(odom) > 10, 90.0), \
            f'the graph did not come up: phases {phases}, {len(forces)} tool samples'
        assert graph.spin_until(lambda: odom[-1][0] > 1.5, 60.0)       # standing, loaded
        answer = start.call_async(Trigger.Request())
        assert graph.spin_until(answer.done, 10.0) and answer.result().success, \
            answer.result()
        began = odom[-1][0]
        assert graph.spin_until(lambda: 'done' in phases or 'aborted' in phases, 240.0), \
            f'phases {phases} after {odom[-1][0] - began:.1f} s of simulated time'
        assert phases[:3] == ['idle', 'approach', 'following'] and \
            phases[-2:] == ['entry', 'done'], phases
        assert max(forces) < 40.0
        assert abs(odom[-1][1] - 0.04) < 0.012          # the body went to the hole's side
    finally:
        graph.close()
        codes = bringup.stop_processes(processes)
        rclpy.try_shutdown()
    assert all(code == 0 for code in codes.values()), codes
