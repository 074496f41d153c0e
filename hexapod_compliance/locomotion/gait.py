# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Gait generation: stance and swing of each leg, foot references and the desired foot forces.

Each leg has a phase ``phi`` in [0, 1) that advances by ``dt / cycle`` (so changing the cycle
time never makes it jump); a leg lifts off when its phase reaches ``duty_factor`` and is in
stance again from touchdown, which contact decides (early, on time, or after searching). In
stance the foot reference moves as the support-leg law (hexapod paper eq. 2) dictates, ``dr/dt +
omega x r = -V`` in ``base_link``. A swing runs from the lift-off point to a landing point half
a stride ahead of the neutral stance (``V duty cycle / 2``) along a raised cosine with
``clearance``; the swing ends at contact once past its top, or, when the ground is lower, the
foot keeps searching downward (up to ``search_depth``) until it finds contact; a force in the
transfer direction above ``obstacle_force`` stops the foot's forward motion and lifts it.

Desired forces: the body's weight plus a body-height term, ``F = W + k_h (h_ref - h) - d_h h'``,
shared among the stance legs by their load weights; a leg's weight ramps up over
``load_ramp`` after touchdown and down over the last ``load_ramp`` of its stance, so the load
moves smoothly from leg to leg.
"""

from dataclasses import dataclass, replace
import math

import numpy as np

PHASE_OFFSETS = {
    'rig': {'front': 0.0, 'rear': 0.5},
    'tripod': {'lf': 0.0, 'rm': 0.0, 'lr': 0.0, 'rf': 0.5, 'lm': 0.5, 'rr': 0.5},
    'wave': {'lr': 0.0, 'lm': 1 / 6, 'lf': 2 / 6, 'rr': 3 / 6, 'rm': 4 / 6, 'rf': 5 / 6},
    'ripple': {'lr': 0.0, 'rf': 1 / 6, 'lm': 2 / 6, 'rr': 3 / 6, 'lf': 4 / 6, 'rm': 5 / 6},
    'stand': {},
}
"""Phase offset of each leg's stance start, per gait (``stand``: every leg always in stance)."""


@dataclass(frozen=True)
class GaitParameters:
    """Gait timing and geometry, SI units (rig paper: 0.15 m, 0.2 m, 0.75, 8 s)."""

    gait: str = 'rig'
    cycle_s: float = 8.0
    duty_factor: float = 0.75
    stride_m: float = 0.15
    body_height_m: float = 0.2
    clearance_m: float = 0.03
    load_ramp_s: float = 0.5
    search_depth_m: float = 0.03
    search_speed_mps: float = 0.02
    obstacle_force_n: float = 8.0
    body_weight_n: float = 24.0
    height_gain_n_per_m: float = 60.0
    height_damping_n_s_per_m: float = 20.0

    def validated(self, legs):
        """Return self, or raise :class:`ValueError` saying what is wrong."""
        if self.gait not in PHASE_OFFSETS:
            raise ValueError(f'gait must be one of {sorted(PHASE_OFFSETS)}, got {self.gait!r}')
        offsets = PHASE_OFFSETS[self.gait]
        if offsets and set(offsets) != set(legs):
            raise ValueError(f'gait {self.gait} is for legs {sorted(offsets)}, not {legs}')
        if not 0.5 <= self.duty_factor < 1.0:
            raise ValueError(f'duty_factor must lie in [0.5, 1), got {self.duty_factor}')
        for name in ('cycle_s', 'stride_m', 'body_height_m', 'load_ramp_s', 'body_weight_n'):
            if not getattr(self, name) > 0.0:
                raise ValueError(f'{name} must be positive, got {getattr(self, name)}')
        stance_s = self.duty_factor * self.cycle_s
        if 2.0 * self.load_ramp_s > stance_s:
            raise ValueError(f'load_ramp_s = {self.load_ramp_s} s does not fit twice in the '
                             f'stance time {stance_s:.2f} s')
        return self

    @property
    def nominal_speed(self):
        """Body speed (m/s) that advances one stride per stance: ``stride / (duty cycle)``."""
        return self.stride_m / (self.duty_factor * self.cycle_s)


@dataclass
class LegPlan:
    """What the gait asks of one leg this cycle."""

    reference: np.ndarray
    desired_force: float
    stance: bool
    load_weight: float
    searching: bool = False
    blocked: bool = False


class _LegState:
    def __init__(self, neutral, offset):
        self.neutral = neutral
        self.offset = offset
        self.reference = neutral.copy()
        self.stance = True
        self.swing_start = neutral.copy()
        self.swing_progress = 0.0
        self.searching = False
        self.blocked = False
        self.touchdown_time = -math.inf


