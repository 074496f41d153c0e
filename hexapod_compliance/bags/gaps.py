# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Gaps in a recording: a topic that arrived steadily, then fell silent (a link down, a sender gone).

A gap of a topic is an interval between two of its arrivals longer than ``gap_s``, on a topic
that arrives steadily: its typical interval (the median of its last :data:`INTERVALS_KEPT`, once
:data:`INTERVALS_NEEDED` are known) is at most ``gap_s /`` :data:`TYPICAL_FACTOR`. A latched or
on-change topic with long quiet spells of its own is not taken for a broken link. Times are
monotonic seconds (wall time: a link fails in wall time, whatever clock the bag is stamped with).
No ROS here.
"""

from collections import deque
from statistics import median
from typing import NamedTuple

TYPICAL_FACTOR = 4.0
INTERVALS_KEPT = 16
INTERVALS_NEEDED = 4


class Gap(NamedTuple):
    """A topic's silence: its last arrival before it and the one that ended it."""

    topic: str
    start: float
    """Monotonic s of the last arrival before the gap."""
    end: float
    """Monotonic s of the arrival that ended it (or of the moment it was looked at)."""
    start_stamp_ns: int
    """The bag's time of the last arrival before the gap."""

    @property
    def length_s(self):
        """Return how long nothing arrived, s."""
        return self.end - self.start


class GapWatch:
    """The gaps of every topic (module docstring); ``gap_s`` the least silence counted (s)."""

    def __init__(self, gap_s):
        self.gap_s = float(gap_s)
        self.last = {}                  # topic -> (monotonic s, bag ns) of its last arrival
        self.intervals = {}             # topic -> its last intervals, s
        self.found = []
        """Every gap ended so far, in the order they ended."""

    def _is_gap(self, topic, silence_s):
        intervals = self.intervals[topic]
        return silence_s > self.gap_s and len(intervals) >= INTERVALS_NEEDED and \
            TYPICAL_FACTOR * median(intervals) <= self.gap_s

    def arrived(self, topic, now, stamp_ns):
        """Note ``topic`` arriving at ``now`` (bag time ``stamp_ns``); return the gap it ends."""
        previous = self.last.get(topic)
        self.last[topic] = (now, int(stamp_ns))
        if previous is None:
            self.intervals[topic] = deque(maxlen=INTERVALS_KEPT)
            return None
        silence_s = now - previous[0]
        gap = Gap(topic, previous[0], now, previous[1]) if self._is_gap(topic, silence_s) \
            else None
        if gap is None:
            self.intervals[topic].append(silence_s)
        else:
            self.found.append(gap)
        return gap

    def open_gaps(self, now):
        """Return the gaps going on at ``now`` (their ``end`` is ``now``), by topic."""
        return [Gap(topic, seen, now, stamp) for topic, (seen, stamp) in sorted(self.last.items())
                if self._is_gap(topic, now - seen)]
