# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
The gait's cycle policy: which velocity commands count, their sum and limits, and when to pause.

The body velocity is the sum of the fresh commands (each source's latest, e.g. the operator's
``/cmd_vel`` and the accommodation's, fresh for ``velocity_timeout_s``), plus the gait's nominal
forward speed once it walks; its linear part is scaled down to ``max_speed_mps`` (direction
kept), its yaw rate clipped to ``max_yaw_rate``. The operator's command goes through a
:class:`VelocitySmoother` first (``max_accel_mps2``, ``max_yaw_accel``): a command that jumps
(a key press, a burst that arrives at once after a delay on the operator's link) and one that
goes stale (dropped: towards zero) change the body's velocity at those rates, never at once.
The gait then keeps it to a stride per stance
(:attr:`~hexapod_compliance.locomotion.gait.GaitParameters.max_speed`). While a leg does not
follow (its controller's last report older than ``controller_timeout_s``) or the boards are in an
emergency stop, the gait pauses: the last plans are given again and the gait does not advance,
so that leg finds its reference where it left it. The ``gait_generator`` node and the lockstep run
both plan through :class:`GaitCycle`. Times are seconds of any one clock. No ROS here.
"""

from dataclasses import replace

from hexapod_compliance.control.accommodation import limit_speed
from hexapod_compliance.freshness import is_fresh
import numpy as np

VELOCITY_TIMEOUT_S = 0.5
"""A velocity command older than this (s) is dropped."""
CONTROLLER_TIMEOUT_S = 0.1
"""A leg whose controller reported nothing for this long (s) is not following: pause."""
MAX_SPEED_MPS = 0.1
"""Largest body speed (m/s) of the summed commands."""
MAX_YAW_RATE = 0.3
"""Largest body yaw rate (rad/s) of the summed commands."""
MAX_ACCEL_MPS2 = 0.2
"""Largest change of the operator's velocity, m/s^2: from standing to ``MAX_SPEED_MPS`` (and
back) in 0.5 s, the command timeout, so a dropped command has stopped the body within twice
``VELOCITY_TIMEOUT_S``."""
MAX_YAW_ACCEL = 0.6
"""Largest change of the operator's yaw rate, rad/s^2: ``MAX_YAW_RATE`` in 0.5 s likewise."""
VELOCITY_SOURCES = ('cmd_vel', 'accommodation')
"""The velocity commands summed: the operator's (/cmd_vel) and the accommodation's
(/body/accommodation)."""
SETTINGS = {'walking': False, 'velocity_timeout_s': VELOCITY_TIMEOUT_S,
            'max_speed_mps': MAX_SPEED_MPS, 'max_yaw_rate': MAX_YAW_RATE,
            'controller_timeout_s': CONTROLLER_TIMEOUT_S, 'max_accel_mps2': MAX_ACCEL_MPS2,
            'max_yaw_accel': MAX_YAW_ACCEL}
"""The cycle's own ``gait_generator`` parameters and their defaults."""


def body_velocity(commands, max_speed, max_yaw_rate, forward_speed=0.0):
    """
    Sum velocity commands into the body's ``(linear velocity, yaw rate)``, within the limits.

    ``commands`` are ``(vx, vy, vz, yaw rate)`` in base_link (m/s, rad/s); ``forward_speed``
    adds along x (the gait's nominal speed). ``v = limit(sum v_i + forward x, max_speed)``, its
    direction kept; the yaw rate clipped to ``[-max_yaw_rate, max_yaw_rate]``.
    """
    total = np.zeros(4)
    for command in commands:
        total += np.asarray(command, dtype=float)
    total[0] += forward_speed
    return limit_speed(total[:3], max_speed), float(np.clip(total[3], -max_yaw_rate,
                                                            max_yaw_rate))


class VelocitySmoother:
    """
    A velocity that follows its target at a bounded rate: ``(vx, vy, vz, yaw rate)``.

    Each step, ``v += limit(target - v, max_accel dt)`` on the linear part (the change's
    direction kept) and ``w += clip(target_w - w, +-max_yaw_accel dt)`` on the yaw rate, so
    ``|dv/dt| <= max_accel`` and the velocity never passes its target.
    """

    def __init__(self, max_accel=MAX_ACCEL_MPS2, max_yaw_accel=MAX_YAW_ACCEL):
        self.max_accel, self.max_yaw_accel = float(max_accel), float(max_yaw_accel)
        self.value = np.zeros(4)

    def step(self, dt, target):
        """Move towards ``target`` over ``dt`` (s); return the new velocity."""
        change = np.asarray(target, dtype=float) - self.value
        self.value = self.value + np.r_[limit_speed(change[:3], self.max_accel * dt),
                                        np.clip(change[3], -self.max_yaw_accel * dt,
                                                self.max_yaw_accel * dt)]
        return self.value

    def stop(self):
        """Stand: the body is held (a pause), so the velocity starts again from zero."""
        self.value = np.zeros(4)


class VelocityCommands:
    """Each source's latest ``(vx, vy, vz, yaw rate)`` with its time; non-finite ones refused."""

    def __init__(self, sources, timeout_s=VELOCITY_TIMEOUT_S):
        self.timeout_s = float(timeout_s)
        self.latest = {}
        self.refused = dict.fromkeys(sources, 0)

    def offer(self, source, command, now):
        """Keep ``source``'s ``command`` of time ``now``; return False (and count) if refused."""
        command = np.asarray(command, dtype=float)
        if command.shape != (4,) or not np.all(np.isfinite(command)):
            self.refused[source] += 1
            return False
        self.latest[source] = (now, command)
        return True

    def fresh(self, now):
        """Return ``{source: command}`` of the commands younger than ``timeout_s``."""
        return {source: command for source, (stamp, command) in self.latest.items()
                if is_fresh(stamp, now, self.timeout_s)}

    def shift(self, delta_s):
        """Move every command's time by ``delta_s``: the clock jumped by it."""
        self.latest = {source: (stamp + delta_s, command)
                       for source, (stamp, command) in self.latest.items()}


class GaitCycle:
    """
    A :class:`~hexapod_compliance.locomotion.gait.GaitGenerator` with its cycle policy.

    Parameters
    ----------
    gait : GaitGenerator
    settings : mapping, optional
        ``gait_generator`` parameters (a node's values, a scenario file's); the cycle takes
        those of :data:`SETTINGS` (``walking``: step with the nominal forward speed, otherwise
        stand or follow the commands; the rest: see the module docstring), defaults for the
        ones missing.

    """

    def __init__(self, gait, settings=None):
        self.gait = gait
        self.commands = VelocityCommands(VELOCITY_SOURCES)
        self.operator = VelocitySmoother()
        """The operator's command (``cmd_vel``) as the body follows it."""
        self.configure({**SETTINGS, **(settings or {})})
        self.following = {}
        """``{leg: time its controller last reported}``, for the legs heard of."""
        self.emergency_stopped = False
        self.pause = None
        """Why the gait pauses now, or None."""
        self.last_pause = ''
        self.paused_cycles = 0
        self.plans = None
        """The last ``{leg: LegPlan}``, given again while paused."""

    def configure(self, settings):
        """Take the cycle's parameters of ``settings`` (a parameter mapping; others ignored)."""
        values = {name: settings[name] for name in SETTINGS if name in settings}
        if 'walking' in values:
            self.walking = bool(values['walking'])
        if 'velocity_timeout_s' in values:
            self.commands.timeout_s = float(values['velocity_timeout_s'])
        for name in ('max_speed_mps', 'max_yaw_rate', 'controller_timeout_s'):
            if name in values:
                setattr(self, name, float(values[name]))
        if 'max_accel_mps2' in values:
            self.operator.max_accel = float(values['max_accel_mps2'])
        if 'max_yaw_accel' in values:
            self.operator.max_yaw_accel = float(values['max_yaw_accel'])

    def followed(self, leg, now):
        """Note that ``leg``'s controller reported at ``now``."""
        self.following[leg] = now

    def shift(self, delta_s):
        """Move every kept time by ``delta_s``: the clock jumped by it."""
        self.commands.shift(delta_s)
        self.following = {leg: seen + delta_s for leg, seen in self.following.items()}

    def follow_operator(self, now, dt):
        """Step the operator's smoothed command towards its fresh ``cmd_vel`` (else zero)."""
        return self.operator.step(dt, self.commands.fresh(now).get('cmd_vel', np.zeros(4)))

    def body_velocity(self, now):
        """
        Return the commanded ``(linear velocity, yaw rate)`` at ``now`` (module docstring).

        The operator's part is the smoothed one, as of the last :meth:`follow_operator`.
        """
        forward = self.gait.parameters.nominal_speed if self.walking and self.gait.started \
            else 0.0
        commands = [command for source, command in self.commands.fresh(now).items()
                    if source != 'cmd_vel']
        return body_velocity([self.operator.value, *commands], self.max_speed_mps,
                             self.max_yaw_rate, forward)

    def pause_reason(self, now):
        """
        Return why the gait must pause at ``now``, or None.

        A leg whose controller stopped following (heard, then silent: a held leg, a controller
        gone) or an emergency stop: walking on would leave that leg behind, and it would catch
        up with a jump when it follows again.
        """
        if self.emergency_stopped:
            return 'emergency stop'
        lagging = [leg for leg, seen in sorted(self.following.items())
                   if not is_fresh(seen, now, self.controller_timeout_s)]
        return (f'{", ".join(lagging)} not following (impedance state over '
                f'{self.controller_timeout_s:g} s old)') if lagging else None

    def step(self, now, dt, inputs):
        """
        Plan one cycle at ``now`` over ``dt`` (s); return ``{leg: LegPlan}``, or None.

        ``inputs`` is a :class:`~hexapod_compliance.locomotion.gait.GaitInputs` of the sensed
        state; its velocity, yaw rate and walking are set here from the commands. Paused, the
        last plans come back (None before the first).
        """
        self.pause = self.pause_reason(now)
        if self.pause is not None:
            self.paused_cycles += 1
            self.last_pause = self.pause
            self.operator.stop()
            return self.plans
        self.follow_operator(now, dt)
        linear, yaw_rate = self.body_velocity(now)
        walking = self.walking or bool(np.any(linear) or yaw_rate)
        self.plans = self.gait.update(dt, replace(inputs, velocity=linear, yaw_rate=yaw_rate,
                                                  walking=walking))
        return self.plans