class GaitGenerator:
    """
    Plans every leg of a body (see module docstring).

    Parameters
    ----------
    geometry : BodyGeometry
    parameters : GaitParameters

    """

    def __init__(self, geometry, parameters=None):
        self.geometry = geometry
        self.parameters = (GaitParameters() if parameters is None else parameters).validated(
            geometry.leg_names)
        self.phase = 0.0
        self.time = 0.0
        self.legs = {}
        self._reset_legs()

    def _reset_legs(self):
        p = self.parameters
        offsets = PHASE_OFFSETS[p.gait]
        self.legs = {name: _LegState(self.geometry.nominal_foot(name, p.body_height_m),
                                     offsets.get(name, 0.0))
                     for name in self.geometry.leg_names}

    def configure(self, **changes):
        """Change gait parameters at run time; the phase and foot references stay continuous."""
        new = replace(self.parameters, **changes).validated(self.geometry.leg_names)
        old = self.parameters
        self.parameters = new
        if new.gait != old.gait:
            for name, leg in self.legs.items():
                leg.offset = PHASE_OFFSETS[new.gait].get(name, 0.0)
        if new.body_height_m != old.body_height_m:
            for name, leg in self.legs.items():
                leg.neutral = self.geometry.nominal_foot(name, new.body_height_m)

    def leg_phase(self, name):
        """Return the leg's phase in [0, 1): in stance while below the duty factor."""
        return (self.phase - self.legs[name].offset) % 1.0

    def update(self, dt, velocity, yaw_rate, contacts, transfer_forces, height, height_rate,
               walking=True):
        """
        Advance by ``dt`` (s) and return ``{leg: LegPlan}``.

        ``velocity`` (m/s, base_link) and ``yaw_rate`` (rad/s) are the commanded body motion;
        ``contacts`` and ``transfer_forces`` (N, force along the body's x on each foot) come
        from the force sensors; ``height`` and ``height_rate`` are the body's (m, m/s).
        """
        p = self.parameters
        v = np.asarray(velocity, dtype=float)
        omega = np.array([0.0, 0.0, float(yaw_rate)])
        stepping = walking and p.gait != 'stand'
        before = {name: self.leg_phase(name) for name in self.legs}
        if stepping:
            self.phase = (self.phase + dt / p.cycle_s) % 1.0
        self.time += dt
        swing_s = (1.0 - p.duty_factor) * p.cycle_s
        for name, leg in self.legs.items():
            lift_off = stepping and before[name] < p.duty_factor <= self.leg_phase(name)
            if leg.stance:
                leg.reference = leg.reference - (v + np.cross(omega, leg.reference)) * dt
                if lift_off:
                    leg.stance = False
                    leg.swing_start = leg.reference.copy()
                    leg.swing_progress = 0.0
                    leg.searching = False
            else:
                self._swing(leg, dt / swing_s, v, contacts.get(name, False),
                            transfer_forces.get(name, 0.0), dt)
        return self._plan_loads(height, height_rate, stepping)

    def _swing(self, leg, progress_step, velocity, in_contact, transfer_force, dt):
        p = self.parameters
        landing = leg.neutral + velocity * (p.duty_factor * p.cycle_s / 2.0)
        leg.blocked = abs(transfer_force) > p.obstacle_force_n and leg.swing_progress < 0.9
        if leg.searching:
            if in_contact or leg.reference[2] <= leg.neutral[2] - p.search_depth_m:
                self._touch_down(leg)
            else:
                leg.reference = leg.reference - np.array([0.0, 0.0, p.search_speed_mps * dt])
            return
        if in_contact and leg.swing_progress > 0.5:
            self._touch_down(leg)
            return
        if leg.blocked:
            leg.reference = leg.reference + np.array([0.0, 0.0, p.search_speed_mps * dt])
            return
        leg.swing_progress = min(1.0, leg.swing_progress + progress_step)
        s = leg.swing_progress
        blend = 0.5 - 0.5 * math.cos(math.pi * s)
        reference = leg.swing_start + blend * (landing - leg.swing_start)
        reference[2] += p.clearance_m * math.sin(math.pi * s)
        leg.reference = reference
        if s >= 1.0:
            if in_contact:
                self._touch_down(leg)
            else:
                leg.searching = True

    def _touch_down(self, leg):
        leg.stance = True
        leg.searching = False
        leg.touchdown_time = self.time

    def _load_weight(self, name, leg, stepping):
        if not leg.stance:
            return 0.0
        p = self.parameters
        rise = min(1.0, (self.time - leg.touchdown_time) / p.load_ramp_s)
        if not stepping:
            return rise
        stance_left = ((p.duty_factor - self.leg_phase(name)) % 1.0) * p.cycle_s
        fall = min(1.0, stance_left / p.load_ramp_s)
        return max(0.0, min(rise, fall))

    def _plan_loads(self, height, height_rate, stepping):
        p = self.parameters
        weights = {name: self._load_weight(name, leg, stepping) for name, leg in self.legs.items()}
        total_weight = sum(weights.values())
        target = p.body_height_m + self.geometry.foot_radius
        total_force = p.body_weight_n + p.height_gain_n_per_m * (target - height) \
            - p.height_damping_n_s_per_m * height_rate
        total_force = min(2.0 * p.body_weight_n, max(0.0, total_force))
        plans = {}
        for name, leg in self.legs.items():
            share = weights[name] / total_weight if total_weight > 0.0 else 0.0
            plans[name] = LegPlan(leg.reference.copy(), total_force * share, leg.stance,
                                  weights[name], leg.searching, leg.blocked)
        return plans


def body_velocity(commands, max_speed, max_yaw_rate, forward_speed=0.0):
    """
    Sum velocity commands into the body's ``(linear velocity, yaw rate)``, within the limits.

    ``commands`` are ``(vx, vy, vz, yaw rate)`` in base_link (m/s, rad/s), e.g. the operator's
    and the accommodation's; ``forward_speed`` adds along x (the gait's nominal speed). The
    linear part is scaled down to ``max_speed`` (its direction kept), the yaw rate clipped.
    """
    total = np.zeros(4)
    for command in commands:
        total += np.asarray(command, dtype=float)
    total[0] += forward_speed
    linear = total[:3]
    speed = float(np.linalg.norm(linear))
    if speed > max_speed:
        linear = linear * (max_speed / speed)
    return linear, float(np.clip(total[3], -max_yaw_rate, max_yaw_rate))
