# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Every topic and service name of the package, with its QoS (the contract: docs/design.md)."""

from hexapod_compliance import robot_messages
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

SENSOR_QOS = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                        reliability=ReliabilityPolicy.RELIABLE)
"""Reliable, keep last 10: high-rate measurements. Reliable rather than best effort so that any
subscriber (a default-QoS tool, the bag recorder) is compatible; on loopback it costs nothing."""
FILTER_INPUT_QOS = QoSProfile(depth=50, history=HistoryPolicy.KEEP_LAST,
                              reliability=ReliabilityPolicy.RELIABLE)
"""Reliable, keep last 50 (0.5 s at 100 Hz): the raw force samples into ``force_filter``, which
wants every one (the Butterworth state assumes uniform sampling): a filter starved for a while
catches up instead of dropping them (keeping the last 10, a bag recorded on this loaded 2-core
machine held 292 filtered samples against 331 raw ones)."""
COMMAND_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE)
"""Reliable, keep last 1: a stale command is worth nothing."""
STATE_QOS = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                       reliability=ReliabilityPolicy.RELIABLE)
CLOCK_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                       reliability=ReliabilityPolicy.BEST_EFFORT)
LATCHED_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Reliable, transient local, last 1: a state a late subscriber must still get."""

JOINT_STATES = '/joint_states'
TOOL_WRENCH = '/tool/wrench'
BODY_ODOM = '/body/odom'
CLOCK = '/clock'
DIAGNOSTICS = '/diagnostics'
CMD_VEL = '/cmd_vel'
BODY_ACCOMMODATION = '/body/accommodation'
INSERTION_PHASE = '/insertion/phase'
EMERGENCY_STOPPED = '/emergency_stopped'
"""std_msgs/Bool, latched: true from ``/emergency_stop`` (or a board heard in its stop) until
``/leg_driver/enable`` true resets the boards."""
INSERTION_STATE = '/insertion/state'
INSERTION_STATE_LABELS = ('normal_force', 'contact', 'programmed_normal_force', 'phase')
"""Layout of ``/insertion/state`` (std_msgs/Float64MultiArray): F_n (N), contact (0/1), F_p (N),
the phase's :attr:`~hexapod_compliance.control.insertion.Phase.index`."""

ENABLE_SERVICE = '/leg_driver/enable'
EMERGENCY_STOP_SERVICE = '/emergency_stop'
INSERTION_START_SERVICE = '/insertion/start'
INSERTION_ABORT_SERVICE = '/insertion/abort'


def leg_topic(leg, name):
    """Return the per-leg topic ``/<leg>/<name>``, e.g. ``/front/contact``."""
    return f'/{leg}/{name}'


CONTACT = 'contact'
STANCE = 'stance'
"""The per-leg flags (std_msgs/Bool, ``/<leg>/contact`` and ``/<leg>/stance``): sent on change
and every :data:`~hexapod_compliance.nodes.messages.STATE_REPEAT_S`."""

# The whole-robot topics, one message per cycle (names and layouts in robot_messages).
JOINT_COMMAND = robot_messages.JOINT_COMMAND
FORCE_RAW = robot_messages.FORCE_RAW
FORCE_FILTERED = robot_messages.FORCE_FILTERED
FOOT_REFERENCES = robot_messages.FOOT_REFERENCES
IMPEDANCE_STATE = robot_messages.IMPEDANCE_STATE
