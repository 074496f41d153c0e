# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Helpers for tests on a real rclpy graph: a probe node and spinning until a condition."""

import time

from hexapod_compliance.nodes.diagnostics_monitor import reporter
import rclpy
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState


class Probe:
    """A test node that records the latest message of each subscribed topic."""

    def __init__(self, name='probe'):
        self.node = rclpy.create_node(name)
        self.latest = {}
        self.counts = {}
        self.statuses = {}

    def subscribe(self, message_type, topic):
        def store(message):
            self.latest[topic] = message
            self.counts[topic] = self.counts.get(topic, 0) + 1
            if topic == '/diagnostics' and message.status:     # each node's last report, whole
                self.statuses[reporter(message.status[0].name)] = message.status
        self.node.create_subscription(message_type, topic, store, 10)

    def diagnostics(self):
        """Return ``{status name: status}`` of every node's last /diagnostics report."""
        return {status.name: status for report in self.statuses.values() for status in report}

    def value(self, status_name, key):
        status = self.diagnostics().get(status_name)
        if status is None:
            return None
        return {kv.key: kv.value for kv in status.values}.get(key)


class Graph:
    """Nodes spun together by one SingleThreadedExecutor (the only one that keeps up here)."""

    def __init__(self, *nodes):
        self.executor = SingleThreadedExecutor()
        self.nodes = list(nodes)
        for node in nodes:
            self.executor.add_node(node)

    def add(self, node):
        self.nodes.append(node)
        self.executor.add_node(node)

    def remove(self, node):
        """Stop spinning ``node`` and destroy it (a node stopped in the middle of a test)."""
        self.nodes.remove(node)
        self.executor.remove_node(node)
        node.destroy_node()

    def spin_for(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.005)

    def spin_until(self, condition, timeout, every=None, period=0.01):
        """
        Spin until ``condition()`` is true; return whether it became true in time.

        ``every()``, if given, is called once per ``period`` (s), like a 100 Hz controller.
        """
        end = time.monotonic() + timeout
        next_call = time.monotonic()
        while time.monotonic() < end:
            if every is not None and time.monotonic() >= next_call:
                every()
                next_call += period
            self.executor.spin_once(timeout_sec=0.002)
            if condition():
                return True
        return False

    def close(self):
        for node in list(self.nodes):
            self.remove(node)
        self.executor.shutdown()


def joint_command(leg, positions):
    message = JointState()
    message.name = [f'{leg}_root', f'{leg}_hip', f'{leg}_knee']
    message.position = [float(p) for p in positions]
    return message
