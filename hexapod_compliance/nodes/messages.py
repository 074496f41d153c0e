# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Conversions between the package's ROS messages and numpy arrays (one place for each)."""

import importlib

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import Transform, Wrench, WrenchStamped
from hexapod_compliance import names
from hexapod_compliance.control.force_tracking import STATE_LABELS
from hexapod_compliance.freshness import SilenceWatch
from hexapod_compliance.nodes import topics
from hexapod_compliance.robot_messages import foot_name
import numpy as np
from rclpy.clock import Clock, ClockType, JumpThreshold
from rclpy.duration import Duration
from sensor_msgs.msg import JointState, MultiDOFJointState
from std_msgs.msg import Float64MultiArray, Header, MultiArrayDimension

DIAGNOSTICS_PERIOD_S = 0.25
"""Every node publishes /diagnostics this often, so that a fault shows within a second."""


def message_class(msgtype):
    """Import the rclpy message class of ``pkg/msg/Name``."""
    package, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


def node_seconds(node):
    """Return the node's time in seconds (simulated time under ``use_sim_time``)."""
    return node.get_clock().now().nanoseconds * 1e-9


def watch_operator(node, timeout_s):
    """
    Subscribe ``node`` to ``/operator/heartbeat``; return the watch of its arrivals.

    A :class:`~hexapod_compliance.freshness.SilenceWatch` on the node's clock: the source
    ``'operator'`` is in ``silent(now)`` once heard and then silent for ``timeout_s``.
    """
    watch = SilenceWatch(timeout_s)
    node.create_subscription(Header, names.OPERATOR_HEARTBEAT,
                             lambda _: watch.heard('operator', node_seconds(node)),
                             topics.HEARTBEAT_QOS)
    return watch


def on_clock_jumping_back(node, shift):
    """
    Call ``shift(delta_s)`` (``delta_s < 0``, s) each time the node's clock jumps back.

    A looping bag or a reset simulator takes ``use_sim_time`` back. ``shift`` moves every
    arrival time the node keeps by ``delta_s``, so each input keeps its age: one that stopped
    before the jump (its sender gone) stays stale, instead of being trusted again for its whole
    timeout once the clock catches up with it, and a fresh one stays fresh. Returns the jump
    callback's handle, which the node must keep.
    """
    return node.get_clock().create_jump_callback(
        JumpThreshold(min_forward=None, min_backward=Duration(nanoseconds=-1),
                      on_clock_change=False),
        post_callback=lambda jump: shift(jump.delta.nanoseconds * 1e-9))


def stamp_seconds(stamp):
    """Return a builtin_interfaces/Time (anything with ``sec`` and ``nanosec``) in seconds."""
    return stamp.sec + 1e-9 * stamp.nanosec


def time_message(seconds):
    """
    Return ``seconds`` as a builtin_interfaces/Time, split from whole nanoseconds.

    Splitting the float instead (``int(s)`` and the rounded fraction) turns 1.9999999996 s
    into 1 s + 1e9 ns, i.e. a stamp a second early.
    """
    sec, nanosec = divmod(round(seconds * 1e9), 1_000_000_000)
    return Time(sec=int(sec), nanosec=int(nanosec))


def _wrench(force, torque):
    wrench = Wrench()
    wrench.force.x, wrench.force.y, wrench.force.z = (float(v) for v in force)
    wrench.torque.x, wrench.torque.y, wrench.torque.z = (float(v) for v in torque)
    return wrench


def wrench_message(stamp, frame_id, force, torque):
    """Build a WrenchStamped from a force and a torque (3-vectors)."""
    message = WrenchStamped()
    message.header.stamp = stamp
    message.header.frame_id = frame_id
    message.wrench = _wrench(force, torque)
    return message


def feet_wrench_message(stamp, wrenches):
    """Build a MultiDOFJointState of foot wrenches from ``{leg: (force, torque)}``."""
    message = MultiDOFJointState()
    message.header.stamp = stamp
    message.joint_names = [foot_name(leg) for leg in wrenches]
    message.wrench = [_wrench(force, torque) for force, torque in wrenches.values()]
    return message


def feet_reference_message(stamp, references):
    """Build ``/feet/reference`` from ``{leg: (position m, force N)}`` (base_link)."""
    message = MultiDOFJointState()
    message.header.stamp = stamp
    message.header.frame_id = 'base_link'
    message.joint_names = [foot_name(leg) for leg in references]
    for position, force in references.values():
        transform = Transform()
        transform.translation.x, transform.translation.y, transform.translation.z = \
            (float(v) for v in position)
        message.transforms.append(transform)
        message.wrench.append(_wrench(force, (0.0, 0.0, 0.0)))
    return message


