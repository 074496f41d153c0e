# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
``bag_recorder``: record topics into a rosbag2 bag (``ros2 bag record`` without rosbag2_py).

Topics are chosen by ``topics`` (a list) or ``topic_regex`` (default: all) minus
``exclude_regex``, and discovered as they appear (every ``discovery_period_s``). Each is
subscribed raw (serialized CDR, nothing decoded) with a QoS its publishers are compatible with;
their offered QoS profiles go into the bag's metadata. Messages are written with their receive
time on the node's clock (simulated time under ``use_sim_time``). Storage ``mcap`` (default)
or ``sqlite3`` in ``output`` (default ``bags/rosbag2_<date>-<time>``); the bag is flushed
every ``flush_period_s``, so a SIGKILL loses at most that much
(``hexapod-compliance bag salvage DIR`` mends such a bag); SIGINT/SIGTERM close it completely.
``max_bag_size_mb`` and ``max_bag_duration_s`` split the bag into files (``<name>_0.mcap``,
``<name>_1.mcap``, ...) as ``ros2 bag record --max-bag-size/--max-bag-duration`` does; the
size is checked at each flush.
A topic that arrived steadily and then fell silent for over ``gap_s`` (the link to its
publisher down, a sender gone; :mod:`hexapod_compliance.bags.gaps`) is a gap: the recorder
goes on, reports it in ``/diagnostics`` (WARN while it lasts) and writes it into the bag on
``/bag_recorder/gaps`` when the topic comes back (or the bag is closed), so a hole in a bag
is never silent. A directory that cannot be written, or a disk that fills up, stops the
recording with an ERROR in ``/diagnostics`` and the log; the node stays up and the graph is not
affected.
"""

from datetime import datetime
import re
import time

from diagnostic_msgs.msg import DiagnosticArray
from hexapod_compliance import names
from hexapod_compliance.bags.gaps import GapWatch
from hexapod_compliance.bags.storage import BagError, BagWriter, known_type, STORAGES
from hexapod_compliance.nodes import topics
from hexapod_compliance.nodes.messages import diagnostic_status, diagnostics_timer, message_class
from hexapod_compliance.nodes.parameters import declare, ParameterLog, ParameterSpec
from hexapod_compliance.nodes.runner import run
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, \
    QosTime

SETTINGS = [
    ParameterSpec('topics', [''], 'Topics to record (empty: use topic_regex)', read_only=True),
    ParameterSpec('topic_regex', '.*', 'Record the topics whose names match', read_only=True),
    ParameterSpec('exclude_regex', '', 'Leave out the topics whose names match',
                  read_only=True),
    ParameterSpec('storage', 'mcap', 'Storage plugin', choices=tuple(STORAGES),
                  read_only=True),
    ParameterSpec('output', '', 'Bag directory (default bags/rosbag2_<date>-<time>)',
                  read_only=True),
    ParameterSpec('flush_period_s', 0.25, 'Write everything to disk this often, s', 0.01,
                  10.0, read_only=True),
    ParameterSpec('max_bag_size_mb', 0.0, 'Start a new file of the bag at this size, MB (0: one '
                  'file)', 0.0, 1e6, read_only=True),
    ParameterSpec('max_bag_duration_s', 0.0, 'Start a new file of the bag after this long, s '
                  '(0: one file)', 0.0, 1e6, read_only=True),
    ParameterSpec('gap_s', 1.0, 'A topic that arrives at least every gap_s / 4 and is silent '
                  'for longer than this is a gap, written into the bag on /bag_recorder/gaps, s',
                  0.05, 3600.0, read_only=True),
    ParameterSpec('discovery_period_s', 0.5, 'Look for new topics this often, s', 0.05, 60.0,
                  read_only=True),
]


def _seconds(duration):
    nanoseconds = duration.nanoseconds
    return QosTime(nanoseconds // 1_000_000_000, nanoseconds % 1_000_000_000)


def bag_qos(profile):
    """Convert an rclpy QoSProfile into the rosbags one written into the metadata."""
    return Qos(QosHistory(int(profile.history)), int(profile.depth),
               QosReliability(int(profile.reliability)), QosDurability(int(profile.durability)),
               _seconds(profile.deadline), _seconds(profile.lifespan),
               QosLiveliness(int(profile.liveliness)),
               _seconds(profile.liveliness_lease_duration),
               bool(profile.avoid_ros_namespace_conventions))


def subscription_qos(offered):
    """Return a QoS every offered profile serves: reliable/transient only if all offer it."""
    reliable = all(p.reliability == ReliabilityPolicy.RELIABLE for p in offered)
    transient = bool(offered) and all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL
                                      for p in offered)
    return QoSProfile(depth=100,
                      reliability=ReliabilityPolicy.RELIABLE if reliable
                      else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if transient
                      else DurabilityPolicy.VOLATILE)


class BagRecorderNode(Node):
    """The ``bag_recorder`` node (see module docstring)."""

    NAME = 'bag_recorder'
    PARAMETERS = SETTINGS
    """What ``--help`` and docs/nodes.md list."""
    SHUTDOWN_GRACE_S = 60.0
    """Closing a long recording writes its index and metadata: not cut short (runner)."""

    def __init__(self, **kwargs):
        super().__init__(self.NAME, **kwargs)
        self.settings = declare(self, SETTINGS)
        s = self.settings
        self.chosen = [t for t in s['topics'] if t]
        self.include = re.compile(s['topic_regex'])
        self.exclude = re.compile(s['exclude_regex']) if s['exclude_regex'] else None
        self.path = s['output'] or datetime.now().strftime('bags/rosbag2_%Y_%m_%d-%H_%M_%S')
        self.subscriptions_by_topic = {}
        self.skipped = {}
        self.gaps = GapWatch(s['gap_s'])
        self.error = None
        self.writer = None
        try:
            self.writer = BagWriter(self.path, s['storage'],
                                    max_file_bytes=int(s['max_bag_size_mb'] * 1e6),
                                    max_file_duration_ns=int(s['max_bag_duration_s'] * 1e9))
            self.get_logger().info(f'recording into {self.path} ({s["storage"]})')
        except BagError as error:
            self._fail(str(error))
        self.diagnostics_publisher = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS,
                                                           topics.STATE_QOS)
        # On the wall clock: discovery and flushing must go on when simulated time stands
        # still (a paused replay, a simulator not started yet).
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(s['discovery_period_s'], self._discover, clock=wall)
        self.create_timer(s['flush_period_s'], self._flush, clock=wall)
        self.parameter_log = ParameterLog(self)
        diagnostics_timer(self, self._publish_diagnostics)
        self._discover()

    def _fail(self, reason):
        self.error = reason
        self.get_logger().error(f'recording stopped: {reason}')
        if self.writer is not None:
            try:
                self.writer.close()
            except OSError:
                self.get_logger().error(f'{self.path} could not be closed; what was written is '
                                        f'kept by: hexapod-compliance bag salvage {self.path}')
            self.writer = None
        for subscription in self.subscriptions_by_topic.values():
            self.destroy_subscription(subscription)
        self.subscriptions_by_topic = {}

    def _wanted(self, topic):
        if self.chosen:
            return topic in self.chosen
        return bool(self.include.fullmatch(topic)) and not (
            self.exclude and self.exclude.fullmatch(topic))

    def _discover(self):
        if self.writer is None:
            return
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subscriptions_by_topic or topic in self.skipped or \
                    not self._wanted(topic):
                continue
            msgtype = types[0]
            if len(types) > 1 or not known_type(msgtype):
                self.skipped[topic] = f'type {types} cannot be recorded'
                self.get_logger().warning(f'{topic}: {self.skipped[topic]}')
                continue
            offered = [info.qos_profile for info in self.get_publishers_info_by_topic(topic)]
            if not offered:
                continue                            # no publisher yet: its QoS is unknown
            self.writer.add_topic(topic, msgtype, [bag_qos(p) for p in offered])
            self.subscriptions_by_topic[topic] = self.create_subscription(
                message_class(msgtype), topic,
                lambda data, topic=topic: self._write(topic, data),
                subscription_qos(offered), raw=True)

    def _write(self, topic, data):
        if self.writer is None:
            return
        stamp = self.get_clock().now().nanoseconds
        try:
            self.writer.write(topic, stamp, data)
            gap = self.gaps.arrived(topic, time.monotonic(), stamp)
            if gap is not None:
                self._write_gap(gap, stamp)
        except OSError as error:
            self._fail(f'cannot write {self.path}: {error.strerror or error}')

    def _write_gap(self, gap, end_stamp_ns):
        """Write ``gap`` into the bag on /bag_recorder/gaps, stamped ``end_stamp_ns``."""
        self.get_logger().warning(f'{gap.topic}: nothing for {gap.length_s:.2f} s')
        array = DiagnosticArray()
        array.header.stamp.sec, array.header.stamp.nanosec = divmod(end_stamp_ns, 1_000_000_000)
        array.status.append(diagnostic_status(
            1, 'bag_recorder: gap', f'{gap.topic}: nothing for {gap.length_s:.2f} s', gap.topic,
            {'length_s': f'{gap.length_s:.3f}', 'from_ns': gap.start_stamp_ns,
             'to_ns': end_stamp_ns}))
        self.writer.add_topic(names.BAG_GAPS, 'diagnostic_msgs/msg/DiagnosticArray')
        self.writer.write(names.BAG_GAPS, end_stamp_ns, serialize_message(array))

    def _flush(self):
        if self.writer is None:
            return
        try:
            self.writer.flush()
        except OSError as error:
            self._fail(f'cannot write {self.path}: {error.strerror or error}')

    def _publish_diagnostics(self):
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        counts = {} if self.writer is None else self.writer.counts
        level, message = (2, f'not recording: {self.error}') if self.error else \
            (0, f'recording {len(counts)} topics, {sum(counts.values())} messages')
        silent = self.gaps.open_gaps(time.monotonic())
        if silent and not self.error:
            level = 1
            message += '; nothing for ' + ', '.join(f'{gap.length_s:.1f} s on {gap.topic}'
                                                    for gap in silent)
        array.status.append(diagnostic_status(level, 'bag_recorder', message, self.path,
                                              {'bag': self.path, 'gaps': len(self.gaps.found),
                                               **counts}))
        array.status.append(self.parameter_log.status())
        self.diagnostics_publisher.publish(array)

    def destroy_node(self):
        """Close the bag completely (summary, metadata.yaml), then destroy the node."""
        if self.writer is not None:
            try:
                stamp = self.get_clock().now().nanoseconds
                for gap in self.gaps.open_gaps(time.monotonic()):
                    self._write_gap(gap, stamp)             # silent until the end
                self.writer.close()
                self.get_logger().info(f'bag closed: {self.path}')
            except OSError as error:
                self.get_logger().error(f'closing {self.path} failed: {error}')
            self.writer = None
        super().destroy_node()


def main(args=None):
    """Run the ``bag_recorder`` node."""
    run(BagRecorderNode, args)


if __name__ == '__main__':
    main()
