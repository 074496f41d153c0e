# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
A node that hears nothing from a publisher still in the graph rejoins it on a new participant.

A node makes its steady inputs (sensor streams, the states it follows) with
:meth:`RejoinWatch.subscribe`. Once a second of wall time the watch asks
:class:`~hexapod_compliance.freshness.SilentInputs` which of them were silent for
``rejoin_after_s`` while their publishers stayed in the graph and the node's clock ran on (a
deaf DDS link: see that class); one such input sets :attr:`RejoinWatch.requested`, and
:func:`~hexapod_compliance.nodes.runner.spin_until_stopped` then rebuilds the process's nodes
on a new rclpy context, their parameters as they were. Its DDS participant is made while the
old one still holds its participant id, so it takes another, and with it new shared-memory
ports that no publisher holds a broken state of. The rejoins show in ``<node>: graph links``,
at WARN until each input has been heard again with a message stamped after the rejoin: a
reliable writer may hand a new reader samples from its history, which prove no live link.
"""

import time

from hexapod_compliance.freshness import SilentInputs
from hexapod_compliance.nodes.messages import diagnostic_status, node_seconds, stamp_seconds
from hexapod_compliance.nodes.parameters import declare, ParameterSpec
from rclpy.clock import Clock, ClockType

REJOIN_AFTER = ParameterSpec(
    'rejoin_after_s', 25.0, 'An input silent this long (wall time), while its publisher stays '
    'in the graph and the clock runs on, makes the node rejoin the graph on a new DDS '
    'participant, s (0: never; keep it above the DDS lease, 20 s, in which a killed publisher '
    'stays in the graph)', 0.0, 3600.0)
CHECK_PERIOD_S = 1.0
REJOINS = {}
"""This process's rejoins: node name: the reason of each, oldest first."""


class RejoinWatch:
    """The steady inputs of ``node``, watched for a deaf link (see the module docstring)."""

    def __init__(self, node):
        self.node = node
        self.inputs = SilentInputs(declare(node, [REJOIN_AFTER])['rejoin_after_s'])
        self.requested = None
        self.not_heard_since_rejoin = set()
        self.rejoined_at = node_seconds(node)
        """The node's time when it was made (0 until a simulated clock has been heard)."""
        node.add_post_set_parameters_callback(self._after_set)
        node.create_timer(CHECK_PERIOD_S, self._check_silent_inputs,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def subscribe(self, message_type, topic, callback, qos):
        """Create a subscription of a steady input: ``node.create_subscription``, watched."""
        name = self.node.resolve_topic_name(topic)
        self.inputs.heard(name, time.monotonic(), node_seconds(self.node))
        if REJOINS.get(self.node.get_name()):
            self.not_heard_since_rejoin.add(name)

        def heard(message):
            self.inputs.heard(name, time.monotonic(), node_seconds(self.node))
            if not self._from_before_rejoin(message):
                self.not_heard_since_rejoin.discard(name)
            callback(message)
        return self.node.create_subscription(message_type, topic, heard, qos)

    def _from_before_rejoin(self, message):
        """Whether ``message`` is stamped before this node was made (history, not news)."""
        header = getattr(message, 'header', None)
        return header is not None and stamp_seconds(header.stamp) < self.rejoined_at

    def _after_set(self, parameters):
        for parameter in parameters:
            if parameter.name == REJOIN_AFTER.name:
                self.inputs.after_s = parameter.value

    def _check_silent_inputs(self):
        if self.requested is not None:
            return
        silent = self.inputs.silent(time.monotonic(), node_seconds(self.node),
                                    self.node.count_publishers)
        if silent:
            topic, seconds = max(silent, key=lambda entry: entry[1])
            publishers = self.node.count_publishers(topic)
            self.requested = (f'nothing on {topic} for {seconds:.0f} s from the {publishers} '
                              f'publisher{"s" if publishers > 1 else ""} in the graph')
            self.node.get_logger().warning(f'rejoining the graph: {self.requested}')

    def status(self):
        """Return ``<node>: graph links``: OK, or WARN after a rejoin until each input is heard."""
        name = self.node.get_name()
        reasons = REJOINS.get(name, [])
        level, message = 0, 'ok'
        if reasons:
            message = (f'rejoined the graph {len(reasons)} time{"s" if len(reasons) > 1 else ""}'
                       f', the last for {reasons[-1]}')
            if self.not_heard_since_rejoin:
                level = 1
                message += f'; not heard since: {", ".join(sorted(self.not_heard_since_rejoin))}'
        return diagnostic_status(level, f'{name}: graph links', message, name,
                                 {'rejoins': len(reasons), 'rejoin_after_s': self.inputs.after_s})