def impedance_state_message(rows):
    """Build ``/impedance/state`` from ``{leg: state}`` (a row of STATE_LABELS per leg)."""
    width = len(STATE_LABELS)
    message = Float64MultiArray()
    message.layout.dim = [
        MultiArrayDimension(label=' '.join(rows), size=len(rows), stride=len(rows) * width),
        MultiArrayDimension(label=' '.join(STATE_LABELS), size=width, stride=width)]
    message.data = [float(v) for row in rows.values() for v in row]
    return message


def wrench_array(message):
    """Return ``(fx, fy, fz, mx, my, mz)`` of a WrenchStamped as an array."""
    force, torque = message.wrench.force, message.wrench.torque
    return np.array([force.x, force.y, force.z, torque.x, torque.y, torque.z])


def joint_positions(message, names):
    """Return the positions of ``names`` in a JointState (NaN where a name is missing)."""
    lookup = dict(zip(message.name, message.position))
    return np.array([lookup.get(name, np.nan) for name in names], dtype=float)


def joint_command_message(stamp, names, positions):
    """Build a JointState joint command (positions only)."""
    message = JointState()
    message.header.stamp = stamp
    message.name = list(names)
    message.position = [float(p) for p in positions]
    return message


def diagnostics_timer(node, callback):
    """
    Call ``callback`` every :data:`DIAGNOSTICS_PERIOD_S` of wall (steady) time.

    Not on the node's clock: under ``use_sim_time`` the diagnostics must go on when simulated
    time stops (a simulator that died, a paused bag), which is when they are needed most.
    """
    return node.create_timer(DIAGNOSTICS_PERIOD_S, callback,
                             clock=Clock(clock_type=ClockType.STEADY_TIME))


STATE_REPEAT_S = 0.1
"""A flag published on change (contact, stance) also goes out this often: a subscriber that
joins late (a restarted node) knows it within this time, on any QoS."""


class ChangeOrRepeat:
    """
    Tell when a state flag is due: at once when it changes, else every ``repeat_s`` (s).

    A contact or stance flag changes a few times per gait cycle; sent every control cycle it
    was most of the graph's messages for nothing.
    """

    def __init__(self, repeat_s=STATE_REPEAT_S):
        self.repeat_s = repeat_s
        self.value, self.sent_at = None, None

    def due(self, value, now):
        """Return True (and take it as sent) if ``value`` is to be published at ``now`` (s)."""
        if value == self.value and self.sent_at is not None and \
                self.sent_at <= now < self.sent_at + self.repeat_s:
            return False
        self.value, self.sent_at = value, now
        return True


class WholeRobotReader:
    """
    The served legs' values of whole-robot messages; a malformed one is refused and counted.

    ``reader`` is one of :mod:`hexapod_compliance.robot_messages`' (``feet_wrenches``, ...):
    a message whose names and values do not pair up loses nothing already held.
    """

    def __init__(self, node, legs):
        self.node, self.legs = node, set(legs)
        self.refused = 0

    def read(self, reader, message):
        """Return ``{leg: value}`` of the served legs in ``message``; ``{}`` if malformed."""
        try:
            values = reader(message)
        except ValueError as error:
            self.refused += 1
            self.node.get_logger().warning(f'refused input: {error}', throttle_duration_sec=1.0)
            return {}
        return {leg: value for leg, value in values.items() if leg in self.legs}

    def status(self):
        """Return the WARN status of the refused messages, or None if there were none."""
        if not self.refused:
            return None
        return diagnostic_status(1, f'{self.node.get_name()}: input', f'{self.refused} input '
                                 'messages refused (names and values do not pair up)', '',
                                 {'refused_messages': self.refused})


class NewCounts:
    """How much each of a set of counters rose since the last report (a fault between reports)."""

    def __init__(self):
        self.reported = {}

    def since_last(self, counts):
        """Return ``{name: rise}`` of the counters that rose since the last call."""
        rises = {name: value - self.reported.get(name, 0) for name, value in counts.items()
                 if value > self.reported.get(name, 0)}
        self.reported = dict(counts)
        return rises


def diagnostic_status(level, name, message, hardware_id, values):
    """Build a DiagnosticStatus; ``level`` 0 OK, 1 WARN, 2 ERROR; ``values`` a dict."""
    status = DiagnosticStatus(level=bytes([level]), name=name, message=message,
                              hardware_id=hardware_id)
    status.values = [KeyValue(key=key, value=str(value)) for key, value in values.items()]
    return status
