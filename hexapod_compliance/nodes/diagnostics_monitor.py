# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
``diagnostics_monitor``: reports the nodes whose ``/diagnostics`` stopped, as STALE.

Every node of the package reports on ``/diagnostics`` every 0.25 s of wall time, its statuses
named ``<node>: <item>``. A node killed outright says nothing, and a node whose output nobody
consumes (the bag recorder) is missed by nobody: this node hears every report and, once a node
was heard, publishes ``diagnostics_monitor: <node>`` on ``/diagnostics`` with level STALE (3)
when it has been silent for more than ``stale_after_s``, OK while it reports (what a
diagnostic aggregator's stale items show). The silences are checked every
:data:`CHECK_PERIOD_S`, and a node that has just gone silent is reported at once, not at the
next periodic report: so a node killed shows within ``stale_after_s`` and a check of its last
report. Wall (steady) time throughout, as the reports.
"""

import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from hexapod_compliance import names
from hexapod_compliance.freshness import SilenceWatch
from hexapod_compliance.nodes import topics
from hexapod_compliance.nodes.messages import diagnostic_status, diagnostics_timer
from hexapod_compliance.nodes.parameters import declare, ParameterLog, ParameterSpec
from hexapod_compliance.nodes.runner import run
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

CHECK_PERIOD_S = 0.1
"""How often the silences are checked (s, wall): a node gone is reported within this of it."""
STALE = DiagnosticStatus.STALE[0]
"""The STALE level (3) as the int ``messages.diagnostic_status`` takes."""
TUNABLE = [
    ParameterSpec('stale_after_s', 0.75, 'A node heard on /diagnostics and silent for longer '
                  'than this (three reports missed) is reported STALE, s', 0.3, 60.0),
]


def reporter(status_name):
    """Return the node a status comes from: the part of ``<node>: <item>`` before ``: ``."""
    return status_name.split(': ', 1)[0]


class DiagnosticsMonitorNode(Node):
    """The ``diagnostics_monitor`` node (see module docstring)."""

    NAME = 'diagnostics_monitor'
    PARAMETERS = TUNABLE
    """What ``--help`` and docs/nodes.md list."""

    def __init__(self, **kwargs):
        super().__init__(self.NAME, **kwargs)
        self.values = declare(self, TUNABLE)
        self.watch = SilenceWatch(self.values['stale_after_s'])
        self.stale = set()
        self.parameter_log = ParameterLog(self, TUNABLE, apply=self._apply)
        self.create_subscription(DiagnosticArray, names.DIAGNOSTICS, self._on_diagnostics,
                                 topics.STATE_QOS)
        self.diagnostics_publisher = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS,
                                                           topics.STATE_QOS)
        diagnostics_timer(self, self._publish_diagnostics)
        self.create_timer(CHECK_PERIOD_S, self._check_silences,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _apply(self, changes):
        self.values.update(changes)
        self.watch.after_s = self.values['stale_after_s']

    def _on_diagnostics(self, array):
        now = time.monotonic()
        for name in {reporter(status.name) for status in array.status}:
            if name != self.NAME:
                self.watch.heard(name, now)

    def _check_silences(self):
        """Report at once when a node has gone silent since the last report."""
        if set(self.watch.silent(time.monotonic())) - self.stale:
            self._publish_diagnostics()

    def _publish_diagnostics(self):
        now = time.monotonic()
        silent = set(self.watch.silent(now))
        for name in sorted(silent - self.stale):
            self.get_logger().error(f'{name} stopped reporting on /diagnostics (down?)')
        for name in sorted(self.stale - silent):
            self.get_logger().info(f'{name} reports again')
        self.stale = silent
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        for name, seconds in self.watch.silences(now).items():
            level, message = (STALE, f'no report for {seconds:.1f} s: down?') \
                if name in silent else (0, 'reporting')
            array.status.append(diagnostic_status(
                level, f'{self.NAME}: {name}', message, name,
                {'last_report_s': f'{seconds:.3f}'}))
        array.status.append(self.parameter_log.status())
        self.diagnostics_publisher.publish(array)


def main(args=None):
    """Run the ``diagnostics_monitor`` node."""
    run(DiagnosticsMonitorNode, args)


if __name__ == '__main__':
    main()
