# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Gait generation: stance and swing of each leg, foot references and the desired foot forces.

The body advances one ``stride`` per gait cycle. Each leg has a phase ``phi`` in [0, 1) that
advances by ``dt / cycle`` (so changing the cycle time never makes it jump); a leg lifts off
when its phase reaches ``duty_factor`` and is in stance again from touchdown, which contact
decides (early, on time, or after searching). Walking begins from where the feet stand, at the
phase that fits them best (see :meth:`GaitGenerator._start_stepping`; from the nominal stance
that is mid-stance). In stance the foot reference moves as the support-leg law (hexapod paper
eq. 2) dictates, ``dr/dt + omega x r = -V`` in ``base_link``, from where the foot touched down
(the measured foot's horizontal position: a foot that landed short of its swing reference is
not dragged on to it). A swing runs from the lift-off point to a landing point half a stance's
travel ahead of the neutral stance (``V duty cycle / 2``, with the walked velocity ``V``):
forward along a raised cosine (which starts after the first and ends before the last
``swing_lift_fraction`` of the swing, so that over rough ground the foot rises before it moves
on and comes down from above; the landing point is fixed when the transfer ends, and the foot
comes straight down, not after a landing point that a gait slowing at its support margin moves
by centimetres a cycle), up and down by
``clearance sin^2(pi s)``, so the foot lifts off and lands with zero velocity (no impact on
hard ground) on the ground where the measured body height puts it (within ``search_depth`` of
the neutral stance); the swing ends at contact once past its top, or, when the ground is lower,
the foot keeps searching downward (up to ``search_depth``) until it finds contact; a force in
the transfer direction above ``obstacle_force`` stops the foot's forward motion, backs it off
and lifts it at ``obstacle_lift_speed`` until the force is gone; the rest of the swing keeps
that detour, so the foot passes over the obstacle and lands on or beyond it. A foot that meets
a face while searching for the ground climbs it (up and a little forward while the force lasts,
down again when it is gone) and lands on top.

A vertical body velocity moves the stance feet (eq. 2) and raises or lowers the body-height
target ``h_ref`` with them (within ``max_height_offset`` of ``body_height``, beyond which it is
dropped): under active compliance the feet's references carry the height, under force tracking
the height term.

Desired forces: the body's weight plus a body-height term, ``F = W + k_h (h_ref - h) - d_h h'``,
and on a free body (the hexapod) the attitude moments ``M = -k_a (roll, pitch) - d_a (roll',
pitch') - i_a int (roll, pitch) dt`` (the integral within ``attitude_integral_limit``: it levels
a body that soil of uneven sinkage tilts), distributed among the stance legs by
:class:`~hexapod_compliance.control.force_distribution.ForceDistribution`: the least norm
weighted by each leg's load weight, inside friction cones, below the legs' force limit. A leg's
weight ramps up over ``load_ramp`` after touchdown (its force never below ``touchdown_force``,
so that a foot that has just landed is not lifted off again by a force loop asked for
nothing) and down over the last ``load_ramp`` of its stance, so the load moves smoothly from
leg to leg; on the rig (rails carry the moments) the weights alone share the force. When the
support polygon leaves the centre of mass less than ``support_margin`` the gait slows down in
proportion (the phase and the body stop at the edge), and the distribution reports what it
could not balance. A lift-off that would leave the feet in contact with less margin than that
waits (the phase holds, the body stops) until the feet that are to carry the body are down:
on soft ground a landing can take longer than planned. A foot that searched to its depth
without ground and is asked for more than its leg reaches, or a stance foot without contact
measured at its leg's reach (a foot on an obstacle carries the body too high), is not waited
for in vain: the body comes down to it on the other feet (within ``max_height_offset``).

