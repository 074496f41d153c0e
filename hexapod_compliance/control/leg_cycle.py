# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
One leg's control cycle with its rule for stale inputs: track when every input is fresh, else hold.

The inputs are the leg's joint positions and filtered foot wrench (fresh for
``sensor_timeout_s``), its reference and desired force (fresh for ``reference_timeout_s``),
contact and stance, each kept with the time it came (s, any one clock). A cycle with a stale
input holds: the last command is sent again, never extrapolated, and the leg says why. The
``impedance_controller`` node and the lockstep run both step a leg through this class.
No ROS here.
"""

from hexapod_compliance.freshness import is_fresh

SENSOR_TIMEOUT_S = 0.1
"""Joint states or a foot force older than this (s): hold."""
REFERENCE_TIMEOUT_S = 0.5
"""A reference older than this (s): hold (the gait's references come at its rate)."""
OK, WARN, ERROR = 0, 1, 2
"""Levels of :attr:`LegCycle.status`, as ``diagnostic_msgs/DiagnosticStatus``'s."""


class LegCycle:
    """
    One leg's inputs and its :class:`~hexapod_compliance.control.leg_controller.LegController`.

    :meth:`store` keeps an input with its arrival time; :meth:`step` runs the control step on
    fresh inputs or holds. :attr:`status` is ``(level, message)`` of the last cycle;
    :attr:`last_command` ``(tag, joint positions)``, the tag being what came with the wrench
    the command answers (the node: its message stamp, to measure latency). ``settings`` is an
    ``impedance_controller`` parameter mapping: its timeouts are taken, defaults for missing ones.
    """

    def __init__(self, controller, settings=None):
        self.controller = controller
        self.sensor_timeout_s, self.reference_timeout_s = SENSOR_TIMEOUT_S, REFERENCE_TIMEOUT_S
        self.configure(settings or {})
        self.values = {'contact': False, 'stance': True, 'desired_force': 0.0}
        self.times = {}
        self.wrench_tag = None
        self.last_command = None
        self.status = (OK, 'waiting for inputs')
        self.held_cycles = 0
        self.unreachable_targets = 0
        self.hold_since_report = None

    def configure(self, settings):
        """Take ``sensor_timeout_s`` and ``reference_timeout_s`` of a parameter mapping."""
        self.sensor_timeout_s = float(settings.get('sensor_timeout_s', self.sensor_timeout_s))
        self.reference_timeout_s = float(settings.get('reference_timeout_s',
                                                      self.reference_timeout_s))

    def store(self, name, value, now, sent=None):
        """
        Keep input ``name`` that came at ``now``; its age counts from ``sent`` if earlier.

        Inputs: ``joints``, ``wrench``, ``contact``, ``stance``, ``reference``,
        ``desired_force``.
        """
        self.values[name] = value
        self.times[name] = now if sent is None else min(now, sent)

    def shift(self, delta_s):
        """Move every arrival time by ``delta_s``: the clock jumped by it."""
        self.times = {name: seen + delta_s for name, seen in self.times.items()}

    def stale(self, now):
        """Return why the inputs cannot be used at ``now``, or None."""
        seen = self.times
        if 'joints' not in seen:
            return 'no joint states yet'
        if not is_fresh(seen['joints'], now, self.sensor_timeout_s):
            return f'joint states {now - seen["joints"]:.3f} s old'
        if 'wrench' not in seen or not is_fresh(seen['wrench'], now, self.sensor_timeout_s):
            return 'no recent filtered force'
        if 'reference' not in seen or not is_fresh(seen['reference'], now,
                                                   self.reference_timeout_s):
            return 'no recent foot reference'
        return None

    def step(self, now, dt):
        """
        Run one cycle at ``now`` over ``dt`` (s); return ``(state, began_holding)``.

        ``state`` is the estimator's ``(k_e_hat, x_e_hat, xi, x_r, f_error)`` when the leg
        tracked, None when it held (stale inputs, or a step that raised: its reason is the
        status). ``began_holding`` tells a hold that began with this cycle.
        """
        reason = self.stale(now)
        if reason is None:
            state, reason = self._track(dt)
            if state is not None:
                return state, False
        began = not self.status[1].startswith('holding')
        self.status = (WARN if self.last_command is None else ERROR, f'holding: {reason}')
        self.held_cycles += 1
        self.hold_since_report = self.hold_since_report or self.status
        return None, began

    def _track(self, dt):
        """Run the control step; return ``(state, None)``, or ``(None, why it failed)``."""
        values = self.values
        try:
            command = self.controller.update(
                dt, values['joints'], values['wrench'], values['contact'], values['stance'],
                values['reference'], values['desired_force'])
        except ValueError as error:
            return None, str(error)
        if not command.reachable:
            self.unreachable_targets += 1
        self.status = (OK, 'tracking') if command.reachable else (
            WARN, f'foot target out of reach by {command.position_error:.4f} m')
        self.last_command = (self.wrench_tag, command.joints)
        return self.controller.tracking.state(), None

    def take_report(self):
        """Return the status to report: a hold since the last report first (a short dropout)."""
        report = self.hold_since_report or self.status
        self.hold_since_report = None
        return report
