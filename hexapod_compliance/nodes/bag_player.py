# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
``bag_player``: replay a rosbag2 bag (``ros2 bag play`` without rosbag2_py).

Publishes the serialized messages of ``bag`` (the ``topics`` chosen, all by default; renamed by
``remap`` entries ``/from:=/to``) with their original timing scaled by ``rate``, from
``start_offset_s`` into the bag, once or in a ``loop``. With ``publish_clock`` it publishes the
bag's time on ``/clock`` at ``clock_rate_hz`` (and with every message), so nodes under
``use_sim_time`` run on the bag's time. ``~/pause`` (std_srvs/SetBool: true pauses, false
resumes) stops and restarts the bag's time. Each topic is published with the QoS its recorded
publishers offered. The replay runs in its own thread; when it ends (and ``loop`` is off) the
node reports ``done`` in ``/diagnostics`` and keeps its publishers. ``/diagnostics`` also says
how late the messages were handed to their publisher after they were due (p50, p99, max over
the last 10000; the time DDS then takes to deliver is not in it), and how many subscriptions
each topic's publisher has matched (``subscribers <topic>``: a message published before its
subscribers are matched is lost, so a replay started paused can wait for them).
"""

import collections
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from hexapod_compliance import names
from hexapod_compliance.bags.replay import load_messages, parse_remaps, ReplayTimeline
from hexapod_compliance.bags.storage import BagError
from hexapod_compliance.nodes import topics
from hexapod_compliance.nodes.messages import (
    diagnostic_status, diagnostics_timer, message_class, time_message)
from hexapod_compliance.nodes.parameters import declare, ParameterLog, ParameterSpec
from hexapod_compliance.nodes.runner import run
import numpy as np
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import QosDurability, QosReliability
from rosgraph_msgs.msg import Clock
from std_srvs.srv import SetBool

SETTINGS = [
    ParameterSpec('bag', '', 'The bag directory to replay', read_only=True),
    ParameterSpec('topics', [''], 'Topics to replay (empty: all)', read_only=True),
    ParameterSpec('remap', [''], 'Renamed topics, /from:=/to', read_only=True),
    ParameterSpec('rate', 1.0, 'Replay speed factor', 0.01, 100.0, read_only=True),
    ParameterSpec('loop', False, 'Start again at the end', read_only=True),
    ParameterSpec('start_offset_s', 0.0, 'Start this far into the bag, s', 0.0, 1e6,
                  read_only=True),
    ParameterSpec('publish_clock', True, 'Publish the bag time on /clock', read_only=True),
    ParameterSpec('clock_rate_hz', 100.0, 'Rate of /clock, Hz', 1.0, 10000.0, read_only=True),
    ParameterSpec('start_paused', False, 'Wait for ~/pause false before playing',
                  read_only=True),
]
SPIN_S = 0.002
"""The last stretch before a message is due is waited by spinning, not sleeping."""
LATENESS_WINDOW = 10000
"""Messages over which /diagnostics reports how late they were published."""


def publisher_qos(profiles):
    """Return the QoS to publish a recorded topic with: what its first publisher offered."""
    if not profiles:
        return QoSProfile(depth=10)
    offered = profiles[0]
    return QoSProfile(
        depth=max(1, int(offered.depth) or 10),
        reliability=ReliabilityPolicy.BEST_EFFORT
        if offered.reliability == QosReliability.BEST_EFFORT else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL
        if offered.durability == QosDurability.TRANSIENT_LOCAL else DurabilityPolicy.VOLATILE)


def lateness_statistics(lateness):
    """Return p50, p99 and max (ms) of how late messages were sent after they were due."""
    if not lateness:
        return {}
    p50, p99 = np.percentile(lateness, [50, 99]) * 1e3
    return {'late_p50_ms': f'{p50:.3f}', 'late_p99_ms': f'{p99:.3f}',
            'late_max_ms': f'{max(lateness) * 1e3:.3f}'}


class BagPlayerNode(Node):
    """The ``bag_player`` node (see module docstring)."""

    NAME = 'bag_player'
    PARAMETERS = SETTINGS
    """What ``--help`` and docs/nodes.md list."""

    def __init__(self, **kwargs):
        super().__init__(self.NAME, **kwargs)
        s = self.settings = declare(self, SETTINGS)
        if not s['bag']:
            raise ValueError('bag_player needs the parameter bag (a bag directory)')
        remaps = parse_remaps(s['remap'])
        try:
            self.bag_topics, self.messages = load_messages(
                s['bag'], [t for t in s['topics'] if t], s['start_offset_s'])
        except BagError as error:
            raise ValueError(str(error)) from error
        self.publishers_by_topic = {
            name: self.create_publisher(message_class(topic.msgtype), remaps.get(name, name),
                                        publisher_qos(topic.qos_profiles))
            for name, topic in self.bag_topics.items()}
        self.clock_publisher = self.create_publisher(Clock, names.CLOCK, topics.CLOCK_QOS) \
            if s['publish_clock'] else None
        self.diagnostics_publisher = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS,
                                                           topics.STATE_QOS)
        first = self.messages[0][0] * 1e-9 if self.messages else 0.0
        self.timeline = ReplayTimeline(first, s['rate'])
        self.lock = threading.Lock()
        self.wake = threading.Event()
        self.published = 0
        self.lateness = collections.deque(maxlen=LATENESS_WINDOW)
        self.loops = 0
        self.done = False
        self.running = True
        self.create_service(SetBool, '~/pause', self._on_pause)
        self.parameter_log = ParameterLog(self)
        diagnostics_timer(self, self._publish_diagnostics)
        self.get_logger().info(f'replaying {len(self.messages)} messages of '
                               f'{len(self.bag_topics)} topics from {s["bag"]} at rate '
                               f'{s["rate"]}')
        self.timeline.start(time.monotonic())
        if s['start_paused']:
            self.timeline.pause(time.monotonic())
        self.thread = threading.Thread(target=self._play, name='replay', daemon=True)
        self.thread.start()

    def _on_pause(self, request, response):
        with self.lock:
            now = time.monotonic()
            if request.data:
                self.timeline.pause(now)
            else:
                self.timeline.resume(now)
        self.wake.set()
        response.success = True
        response.message = 'paused' if request.data else 'playing'
        return response

    def _publish_clock(self, bag_seconds):
        if self.clock_publisher is None:
            return
        self.clock_publisher.publish(Clock(clock=time_message(bag_seconds)))

    def _wait_until(self, bag_seconds):
        """Wait until the message of ``bag_seconds`` is due; return when (monotonic s), or None."""
        clock_period = 1.0 / self.settings['clock_rate_hz']
        while self.running:
            with self.lock:
                due = self.timeline.due(bag_seconds)
                shown = self.timeline.bag_time(time.monotonic())
            remaining = due - time.monotonic()
            if remaining <= 0.0:
                return due
            if remaining > SPIN_S:
                self.wake.wait(min(remaining - SPIN_S, clock_period))
                self.wake.clear()
                if not self.timeline.paused:
                    self._publish_clock(min(shown, bag_seconds))
        return None

    def _play(self):
        while self.running:
            for timestamp, topic, data in self.messages:
                bag_seconds = timestamp * 1e-9
                due = self._wait_until(bag_seconds)
                if due is None:
                    return
                self._publish_clock(bag_seconds)
                with self.lock:
                    self.lateness.append(time.monotonic() - due)
                self.publishers_by_topic[topic].publish(data)
                self.published += 1
            self.loops += 1
            if not self.settings['loop'] or not self.messages:
                self.done = True
                return
            with self.lock:
                self.timeline.start(time.monotonic())

    def _publish_diagnostics(self):
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        state = 'done' if self.done else ('paused' if self.timeline.paused else 'playing')
        array.status.append(diagnostic_status(
            0, 'bag_player', state, self.settings['bag'],
            {'published': self.published, 'messages': len(self.messages),
             'loops': self.loops, **lateness_statistics(self._lateness()),
             **{f'subscribers {topic}': publisher.get_subscription_count()
                for topic, publisher in self.publishers_by_topic.items()}}))
        array.status.append(self.parameter_log.status())
        self.diagnostics_publisher.publish(array)

    def _lateness(self):
        with self.lock:
            return list(self.lateness)

    def stop_threads(self):
        """Stop the replay thread."""
        self.running = False
        self.wake.set()
        self.thread.join(timeout=2.0)

    def destroy_node(self):
        """Stop the replay thread, then destroy the node."""
        self.stop_threads()
        super().destroy_node()


def main(args=None):
    """Run the ``bag_player`` node."""
    run(BagPlayerNode, args)


if __name__ == '__main__':
    main()