Sinkage (hexapod paper eq. 4): given the measured feet, each stance foot's drop in world height
since its touchdown is fitted against its measured load
(:class:`~hexapod_compliance.control.active_compliance.SinkageEstimator`); a stance foot is
planned ``s_p = c_hat F_p`` lower (at most ``max_sinkage``), and a swing rises that much higher
than ``clearance`` (the foot climbs out of what the soil gave under its load). ``max_sinkage``
is 0 by default (hard ground needs none); the soft-soil scenario files turn it on.
"""

from dataclasses import dataclass, field, replace
import math

from hexapod_compliance.bounds import bounded, check_bounds
from hexapod_compliance.control.accommodation import limit_speed
from hexapod_compliance.control.active_compliance import SinkageEstimator
from hexapod_compliance.control.force_distribution import (
    ForceDistribution, LEAST_WEIGHT, support_margin)
from hexapod_compliance.frames import level_rotation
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
class GaitParameters:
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

    @classmethod
    def from_mapping(cls, values):
        """Build from a mapping such as ``gait_generator``'s parameters; other keys are ignored."""
        return cls(**{k: v for k, v in values.items() if k in GAIT_FIELDS})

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


@dataclass
class LegPlan:
    """What the gait asks of one leg this cycle."""

    reference: np.ndarray
    desired_force: float
    stance: bool
    load_weight: float
    searching: bool = False
    blocked: bool = False
    ground_force: np.ndarray = None
    """The distributed force on the foot (N, base_link axes); ``desired_force`` is its z."""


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


