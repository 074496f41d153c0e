# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Tell which of a node's inputs fell silent while their publishers stayed in the graph. No ROS.

Fast DDS 2.14 (Jazzy's default middleware) can leave a subscriber deaf to a publisher that is
alive and matched when a third process is SIGKILLed mid-transfer over its shared-memory
transport (eProsima/Fast-DDS#5469, #5053): the publisher writes on, the subscriber hears
nothing, for as long as both live. A fresh DDS participant on the subscriber's side is heard
again (:mod:`hexapod_compliance.nodes.rejoin`). What tells the failure from a publisher that
went quiet on purpose: the input was silent for ``after_s`` of wall time, the node's clock ran
on meanwhile (a paused simulation or bag stops both, and is no failure), and a publisher of it
is still in the graph (a killed one stays there for the DDS lease, ~20 s, so ``after_s`` is at
least that long by default).
"""


class SilentInputs:
    """
    The inputs of one node and when each was last heard (wall and node time).

    ``silent(wall, node_time, publishers)`` returns the inputs for which, at once:
    ``wall - heard_wall >= after_s``, ``node_time > heard_node_time`` and
    ``publishers(topic) > 0``. An input never heard counts from when it was watched.
    ``after_s = 0`` (or NaN) turns the check off.
    """

    def __init__(self, after_s):
        self.after_s = float(after_s)
        self.heard_at = {}              # topic: (wall time, node time) of the last message

    def watch(self, topic, wall, node_time):
        """Start watching ``topic`` as if heard now."""
        self.heard_at[topic] = (wall, node_time)

    def heard(self, topic, wall, node_time):
        """Note a message on ``topic``."""
        self.heard_at[topic] = (wall, node_time)

    def silent(self, wall, node_time, publishers):
        """Return ``[(topic, seconds silent)]`` of the silent inputs (see the class)."""
        if not self.after_s > 0.0:
            return []
        return [(topic, wall - heard_wall) for topic, (heard_wall, heard_node)
                in self.heard_at.items()
                if wall - heard_wall >= self.after_s and node_time > heard_node and
                publishers(topic) > 0]
