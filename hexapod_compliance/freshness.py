# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Freshness of inputs, for the nodes and the lockstep run alike: a value's age, silent sources.

Times are seconds of any one clock (the node's, or monotonic wall time where a watch says so).
No ROS here.
"""

OPERATOR_TIMEOUT_S = 1.0
"""The operator is gone once its heartbeat (``/operator/heartbeat``, 5 Hz from
``insertion_teleop``), heard before, is older than this (s): five beats missed."""


def is_fresh(stamp, now, timeout_s):
    """
    Tell whether a value of time ``stamp`` may be used at ``now``: ``0 <= now - stamp <= timeout``.

    A value from the future (the clock jumped back, e.g. a replayed bag looping) is not fresh.
    It would be again once the clock catches up with it: so the nodes also move the times they
    keep by each jump back (``nodes.messages.on_clock_jumping_back``).
    """
    return stamp is not None and 0.0 <= now - stamp <= timeout_s


class SilenceWatch:
    """
    Which sources stopped reporting: heard at least once, then silent for over ``after_s``.

    A source that falls silent (a process killed outright) says nothing about it itself; what
    consumes its output may not exist (a recorder). Times are any monotonic seconds.
    """

    def __init__(self, after_s):
        self.after_s = after_s
        self.last_heard = {}

    def heard(self, source, now):
        """Note a report from ``source`` at ``now``."""
        self.last_heard[source] = now

    def silences(self, now):
        """Return ``{source: seconds since its last report}`` for every source heard of."""
        return {source: now - heard for source, heard in sorted(self.last_heard.items())}

    def silent(self, now):
        """Return the sources silent for longer than ``after_s`` at ``now``, sorted."""
        return [source for source, heard in sorted(self.last_heard.items())
                if not is_fresh(heard, now, self.after_s)]

    def silent_for(self, source, now):
        """Return how long ``source`` has been silent at ``now`` if over ``after_s``, else None."""
        heard = self.last_heard.get(source)
        return None if heard is None or is_fresh(heard, now, self.after_s) else now - heard

    def shift(self, delta_s):
        """Move every time heard by ``delta_s``: the clock jumped by it."""
        self.last_heard = {source: heard + delta_s for source, heard in self.last_heard.items()}


class SilentInputs:
    """
    A node's inputs silent while their publishers stayed in the graph: a deaf DDS link.

    Fast DDS 2.14 (Jazzy's default middleware) can leave a subscriber deaf to a publisher that
    is alive and matched when a third process is SIGKILLed over its shared-memory transport
    (eProsima/Fast-DDS#5469, #5053): the publisher writes on and the subscriber hears nothing,
    for as long as both live. :meth:`silent` returns the inputs for which, at once, the
    :class:`SilenceWatch` of wall time finds them silent for over ``after_s``, the node's clock
    ran on since (a paused simulation or bag stops both, and is no failure) and
    ``publishers(topic) > 0`` (a killed publisher stays in the graph for the DDS lease, ~20 s:
    ``after_s`` is best longer). An input never heard counts from when it was watched;
    ``after_s = 0`` (or NaN) turns the check off. Seconds: monotonic wall time, and the node's
    clock (after a jump back it counts as standing still until it is past the last message).
    """

    def __init__(self, after_s):
        self.wall = SilenceWatch(after_s)
        self.node_time_heard = {}

    @property
    def after_s(self):
        return self.wall.after_s

    @after_s.setter
    def after_s(self, seconds):
        self.wall.after_s = float(seconds)

    def heard(self, topic, wall, node_time):
        """Note a message on ``topic`` (also: start watching it as if heard now)."""
        self.wall.heard(topic, wall)
        self.node_time_heard[topic] = node_time

    def silent(self, wall, node_time, publishers):
        """Return ``[(topic, seconds silent)]`` of the silent inputs (see the class)."""
        if not self.after_s > 0.0:
            return []
        silences = self.wall.silences(wall)
        return [(topic, silences[topic]) for topic in self.wall.silent(wall)
                if node_time > self.node_time_heard[topic] and publishers(topic) > 0]
