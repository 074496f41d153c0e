# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Gait generation: the phases of the legs, the support legs' motion, and when a leg swings.

The body advances one ``stride`` per gait cycle. Each leg has a phase ``phi`` in [0, 1) that
advances by ``dt / cycle`` (so changing the cycle time never makes it jump); a leg lifts off
when its phase reaches ``duty_factor`` and is in stance again from touchdown, which contact
decides (early, on time, or after searching: the swing is :mod:`.swing`'s). Walking begins
from where the feet stand, at the phase that fits them best (see
:meth:`GaitGenerator._start_stepping`; from the nominal stance that is mid-stance). In stance
the foot reference moves as the support-leg law (hexapod paper eq. 2) dictates,
``dr/dt + omega x r = -V`` in ``base_link``, from where the foot touched down.

A vertical body velocity moves the stance feet (eq. 2) and raises or lowers the body-height
target ``h_ref`` with them (within ``max_height_offset`` of ``body_height``, beyond which it is
dropped): under active compliance the feet's references carry the height, under force tracking
the height term.

The desired forces are :mod:`.loads`'s, from each leg's load weight: it ramps up over
``load_ramp`` after touchdown and down over the last ``load_ramp`` of its stance, so the load
moves smoothly from leg to leg. When the support polygon leaves the centre of mass less than
``support_margin`` the gait slows down in proportion (the phase and the body stop at the edge).
A lift-off that would leave the feet in contact with less margin than that waits (the phase
holds, the body stops) until the feet that are to carry the body are down: on soft ground a
landing can take longer than planned. A foot that searched to its depth without ground and is
asked for more than its leg reaches, or a stance foot without contact measured at its leg's
reach (a foot on an obstacle carries the body too high), is not waited for in vain: the body
comes down to it on the other feet (within ``max_height_offset``).
"""

from dataclasses import dataclass, field, replace
import math

from hexapod_compliance.bounds import bounded, check_bounds, ParameterSet
from hexapod_compliance.control.accommodation import limit_speed
from hexapod_compliance.control.force_distribution import support_margin
from hexapod_compliance.frames import cross, level_rotation
from hexapod_compliance.locomotion.loads import LoadPlanner
from hexapod_compliance.locomotion.swing import LegState
import numpy as np

PHASE_OFFSETS = {
    'rig': {'front': 0.0, 'rear': 0.5},
    'tripod': {'lf': 0.0, 'rm': 0.0, 'lr': 0.0, 'rf': 0.5, 'lm': 0.5, 'rr': 0.5},
    'wave': {'lr': 0.0, 'lm': 1 / 6, 'lf': 2 / 6, 'rr': 3 / 6, 'rm': 4 / 6, 'rf': 5 / 6},
    'ripple': {'lr': 0.0, 'rf': 1 / 6, 'lm': 2 / 6, 'rr': 3 / 6, 'lf': 4 / 6, 'rm': 5 / 6},
    'stand': {},
}
"""Phase offset of each leg's stance start, per gait (``stand``: every leg always in stance)."""
PHASE_STEPS = 400
"""Phases tried when the gait starts (:meth:`GaitGenerator._start_phase`): 0.02 s of 8 s."""
CONTACT_GRACE_S = 0.2
"""Before the start, a foot's contact lost for no longer than this does not restart the wait
for every foot to stand: a foot that lands bounces off the ground for 35-80 ms once or twice
(in the node graph), and a wait restarted by each bounce may never end. A robot on its stand
or lifted stays off the ground for far longer."""
REACH_PROBE_M = 0.005
"""A waiting stance foot without contact that cannot reach this far below where it is stands at
its leg's reach (:meth:`GaitGenerator._drop_to_reach`)."""
RAISED_FOOT_M = 0.005
"""A foot this far above its nominal stance and without contact when the gait starts is held
in the air: it searches down for the ground (:meth:`GaitGenerator.adopt_feet`)."""


@dataclass(frozen=True)
class GaitParameters(ParameterSet):
    """Gait timing and geometry, SI units (rig paper: 0.15 m, 0.2 m, 0.75, 8 s)."""

    gait: str = 'rig'
    cycle_s: float = bounded(8.0, 0.5, 60.0)
    duty_factor: float = bounded(0.75, 0.5, 0.95)
    stride_m: float = bounded(0.15, 0.01, 0.3)
    body_height_m: float = bounded(0.2, 0.12, 0.24)
    clearance_m: float = bounded(0.03, 0.0, 0.08)
    swing_lift_fraction: float = bounded(0.0, 0.0, 0.4)
    load_ramp_s: float = bounded(0.5, 0.01, 5.0)
    search_depth_m: float = bounded(0.03, 0.0, 0.1)
    search_speed_mps: float = bounded(0.02, 0.001, 0.2)
    obstacle_force_n: float = bounded(8.0, 0.5, 200.0)
    obstacle_lift_speed_mps: float = bounded(0.1, 0.001, 1.0)
    body_weight_n: float = bounded(24.0, 1.0, 2000.0)
    height_gain_n_per_m: float = bounded(200.0, 0.0, 100000.0)
    height_damping_n_s_per_m: float = bounded(40.0, 0.0, 10000.0)
    touchdown_force_n: float = bounded(2.0, 0.0, 50.0)
    attitude_gain_nm_per_rad: float = bounded(30.0, 0.0, 1000.0)
    attitude_damping_nm_s_per_rad: float = bounded(3.0, 0.0, 100.0)
    attitude_integral_nm_per_rad_s: float = bounded(0.0, 0.0, 1000.0)
    attitude_integral_limit_nm: float = bounded(3.0, 0.01, 100.0)
    friction_coefficient: float = bounded(0.5, 0.05, 2.0)
    max_leg_force_n: float = bounded(60.0, 1.0, 1000.0)
    support_margin_m: float = bounded(0.02, 0.0, 0.2)
    sinkage_forgetting: float = bounded(0.95, 0.5, 1.0)
    max_sinkage_m: float = bounded(0.0, 0.0, 0.1)
    max_height_offset_m: float = bounded(0.03, 0.0, 0.1)
    heading_gain_per_s: float = bounded(0.0, 0.0, 10.0)

    def validated(self, legs):
        """
        Return self, or raise :class:`ValueError` saying what is wrong.

        Each field within its bounds (stated on the field, also the node's parameter range),
        the gait one for ``legs``, two load ramps within a stance.
        """
        if self.gait not in PHASE_OFFSETS:
            raise ValueError(f'gait must be one of {sorted(PHASE_OFFSETS)}, got {self.gait!r}')
        offsets = PHASE_OFFSETS[self.gait]
        if offsets and set(offsets) != set(legs):
            raise ValueError(f'gait {self.gait} is for legs {sorted(offsets)}, not {legs}')
        check_bounds(self)
        stance_s = self.duty_factor * self.cycle_s
        if 2.0 * self.load_ramp_s > stance_s:
            raise ValueError(f'load_ramp_s = {self.load_ramp_s} s does not fit twice in the '
                             f'stance time {stance_s:.2f} s')
        return self

    @property
    def nominal_speed(self):
        """Body speed (m/s) that advances one stride per gait cycle: ``stride / cycle``."""
        return self.stride_m / self.cycle_s

    @property
    def max_speed(self):
        """
        Fastest body speed (m/s) whose support feet travel at most a stride in a stance.

        ``stride / (duty_factor cycle)``. Faster, the landing point (half a stance's travel
        ahead) and the end of a stance leave the legs' reach, and the feet are strained out of
        it: the body lurches.
        """
        return self.stride_m / (self.duty_factor * self.cycle_s)


GAIT_FIELDS = frozenset(GaitParameters.__dataclass_fields__)
"""Names of the gait's parameters."""


@dataclass(frozen=True)
class GaitInputs:
    """
    What one gait cycle is given: the commanded motion and the sensed body and feet.

    ``velocity`` (m/s, base_link) and ``yaw_rate`` (rad/s) are the commanded body motion;
    ``walking``: step (else stand); ``contacts`` and ``transfer_forces`` (N, force along the
    body's x on each foot) come from the force sensors; ``height`` and ``height_rate`` are the
    body's (m, m/s); ``attitude`` its ``(roll, pitch, roll rate, pitch rate)`` (rad, rad/s);
    ``feet`` the measured foot positions (m, base_link) and ``normal_forces`` (N) their loads,
    ``yaw`` the measured heading (rad); ``external_wrench`` ``(force, moment)`` (N, N m,
    base_link, about the body's origin) a measured load on the body, such as the tube's.
    """

    velocity: tuple = (0.0, 0.0, 0.0)
    yaw_rate: float = 0.0
    contacts: dict = field(default_factory=dict)
    transfer_forces: dict = field(default_factory=dict)
    height: float = 0.2
    height_rate: float = 0.0
    walking: bool = True
    attitude: tuple = (0.0, 0.0, 0.0, 0.0)
    feet: dict = None
    normal_forces: dict = None
    yaw: float = None
    external_wrench: tuple = None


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
        self.started = False
        self._adopted = False
        self._standing_since = None
        self._contact_time = {}
        self.stand_interruptions = 0
        """Before the start: how often a foot's lost contact ended the wait for a load ramp."""
        self.speed_scale = 1.0
        """Fraction of the commanded speed walked (below 1 on a poor support polygon)."""
        self.velocity = np.zeros(3)
        """The body velocity (m/s, base_link) of the last update: the command, on rails without
        sideways motion, horizontally within ``max_speed``, slowed by ``speed_scale``."""
        self.waiting = False
        """The gait holds its phase: a lift-off would leave too poor a support."""
        self.out_of_reach = ()
        """While waiting: the stance feet without ground within their reach, which the body
        comes down to (:meth:`_drop_to_reach`)."""
        self.heading = None
        """The yaw (rad) the body is to keep: the measured one at the start, turned by the
        commanded yaw rate."""
        self.height_offset = 0.0
        """Body height (m) above ``body_height`` that vertical velocity commands have added (or
        taken away: also the gait, coming down to a foot out of reach)."""
        self.loads = LoadPlanner(geometry, self.parameters)
        """The feet's desired forces and the soil's sinkage (:mod:`.loads`)."""
        self._reset_legs()

    @property
    def sinkage(self):
        """Each leg's load-sinkage fit of the soil under it."""
        return self.loads.sinkage

    @property
    def support(self):
        """Return the last :class:`~hexapod_compliance.control.force_distribution.Distribution`."""
        return self.loads.support

    def _reset_legs(self):
        p = self.parameters
        offsets = PHASE_OFFSETS[p.gait]
        self.legs = {name: LegState(self.geometry.nominal_foot(name, p.body_height_m),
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
        self.loads.configure(new)

    def adopt_feet(self, feet, contacts=None):
        """
        Take the measured feet's horizontal positions (m, base_link) as the references.

        Once, before walking starts: a gait (re)started under a robot that stands where an
        earlier gait left it holds the feet there instead of pulling them to the nominal
        stance (which slides the body back by as much). Heights stay nominal: the stance legs'
        force loops set them. A foot without contact in ``contacts`` (held in the air by a
        gait stopped mid-swing, maybe over ground below the nominal stance) searches down for
        the ground, as a swing's end does (at most ``search_depth`` below the nominal stance),
        from its nominal height or from where it is if that is lower; the gait starts once
        every foot stands. It does so when another foot stands on the ground, or when it is
        above its nominal stance by more than RAISED_FOOT_M: a robot on its stand, every foot
        in the nominal stance without contact, holds that stance until it is let down.
        """
        if self.started or self._adopted:
            return
        swing_s = (1.0 - self.parameters.duty_factor) * self.parameters.cycle_s
        standing = contacts is not None and any(contacts.get(name, False) for name in self.legs)
        for name, leg in self.legs.items():
            foot = np.asarray(feet[name], dtype=float)
            leg.reference[:2] = foot[:2]
            if contacts is None or contacts.get(name, False):
                continue
            if standing or foot[2] > leg.neutral[2] + RAISED_FOOT_M:
                leg.reference[2] = min(leg.neutral[2], foot[2])
                leg.lift_off(swing_s)
                leg.searching = True
        self._adopted = True

    def _start_phase(self, velocity, omega):
        """
        Return the gait phase at which the stance feet are nearest where the gait puts them.

        At leg phase ``phi < duty`` a stance foot is planned at ``r_n - (V + omega x r_n) (phi
        - duty / 2) cycle`` (``r_n`` its neutral stance; ``V`` the commanded velocity, or the
        nominal one forward while none is); the phase minimises the sum of squared horizontal
        distances of the legs in stance to their references, the swing legs free. Near-ties go
        to the phase nearest ``duty / 2`` (from the nominal stance: mid-stance).
        """
        p = self.parameters
        if not (np.any(velocity) or np.any(omega)):
            velocity = np.array([p.nominal_speed, 0.0, 0.0])
        phases = np.arange(PHASE_STEPS) / PHASE_STEPS
        cost = 1e-6 * ((phases - p.duty_factor / 2.0 + 0.5) % 1.0 - 0.5) ** 2
        for name, leg in self.legs.items():
            leg_phase = (phases - leg.offset) % 1.0
            drift = (velocity + cross(omega, leg.neutral))[:2]
            planned = leg.neutral[:2] - np.outer(leg_phase - p.duty_factor / 2.0,
                                                 drift) * p.cycle_s
            miss = np.sum((planned - leg.reference[:2]) ** 2, axis=1)
            cost += np.where(leg_phase < p.duty_factor, miss, 0.0)
        return float(phases[np.argmin(cost)])

    def _start_stepping(self, velocity, omega):
        """
        Enter the gait where the feet stand, at the phase :meth:`_start_phase` fits to them.

        It starts once every foot has reported contact for ``load_ramp`` (a robot still on its
        stand, in the air, or just landing does not start walking), contact lost for at most
        :data:`CONTACT_GRACE_S` not counting as leaving the ground.

        The legs whose phase is then in stance go on from where they stand (from the nominal
        stance the phase is ``duty / 2``: the feet are at mid-stance, where the gait's first
        stance would otherwise begin, and a whole stance from there overreaches by half a
        stride); the others unload over ``load_ramp``, lift off and finish the rest of their
        swing phase, so every foot is where the gait expects it within a cycle.
        """
        p = self.parameters
        self.started = True
        self.phase = self._start_phase(velocity, omega)
        for name, leg in self.legs.items():
            phase = self.leg_phase(name)
            if leg.stance and phase >= p.duty_factor:
                leg.lift_at = self.time + p.load_ramp_s
                leg.pending_swing_s = max((1.0 - phase) * p.cycle_s - p.load_ramp_s,
                                          0.25 * (1.0 - p.duty_factor) * p.cycle_s)

    def _drop_to_reach(self, contacts, dt, feet):
        """
        Return how far (m) the body comes down this cycle to a foot that cannot reach the ground.

        While the gait waits for a stance foot without contact that cannot go lower (held above
        the ground by a body that a foot on an obstacle carries too high), the body comes down
        at ``search_speed``, within ``max_height_offset``, on the feet that stand: the foot in
        the air keeps its reference, so it comes down with the body. Without this the gait
        waited for ever. Such a foot has either searched to its ``search_depth`` and is asked
        for more than its leg reaches, or (given the measured ``feet``) stands at its leg's
        reach: :data:`REACH_PROBE_M` below it is out of reach (a foot that touched down on a
        block's edge and slid off it hung there 2 mm above the ground). A foot within reach is
        waited for (its controller searches on).
        """
        p = self.parameters
        feet = feet or {}
        self.out_of_reach = tuple(
            name for name, leg in self.legs.items()
            if self.waiting and leg.stance and not contacts.get(name, False)
            and ((leg.reference[2] <= leg.neutral[2] - p.search_depth_m + 1e-9
                  and not self._reachable(name, leg.reference))
                 or (name in feet and not self._reachable(
                     name, np.asarray(feet[name], dtype=float) - [0.0, 0.0, REACH_PROBE_M]))))
        drop = min(p.search_speed_mps * dt, max(0.0, p.max_height_offset_m + self.height_offset))
        if not self.out_of_reach or drop <= 0.0:
            return 0.0
        self.height_offset -= drop
        return drop

    def _reachable(self, name, reference):
        """Whether leg ``name`` reaches ``reference`` (m, base_link) within its joint limits."""
        mount = self.geometry.leg(name)
        return mount.kinematics.inverse(mount.body_to_leg(reference)).reachable

    def _support_after(self, lifting, contacts):
        """Return the support margin (m) of the stance feet in contact but for ``lifting``."""
        return support_margin([leg.reference[:2] for name, leg in self.legs.items()
                               if leg.stance and contacts.get(name, False)
                               and name not in lifting])

    def standing_s(self):
        """Return how long (s) every foot has reported contact, waiting to start (0: not)."""
        return 0.0 if self._standing_since is None else self.time - self._standing_since

    def leg_phase(self, name):
        """Return the leg's phase in [0, 1): in stance while below the duty factor."""
        return (self.phase - self.legs[name].offset) % 1.0

    def update(self, dt, inputs):
        """
        Advance by ``dt`` (s) on ``inputs`` (:class:`GaitInputs`); return each leg's plan.

        The plans are ``{leg: LegPlan}`` (:class:`~hexapod_compliance.locomotion.loads.LegPlan`).

        A body on rails (the rig) takes only the velocity's x and z: it can neither move
        sideways nor turn, and a foot moved so would be strained out of reach. The horizontal
        velocity is kept to ``max_speed`` (a stride per stance: faster, the feet leave the legs'
        reach), its direction kept. With the measured ``feet`` and ``normal_forces`` the soil's
        sinkage is learnt, and the stance feet are planned that much lower; before walking
        starts the feet's horizontal positions become the references (:meth:`adopt_feet`).
        With the measured ``yaw`` the heading is held: ``yaw rate + k_psi (heading - yaw)``,
        the heading turning at the commanded yaw rate (a body that external forces or slip
        turn comes back). The feet's forces take over the ``external_wrench`` as well.
        """
        p = self.parameters
        contacts, transfer_forces, feet = inputs.contacts, inputs.transfer_forces, inputs.feet
        height, attitude = inputs.height, inputs.attitude
        normal_forces, yaw, yaw_rate = inputs.normal_forces, inputs.yaw, inputs.yaw_rate
        walking = inputs.walking
        v = np.array(inputs.velocity, dtype=float)
        if self.geometry.on_rails:                 # the rig: no sideways motion, no turning
            v[1], yaw_rate, yaw = 0.0, 0.0, None
        v[:2] = limit_speed(v[:2], p.max_speed)    # a stride per stance at most
        v *= self.speed_scale
        raised = min(p.max_height_offset_m, max(-p.max_height_offset_m,
                                                self.height_offset + v[2] * dt))
        v[2] = (raised - self.height_offset) / dt      # no climbing beyond the offset's bound
        self.height_offset = raised
        yaw_rate = float(yaw_rate) * self.speed_scale
        if yaw is not None and p.heading_gain_per_s > 0.0:
            # The correction turns the stance feet only: it is not slowed with the gait.
            self.heading = float(yaw) if self.heading is None else self.heading + yaw_rate * dt
            yaw_rate += p.heading_gain_per_s * math.remainder(self.heading - float(yaw),
                                                              2.0 * math.pi)
        omega = np.array([0.0, 0.0, yaw_rate])
        stepping = walking and p.gait != 'stand'
        if feet is not None and all(name in feet for name in self.legs):
            self.adopt_feet(feet, contacts)
        if stepping and not self.started:
            self._contact_time.update((name, self.time) for name in self.legs
                                      if contacts.get(name, False))
            standing = all(self.time - self._contact_time.get(name, -math.inf) <=
                           CONTACT_GRACE_S for name in self.legs)
            if self._standing_since is not None and not standing:
                self.stand_interruptions += 1
            self._standing_since = (self._standing_since if self._standing_since is not None
                                    else self.time) if standing else None
            if standing and self.time - self._standing_since >= p.load_ramp_s:
                self._start_stepping(v, omega)
            else:
                stepping = False                 # not standing on every foot yet: wait
        before = {name: self.leg_phase(name) for name in self.legs}
        if stepping:
            previous = self.phase
            self.phase = (self.phase + self.speed_scale * dt / p.cycle_s) % 1.0
            lifting = {name for name, leg in self.legs.items()
                       if leg.stance and before[name] < p.duty_factor <= self.leg_phase(name)}
            if lifting and self.loads.distribution.balance_moments and \
                    self._support_after(lifting, contacts) < p.support_margin_m:
                # The feet that should carry the body are not down yet: wait for them.
                self.phase = previous
                v, omega = np.zeros(3), np.zeros(3)
                self.waiting = True
            else:
                self.waiting = False
        self.velocity = v
        drop = self._drop_to_reach(contacts, dt, feet)
        self.time += dt
        swing_s = (1.0 - p.duty_factor) * p.cycle_s
        for name, leg in self.legs.items():
            lift_off = stepping and before[name] < p.duty_factor <= self.leg_phase(name)
            if leg.stance:
                leg.reference = leg.reference - (v + cross(omega, leg.reference)) * dt
                if contacts.get(name, False):
                    leg.reference[2] += drop         # the body comes down on these feet
                if lift_off:
                    leg.lift_off(swing_s)
                elif leg.lift_at is not None and self.time >= leg.lift_at:
                    leg.lift_off(leg.pending_swing_s)
            else:
                leg.swing(p, dt / leg.swing_time, v, contacts.get(name, False),
                          transfer_forces.get(name, 0.0), dt,
                          self.geometry.foot_radius - height, self.loads.clearance(name),
                          (feet or {}).get(name), self.time)
        to_level = level_rotation(*(float(a) for a in attitude[:2]))
        if feet is not None and normal_forces is not None:
            self.loads.learn_sinkage(self.legs, feet, normal_forces, contacts, height, to_level)
        weights = {name: self._load_weight(name, leg, stepping) for name, leg in self.legs.items()}
        plans = self.loads.plan(self.legs, weights, dt, inputs, to_level,
                                p.body_height_m + self.height_offset + self.geometry.foot_radius,
                                self.time)
        if self.loads.distribution.balance_moments and stepping and p.support_margin_m > 0.0:
            self.speed_scale = min(1.0, max(0.0, self.support.margin_m / p.support_margin_m))
        else:
            self.speed_scale = 1.0
        return plans

    def _load_weight(self, name, leg, stepping):
        if not leg.stance:
            return 0.0
        p = self.parameters
        rise = min(1.0, (self.time - leg.touchdown_time) / p.load_ramp_s)
        if not stepping:
            return rise
        stance_left = ((p.duty_factor - self.leg_phase(name)) % 1.0) * p.cycle_s
        if leg.lift_at is not None:
            stance_left = leg.lift_at - self.time
        fall = min(1.0, stance_left / p.load_ramp_s)
        return max(0.0, min(rise, fall))
