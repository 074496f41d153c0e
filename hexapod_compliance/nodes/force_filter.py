# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
``force_filter``: ``/feet/force/raw`` -> ``/feet/force/filtered`` and ``/<leg>/contact``.

Each leg's samples go through :class:`~hexapod_compliance.sensing.foot_force.FootForceFilter`
(guard, Butterworth low-pass, contact detector with hysteresis). A raw message gives one
filtered message, with its header, holding the same legs (those this node serves). NaN/inf
or out-of-range samples are dropped and counted in ``/diagnostics``; jumps above
``jump_threshold_n`` (spikes) and a frozen sensor (the same reading for ``frozen_after_s``)
are reported there as WARN, a sensor silent for ``silent_after_s`` (no raw sample at all) as
ERROR. Filter order and cutoff can change while
running.
"""

from diagnostic_msgs.msg import DiagnosticArray
from hexapod_compliance import names
from hexapod_compliance.freshness import is_fresh
from hexapod_compliance.locomotion.body import geometry_for
from hexapod_compliance.nodes import topics
from hexapod_compliance.nodes.messages import (
    ChangeOrRepeat, diagnostic_status, diagnostics_timer, feet_wrench_message, NewCounts,
    node_seconds, on_clock_jumping_back, stamp_seconds, WholeRobotReader)
from hexapod_compliance.nodes.parameters import (
    declare, declare_legs, LEGS_HELP, ParameterLog, ParameterSpec)
from hexapod_compliance.nodes.rejoin import REJOIN_AFTER, RejoinWatch
from hexapod_compliance.nodes.runner import run
from hexapod_compliance.robot_messages import feet_wrenches
from hexapod_compliance.sensing.foot_force import FootForceSettings
from rclpy.node import Node
from sensor_msgs.msg import MultiDOFJointState
from std_msgs.msg import Bool

STRUCTURAL = [
    ParameterSpec('robot', 'rig', 'Robot whose legs are filtered', choices=('rig', 'hexapod'),
                  read_only=True),
    ParameterSpec.of(FootForceSettings, 'force_limit_n', 'Largest force the sensor reports; '
                     'beyond it a sample is refused, N', read_only=True),
]
TUNABLE = [
    ParameterSpec.of(FootForceSettings, 'sample_rate_hz', 'Rate of the raw force samples, Hz'),
    ParameterSpec.of(FootForceSettings, 'cutoff_hz', 'Butterworth cutoff frequency, Hz (below '
                     'half the sample rate)'),
    ParameterSpec.of(FootForceSettings, 'order', 'Butterworth order'),
    ParameterSpec.of(FootForceSettings, 'contact_threshold_n', 'Filtered normal force above '
                     'which the foot is in contact, N'),
    ParameterSpec.of(FootForceSettings, 'contact_hysteresis_n', 'Contact is released below '
                     'threshold minus this, N'),
    ParameterSpec.of(FootForceSettings, 'jump_threshold_n', 'A raw sample that moved more than '
                     'this since the one before is reported as a jump (a spike), N'),
    ParameterSpec.of(FootForceSettings, 'frozen_after_s', 'The very same non-zero raw sample for '
                     'this long is reported as a frozen sensor, s (0: off)'),
    ParameterSpec('max_sample_gap_s', 0.08, 'Raw samples further apart than this (by their '
                  'stamps) are reported as a dropout, s', 0.001, 60.0),
    ParameterSpec('silent_after_s', 0.5, 'No raw sample for this long (node time) is reported '
                  'as a silent sensor (its driver gone, or its topic not connected), s',
                  0.01, 60.0),
]


class ForceFilterNode(Node):
    """The ``force_filter`` node (see module docstring)."""

    NAME = 'force_filter'
    PARAMETERS = STRUCTURAL + [LEGS_HELP] + TUNABLE + [REJOIN_AFTER]
    """What ``--help`` and docs/nodes.md list."""

    def __init__(self, **kwargs):
        super().__init__(self.NAME, **kwargs)
        settings = declare(self, STRUCTURAL)
        self.values = declare(self, TUNABLE)
        self.legs = declare_legs(self, geometry_for(settings['robot']))
        chain_settings = FootForceSettings.from_mapping({**settings, **self.values})
        self.filters = {leg: chain_settings.chain() for leg in self.legs}
        self.reported_jumps = {leg: NewCounts() for leg in self.legs}
        self.last_stamp = dict.fromkeys(self.legs)
        self.last_arrival = dict.fromkeys(self.legs)    # node time of the last raw sample
        self.longest_gap = dict.fromkeys(self.legs, 0.0)       # since the last report
        self.rejoin = RejoinWatch(self)
        self.parameter_log = ParameterLog(self, TUNABLE, self._check, self._apply)
        self.whole_robot = WholeRobotReader(self, self.legs)
        self.filtered_publisher = self.create_publisher(
            MultiDOFJointState, names.FORCE_FILTERED, topics.SENSOR_QOS)
        self.contact_publishers = {
            leg: self.create_publisher(Bool, names.leg_topic(leg, names.CONTACT),
                                       topics.SENSOR_QOS) for leg in self.legs}
        self.contact_due = {leg: ChangeOrRepeat() for leg in self.legs}
        self.rejoin.subscribe(MultiDOFJointState, names.FORCE_RAW, self._on_raw,
                              topics.FILTER_INPUT_QOS)
        self.diagnostics_publisher = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS,
                                                           topics.STATE_QOS)
        diagnostics_timer(self, self._publish_diagnostics)
        self.jump_handle = on_clock_jumping_back(self, self._shift_arrivals)

    @staticmethod
    def check_values(values, robot):
        """Raise ValueError when the tunable ``values`` make no valid filter chain."""
        FootForceSettings.from_mapping(values).validated()

    def _check(self, changes):
        self.check_values({**self.values, **changes}, None)

    def _apply(self, changes):
        merged = {**self.values, **changes}
        chain_settings = FootForceSettings.from_mapping(merged)
        for chain in self.filters.values():
            chain.configure(chain_settings)
        self.values = merged

    def _shift_arrivals(self, delta_s):
        self.last_arrival = {leg: None if seen is None else seen + delta_s
                             for leg, seen in self.last_arrival.items()}

    def _on_raw(self, message):
        """Filter each served leg of a raw message; publish the filtered wrenches together."""
        samples = self.whole_robot.read(feet_wrenches, message)
        now, stamp = node_seconds(self), stamp_seconds(message.header.stamp)
        filtered_legs, dropout_ended = {}, False
        for leg in samples:
            self.last_arrival[leg] = now
            gap = 0.0 if self.last_stamp[leg] is None else stamp - self.last_stamp[leg]
            self.longest_gap[leg] = max(self.longest_gap[leg], gap)
            self.last_stamp[leg] = stamp
            dropout_ended |= gap > self.values['max_sample_gap_s']
            filtered, in_contact, accepted = self.filters[leg].step(samples[leg])
            if not accepted and self.filters[leg].filtered is None:
                continue                            # nothing good seen yet: nothing to hold
            filtered_legs[leg] = (filtered[:3], filtered[3:])
            if self.contact_due[leg].due(bool(in_contact), stamp):
                self.contact_publishers[leg].publish(Bool(data=bool(in_contact)))
        if filtered_legs:
            self.filtered_publisher.publish(
                feet_wrench_message(message.header.stamp, filtered_legs))
        if dropout_ended:                             # reported now, not in up to 0.25 s
            self._publish_diagnostics()

    def _leg_problems(self, leg, now, gap, jumps):
        """
        Return ``(level, message)`` of a leg's sensor: every problem since the last report.

        All of them, not the first: a spike latched for this report must not hide behind a
        sample gap in the same quarter second (it would never be reported).
        """
        guard = self.filters[leg].guard
        arrival = self.last_arrival[leg]
        if arrival is None:
            return 1, 'no raw samples yet'
        if not is_fresh(arrival, now, self.values['silent_after_s']):
            return 2, f'no raw samples for {now - arrival:.2f} s'
        problems = []
        if guard.consecutive_rejections:
            problems.append((2 if guard.consecutive_rejections > 10 else 1,
                             f'{guard.consecutive_rejections} bad samples in a row (last good '
                             'value held)'))
        if guard.frozen:
            problems.append((1, f'sensor frozen: the same reading {guard.repeats + 1} times'))
        if gap > self.values['max_sample_gap_s']:
            problems.append((1, f'samples missing: a gap of {gap:.3f} s'))
        if jumps:
            problems.append((1, f'{jumps} jumps above {guard.jump_threshold:g} N (spikes?)'))
        if not problems:
            return 0, 'ok'
        return max(level for level, _ in problems), '; '.join(text for _, text in problems)

    def _publish_diagnostics(self):
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        now = node_seconds(self)
        for leg in self.legs:
            guard = self.filters[leg].guard
            jumps = self.reported_jumps[leg].since_last({'jumps': guard.jumps}).get('jumps', 0)
            gap, self.longest_gap[leg] = self.longest_gap[leg], 0.0
            level, message = self._leg_problems(leg, now, gap, jumps)
            array.status.append(diagnostic_status(
                level, f'force_filter: {leg}', message, leg, {
                    'rejected_nonfinite': guard.rejected_nonfinite,
                    'rejected_out_of_range': guard.rejected_out_of_range,
                    'jumps': guard.jumps, 'frozen': guard.frozen,
                    'longest_gap_s': f'{gap:.3f}',
                    'in_contact': self.filters[leg].contact.in_contact}))
        if self.whole_robot.status() is not None:
            array.status.append(self.whole_robot.status())
        array.status.append(self.parameter_log.status())
        array.status.append(self.rejoin.status())
        self.diagnostics_publisher.publish(array)


def main(args=None):
    """Run the ``force_filter`` node."""
    run(ForceFilterNode, args)


if __name__ == '__main__':
    main()
