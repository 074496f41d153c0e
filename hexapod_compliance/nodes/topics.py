# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""The QoS of the package's topics (their names: :mod:`hexapod_compliance.names`)."""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

SENSOR_QOS = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                        reliability=ReliabilityPolicy.RELIABLE)
"""Reliable, keep last 10: high-rate measurements. Reliable rather than best effort so that any
subscriber (a default-QoS tool, the bag recorder) is compatible; on loopback it costs nothing."""
FILTER_INPUT_QOS = QoSProfile(depth=50, history=HistoryPolicy.KEEP_LAST,
                              reliability=ReliabilityPolicy.RELIABLE)
"""Reliable, keep last 50 (0.5 s at 100 Hz): the raw force samples into ``force_filter``, which
wants every one (the Butterworth state assumes uniform sampling): a filter starved for a while
catches up instead of dropping them (keeping the last 10 dropped about one in eight on a loaded
2-core machine)."""
COMMAND_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE)
"""Reliable, keep last 1: a stale command is worth nothing."""
HEARTBEAT_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                           reliability=ReliabilityPolicy.BEST_EFFORT)
"""Best effort, keep last 1: the operator's heartbeat. A lost beat is replaced by the next; a
repair delivered late (a throttled link) would make a silent operator look present."""
STATE_QOS = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                       reliability=ReliabilityPolicy.RELIABLE)
CLOCK_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                       reliability=ReliabilityPolicy.BEST_EFFORT)
LATCHED_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Reliable, transient local, last 1: a state a late subscriber must still get."""