class _LegState:
    def __init__(self, neutral, offset):
        self.neutral = neutral
        self.offset = offset
        self.reference = neutral.copy()
        self.stance = True
        self.swing_start = neutral.copy()
        self.swing_progress = 0.0
        self.swing_time = None
        self.lift_at = None
        self.pending_swing_s = None
        self.detour = np.zeros(3)
        self.searching = False
        self.blocked = False
        self.touchdown_time = -math.inf
        self.landing = None                  # (x, y) fixed when the swing's transfer ends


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
        self.support = None
        """The last :class:`~hexapod_compliance.control.force_distribution.Distribution`."""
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
        self._attitude_integral = np.zeros(3)
        self.heading = None
        """The yaw (rad) the body is to keep: the measured one at the start, turned by the
        commanded yaw rate."""
        self.height_offset = 0.0
        """Body height (m) above ``body_height`` that vertical velocity commands have added (or
        taken away: also the gait, coming down to a foot out of reach)."""
        self.sinkage = {name: SinkageEstimator() for name in self.geometry.leg_names}
        """Each leg's load-sinkage fit of the soil under it."""
        self._reset_legs()
        self._configure_distribution()

    def _configure_distribution(self):
        p = self.parameters
        self.distribution = ForceDistribution(p.friction_coefficient, p.max_leg_force_n,
                                              balance_moments=self.geometry.robot != 'rig')
        for estimator in self.sinkage.values():
            estimator.forgetting = p.sinkage_forgetting
            estimator.max_sinkage = p.max_sinkage_m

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
        self._configure_distribution()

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
                self._lift_off(leg, swing_s)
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
            drift = (velocity + np.cross(omega, leg.neutral))[:2]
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

    def _lift_off(self, leg, swing_time):
        leg.lift_at = None
        leg.detour = np.zeros(3)
        leg.stance = False
        leg.swing_start = leg.reference.copy()
        leg.swing_progress = 0.0
        leg.swing_time = swing_time
        leg.searching = False
        leg.landing = None

    def standing_s(self):
        """Return how long (s) every foot has reported contact, waiting to start (0: not)."""
        return 0.0 if self._standing_since is None else self.time - self._standing_since

    def leg_phase(self, name):
        """Return the leg's phase in [0, 1): in stance while below the duty factor."""
        return (self.phase - self.legs[name].offset) % 1.0

    def update(self, dt, inputs):
        """
        Advance by ``dt`` (s) on ``inputs`` (:class:`GaitInputs`); return ``{leg: LegPlan}``.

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
        height, height_rate, attitude = inputs.height, inputs.height_rate, inputs.attitude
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
            if lifting and self.distribution.balance_moments and \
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
                leg.reference = leg.reference - (v + np.cross(omega, leg.reference)) * dt
                if contacts.get(name, False):
                    leg.reference[2] += drop         # the body comes down on these feet
                if lift_off:
                    self._lift_off(leg, swing_s)
                elif leg.lift_at is not None and self.time >= leg.lift_at:
                    self._lift_off(leg, leg.pending_swing_s)
            else:
                self._swing(leg, dt / leg.swing_time, v, contacts.get(name, False),
                            transfer_forces.get(name, 0.0), dt, height,
                            self._clearance(name), (feet or {}).get(name))
        to_level = level_rotation(*(float(a) for a in attitude[:2]))
        if feet is not None and normal_forces is not None:
            self._learn_sinkage(feet, normal_forces, contacts, height, to_level)
        return self._plan_loads(dt, height, height_rate, stepping, attitude, to_level,
                                contacts, inputs.external_wrench)

    def _learn_sinkage(self, feet, normal_forces, contacts, height, to_level):
        """Fit each stance foot's world height drop since its touchdown against its load."""
        for name, leg in self.legs.items():
            estimator = self.sinkage[name]
            if not (leg.stance and contacts.get(name, False)) or name not in feet:
                if not leg.stance:
                    estimator.lift_off()
                continue
            foot_height = height + float((to_level @ np.asarray(feet[name], dtype=float))[2])
            if estimator.surface is None:
                estimator.touch_down(foot_height)
            else:
                estimator.update(foot_height, float(normal_forces.get(name, 0.0)))

    def _clearance(self, name):
        """Swing clearance (m): the set one plus the sinkage the leg's soil gave its load."""
        p = self.parameters
        share = p.body_weight_n * 2.0 / len(self.legs)     # a foot's load in a tripod or rig
        return p.clearance_m + self.sinkage[name].expected_sinkage(share)

    def _swing(self, leg, progress_step, velocity, in_contact, transfer_force, dt, height,
               clearance, foot=None):
        p = self.parameters
        landing = leg.neutral + velocity * (p.duty_factor * p.cycle_s / 2.0)
        if leg.landing is not None:              # the transfer is over: straight down
            landing[:2] = leg.landing
        # Land on the ground where the body's height puts it (within the search band).
        ground = self.geometry.foot_radius - height
        landing[2] = min(leg.neutral[2] + p.search_depth_m,
                         max(leg.neutral[2] - p.search_depth_m, ground))
        leg.blocked = abs(transfer_force) > p.obstacle_force_n
        if leg.searching:
            if in_contact or leg.reference[2] <= leg.neutral[2] - p.search_depth_m:
                self._touch_down(leg, foot)
            else:
                # Down to the ground; up and on over an obstacle's face it lands against.
                step = np.array([0.25, 0.0, 1.0]) * (p.obstacle_lift_speed_mps * dt) \
                    if leg.blocked else np.array([0.0, 0.0, -p.search_speed_mps * dt])
                leg.reference = leg.reference + step
            return
        if in_contact and leg.swing_progress > 0.5:
            self._touch_down(leg, foot)
            return
        if leg.blocked:
            # Stopped by an obstacle: back off a little and rise over it; the swing goes on
            # from there at this height (the offsets stay until the foot lands).
            leg.detour += np.array([-0.25, 0.0, 1.0]) * (p.obstacle_lift_speed_mps * dt)
        else:
            leg.swing_progress = min(1.0, leg.swing_progress + progress_step)
        s = leg.swing_progress
        lift = p.swing_lift_fraction                # the foot rises before it moves on
        transfer = min(1.0, max(0.0, (s - lift) / (1.0 - 2.0 * lift)))
        if transfer >= 1.0 and leg.landing is None:
            leg.landing = landing[:2].copy()
        blend = 0.5 - 0.5 * math.cos(math.pi * transfer)
        reference = leg.swing_start + blend * (landing - leg.swing_start) + leg.detour
        reference[2] += clearance * math.sin(math.pi * s) ** 2
        leg.reference = reference
        if leg.blocked:
            return
        if s >= 1.0:
            if in_contact:
                self._touch_down(leg, foot)
            else:
                leg.searching = True

    def _touch_down(self, leg, foot):
        """
        Begin the stance where the foot is: the measured ``foot``'s horizontal position.

        The foot may have landed short of its swing reference: early on raised ground, or
        behind a landing point that a velocity step moved at once by ``dV duty cycle / 2``. A
        stance reference left there would drag the foot to it over the ground, and the body
        back by as much. The height stays the reference's (the force loop sets it). Without a
        measured foot, the swing reference.
        """
        if foot is not None and np.all(np.isfinite(foot)):
            leg.reference[:2] = np.asarray(foot, dtype=float)[:2]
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
        if leg.lift_at is not None:
            stance_left = leg.lift_at - self.time
        fall = min(1.0, stance_left / p.load_ramp_s)
        return max(0.0, min(rise, fall))

    def _plan_loads(self, dt, height, height_rate, stepping, attitude, to_level, contacts,
                    external_wrench):
        p = self.parameters
        weights = {name: self._load_weight(name, leg, stepping) for name, leg in self.legs.items()}
        target = p.body_height_m + self.height_offset + self.geometry.foot_radius
        total_force = p.body_weight_n + p.height_gain_n_per_m * (target - height) \
            - p.height_damping_n_s_per_m * height_rate
        total_force = min(2.0 * p.body_weight_n, max(0.0, total_force))
        roll, pitch, roll_rate, pitch_rate = (float(a) for a in attitude)
        if p.attitude_integral_nm_per_rad_s > 0.0 and any(
                leg.stance and contacts.get(name, False) for name, leg in self.legs.items()):
            bound = p.attitude_integral_limit_nm / p.attitude_integral_nm_per_rad_s
            self._attitude_integral = np.clip(
                self._attitude_integral + np.array([roll, pitch, 0.0]) * dt, -bound, bound)
        moment = -p.attitude_gain_nm_per_rad * np.array([roll, pitch, 0.0]) \
            - p.attitude_damping_nm_s_per_rad * np.array([roll_rate, pitch_rate, 0.0]) \
            - p.attitude_integral_nm_per_rad_s * self._attitude_integral
        contact_offset = np.array([0.0, 0.0, self.geometry.foot_radius])
        # Every stance foot in contact may help to balance (one ramping in or out at a high
        # price); a stance foot that has lost contact cannot push: it is asked for the
        # touchdown force only, and searches for the ground.
        supporting = {name: max(weights[name], LEAST_WEIGHT)
                      if leg.stance and contacts.get(name, False) else 0.0
                      for name, leg in self.legs.items()}
        floors = {name: p.touchdown_force_n for name, leg in self.legs.items()
                  if supporting[name] > 0.0 and self.time - leg.touchdown_time < p.load_ramp_s}
        force = np.array([0.0, 0.0, total_force])
        if external_wrench is not None:
            force = force - to_level @ np.asarray(external_wrench[0], dtype=float)
            moment = moment - to_level @ np.asarray(external_wrench[1], dtype=float)
        self.support = self.distribution.solve(
            {name: to_level @ (leg.reference - contact_offset) for name, leg in self.legs.items()},
            supporting, force, moment, floors)
        if self.distribution.balance_moments and stepping and p.support_margin_m > 0.0:
            self.speed_scale = min(1.0, max(0.0, self.support.margin_m / p.support_margin_m))
        else:
            self.speed_scale = 1.0
        plans = {}
        for name, leg in self.legs.items():
            ground = self.support.forces.get(name, np.zeros(3))
            if leg.stance and supporting[name] == 0.0:
                ground = np.array([0.0, 0.0, p.touchdown_force_n])
            in_body = to_level.T @ ground
            reference = leg.reference.copy()
            if leg.stance:                     # eq. 4: lower the foot by the expected sinkage
                reference[2] -= self.sinkage[name].expected_sinkage(in_body[2])
            plans[name] = LegPlan(reference, float(in_body[2]), leg.stance,
                                  weights[name], leg.searching, leg.blocked, in_body)
        return plans
