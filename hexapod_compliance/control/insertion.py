# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Inserting the body's tube into a hole by moving the body (hexapod paper eq. 5 and 6).

``f`` is the measured force of the environment on the tube (N, tool frame, whose axes are
base_link's), ``a`` the tube's axis (the insertion direction). Two laws give the body velocity:

* ``normal_tangent`` (eq. 6): ``V_p = lambda (F_n - F_p) n + V_tau tau``, with the contact normal
  estimated from the force, ``n = f / |f|`` (from the surface into the tube), ``F_n = |f|``,
  ``tau`` the unit part of ``a`` across ``n`` (along the surface, towards the hole), ``F_p`` the
  programmed normal force and ``V_tau`` the contour speed. Out of contact ``F_n = 0`` and ``n``
  is the last one measured (``-a`` before the first contact): the body moves towards the
  surface at ``lambda F_p``, which in the approach is along the axis.
  Sliding on the funnel, friction tilts the force from the normal by ``phi = atan(mu)``; with
  ``friction_coefficient`` mu > 0 (an estimate) ``n = cos(phi) f/|f| + sin(phi) t``, t the unit
  part of ``a`` across ``f``: f turned back by phi towards the way the tube slides.
* ``linear`` (eq. 5): ``V_p = G_f (f - F_p)``, G_f diagonal (small along the axis, large across
  it), F_p a force vector (:class:`~hexapod_compliance.control.accommodation.Accommodation`).

Phases (:class:`Phase`): ``approach`` until the first contact; ``following`` the funnel; ``entry``
once contacts whose force has an axial part below ``entry_axial_ratio |f|`` (the tube is in the
bore: only its wall touches, across the axis) have added up to ``entry_dwell_s`` with no contact
of the funnel's kind between them (times without contact do not count), where the body moves
along the axis at ``insert_speed`` and across it as ``V = G_entry f`` (away from the wall that
pushes); back to ``following`` when funnel-like contacts add up the same way (a false entry);
``done`` after ``insertion_depth`` of travel since entering. An abort (asked, a force
above ``max_force``, contact lost in ``following`` for longer than ``contact_timeout_s``, or
``max_travel`` without entering) backs the body off along ``-a`` by ``backoff_distance`` at
``backoff_speed`` and ends in ``aborted``. Every velocity is limited to ``max_speed``.

Held (its operator gone, :meth:`InsertionController.update`'s ``hold``), an insertion makes no
progress: in ``approach``, ``following`` and ``entry`` the body stands, so the tube keeps the
contact and the force it has (the legs hold the body where it is); a back-off goes on (away
from the work, and bounded); eq. 6's normal term alone would let the tube slide on along the
funnel, its estimated normal being off the true one by the friction. The insertion's clock
stands too: no phase changes and no contact-lost abort while held (the compliant legs let the
body ease off the funnel; once its operator is back the law presses it on again), but a force
above ``max_force`` still aborts.

Travel along the axis comes from the body's measured position when there is one
(:func:`axial_position`), otherwise from the commanded velocity (dead reckoning).
"""

from dataclasses import dataclass, replace
import enum
import math

from hexapod_compliance.bounds import bounded, check_bounds, ParameterSet
from hexapod_compliance.control.accommodation import Accommodation, limit_speed
from hexapod_compliance.frames import roll_pitch_yaw, rotation_matrix, TOOL_AXIS
import numpy as np

LAWS = ('normal_tangent', 'linear')
"""The insertion laws: eq. 6 and eq. 5."""


class Phase(enum.Enum):
    """Where an insertion is (see module docstring)."""

    IDLE = 'idle'
    APPROACH = 'approach'
    FOLLOWING = 'following'
    ENTRY = 'entry'
    DONE = 'done'
    BACKING_OFF = 'backing_off'
    ABORTED = 'aborted'

    @property
    def inserting(self):
        """Tell whether the body is on its way into the hole."""
        return self in (Phase.APPROACH, Phase.FOLLOWING, Phase.ENTRY)

    @property
    def active(self):
        """Tell whether the body is being moved by the insertion."""
        return self.inserting or self is Phase.BACKING_OFF

    @property
    def index(self):
        """Return the phase's number (its place in the class): how series and topics carry it."""
        return list(Phase).index(self)


@dataclass(frozen=True)
class InsertionParameters(ParameterSet):
    """Constants of the insertion, SI units."""

    law: str = 'normal_tangent'
    normal_force_n: float = bounded(5.0, 0.0, 50.0)
    normal_gain_mps_per_n: float = bounded(0.004, 0.0, 0.05)
    contour_speed_mps: float = bounded(0.015, 0.0, 0.1)
    gains: tuple = (0.0, 0.0, 0.0)
    programmed_force: tuple = (0.0, 0.0, 0.0)
    contact_force_n: float = bounded(1.0, 0.1, 50.0)
    entry_axial_ratio: float = bounded(0.3, 0.0, 0.95)
    entry_dwell_s: float = bounded(0.25, 0.0, 5.0)
    entry_gain_mps_per_n: float = bounded(0.002, 0.0, 0.05)
    insert_speed_mps: float = bounded(0.015, 0.0, 0.1)
    insertion_depth_m: float = bounded(0.03, 0.0, 0.3)
    max_force_n: float = bounded(40.0, 1.0, 300.0)
    contact_timeout_s: float = bounded(0.5, 0.01, 10.0)
    max_travel_m: float = bounded(0.2, 0.01, 2.0)
    backoff_distance_m: float = bounded(0.03, 0.0, 0.3)
    backoff_speed_mps: float = bounded(0.02, 0.001, 0.1)
    max_speed_mps: float = bounded(0.03, 0.001, 0.2)
    friction_coefficient: float = bounded(0.0, 0.0, 0.95)

    def validated(self):
        """
        Return self, or raise :class:`ValueError` saying what is wrong.

        Each number within its bounds (stated on the field, also the node's parameter range),
        the forces in order: contact < normal < abort.
        """
        if self.law not in LAWS:
            raise ValueError(f'law must be one of {LAWS}, got {self.law!r}')
        check_bounds(self)
        if self.max_force_n <= self.contact_force_n:
            raise ValueError(f'max_force_n ({self.max_force_n}) must exceed contact_force_n '
                             f'({self.contact_force_n})')
        if self.normal_force_n >= self.max_force_n:
            raise ValueError(f'normal_force_n ({self.normal_force_n}) must stay below '
                             f'max_force_n ({self.max_force_n})')
        Accommodation(self.gains, self.programmed_force, self.max_speed_mps)
        return self


def unit(vector):
    """Return ``vector / |vector|``, or None for a (near) zero vector."""
    norm = float(np.linalg.norm(vector))
    return vector / norm if norm > 1e-9 else None


def normal_tangent_velocity(force, normal, axis, parameters):
    """
    Return eq. 6, ``V_p = lambda (F_n - F_p) n + V_tau tau`` (m/s), before the speed limit.

    ``force`` is the measured force (N); ``normal`` the estimate of n to use, ``F_n = f . n``
    (0 out of contact: pass ``force`` zero); ``tau`` is the unit part of ``axis`` across ``n``
    (zero when the force is along the axis: a face square to the tube has no way along it).
    """
    p = parameters
    normal_force = max(0.0, float(np.dot(force, normal)))
    across = axis - float(np.dot(axis, normal)) * normal
    tangent = unit(across)
    velocity = p.normal_gain_mps_per_n * (normal_force - p.normal_force_n) * normal
    if tangent is not None:
        velocity = velocity + p.contour_speed_mps * tangent
    return velocity


def axial_position(position, quaternion, axis=TOOL_AXIS):
    """Return the body's position (m) along the tube's axis in the world (odometry pose)."""
    rotation = rotation_matrix(*roll_pitch_yaw(quaternion))
    return float(np.dot(rotation @ np.asarray(axis, dtype=float), position))


@dataclass(frozen=True)
class InsertionStatus:
    """One cycle's result."""

    phase: Phase
    velocity: np.ndarray
    """Body velocity command, m/s, base_link."""
    normal: np.ndarray
    """Estimated contact normal n."""
    normal_force: float
    """The contact force (N): |f| in contact (the normal force and the friction), 0 out of it."""
    in_contact: bool
    reason: str


class InsertionController:
    """
    The insertion's phases and laws (see module docstring).

    Parameters
    ----------
    parameters : InsertionParameters
    axis : array_like, shape (3,)
        The tube's axis in base_link.

    """

    def __init__(self, parameters=None, axis=TOOL_AXIS):
        self.axis = unit(np.asarray(axis, dtype=float))
        if self.axis is None:
            raise ValueError('the tube axis must not be zero')
        self.parameters = (InsertionParameters() if parameters is None
                           else parameters).validated()
        self.linear = Accommodation(self.parameters.gains, self.parameters.programmed_force,
                                    self.parameters.max_speed_mps)
        self.phase = Phase.IDLE
        self.reason = 'not started'
        self._reset_motion()

    def _reset_motion(self):
        self.normal = -self.axis
        self._since_contact = 0.0
        self._entry_time = 0.0
        self._travel = 0.0
        self._origin = None
        self._mark = 0.0
        self._last_velocity = np.zeros(3)

    def configure(self, **changes):
        """Change parameters (applies from the next cycle); ValueError keeps the old ones."""
        new = replace(self.parameters, **changes).validated()
        self.linear.configure(new.gains, new.programmed_force, new.max_speed_mps)
        self.parameters = new

    def start(self):
        """Begin an insertion from wherever the body is; ValueError while one is running."""
        if self.phase.active:
            raise ValueError(f'an insertion is already running ({self.phase.value})')
        if self.parameters.law == 'linear' and \
                float(np.dot(self.linear.velocity(np.zeros(3)), self.axis)) <= 0.0:
            raise ValueError('law linear: gains and programmed_force do not move the body along '
                             'the tube (G_f (0 - F_p) . a must be > 0)')
        self._reset_motion()
        self.phase, self.reason = Phase.APPROACH, 'started'

    def abort(self, reason='asked', back_off=True):
        """
        Back off along the axis (or, ``back_off`` False, stop where it is: an emergency stop).

        False (nothing done) when no insertion is running, or it is backing off already and
        is to back off.
        """
        if not (self.phase.inserting or (self.phase is Phase.BACKING_OFF and not back_off)):
            return False
        self.phase = Phase.BACKING_OFF if back_off else Phase.ABORTED
        self.reason = reason
        self._mark = self._travel
        return True

    def update(self, dt, force, position=None, hold=False):
        """
        Advance by ``dt`` (s) with the measured tool force (N) and return the status.

        ``position`` is the body's position along the axis (m, :func:`axial_position`; travel
        counts from the first one), or None to count the commanded velocity instead;
        ``hold``: make no progress (the module docstring). ValueError on a non-finite force or
        dt.
        """
        f = np.asarray(force, dtype=float)
        if f.shape != (3,) or not np.all(np.isfinite(f)) or not (math.isfinite(dt) and dt > 0):
            raise ValueError(f'insertion needs 3 finite force values and dt > 0, got {f}, {dt}')
        p = self.parameters
        if position is None:
            self._travel += float(np.dot(self._last_velocity, self.axis)) * dt
        else:
            self._origin = float(position) if self._origin is None else self._origin
            self._travel = float(position) - self._origin
        magnitude = float(np.linalg.norm(f))
        in_contact = magnitude > p.contact_force_n
        if in_contact:
            self.normal = self._normal(f, magnitude)
            self._since_contact = 0.0
        elif not hold:
            self._since_contact += dt
        if hold:
            if self.phase.inserting and magnitude > p.max_force_n:
                self.abort(f'force {magnitude:.1f} N above {p.max_force_n:g} N')
        else:
            self._advance_phase(dt, f, magnitude, in_contact)
        velocity = limit_speed(self._velocity(f, in_contact, hold), p.max_speed_mps)
        self._last_velocity = velocity
        return InsertionStatus(self.phase, velocity, self.normal.copy(),
                               magnitude if in_contact else 0.0, in_contact, self.reason)

    def _normal(self, f, magnitude):
        """Estimate n: ``f / |f|``, turned by the friction angle while sliding on the funnel."""
        direction = f / magnitude
        mu = self.parameters.friction_coefficient
        if mu > 0.0 and self.phase is Phase.FOLLOWING:
            sliding = unit(self.axis - float(np.dot(self.axis, direction)) * direction)
            if sliding is not None:
                phi = math.atan(mu)
                return math.cos(phi) * direction + math.sin(phi) * sliding
        return direction

    def _bore_evidence(self, dt, f, magnitude, in_contact, towards_bore):
        """
        Count the time of contacts that say the other phase: True once it reaches the dwell.

        In the bore only its wall touches (the force's axial part below ``entry_axial_ratio``
        of it); on the funnel the force also pushes back along the axis. Contacts of the
        current phase's kind reset the count; no contact leaves it as it is.
        """
        if not in_contact:
            return False
        in_bore = abs(float(np.dot(f, self.axis))) < self.parameters.entry_axial_ratio * magnitude
        self._entry_time = self._entry_time + dt if in_bore == towards_bore else 0.0
        if self._entry_time < self.parameters.entry_dwell_s:
            return False
        self._entry_time = 0.0
        return True

    def _advance_phase(self, dt, f, magnitude, in_contact):
        p = self.parameters
        if self.phase.inserting:
            if magnitude > p.max_force_n:
                self.abort(f'force {magnitude:.1f} N above {p.max_force_n:g} N')
                return
            if self.phase is not Phase.ENTRY and self._travel > p.max_travel_m:
                self.abort(f'no hole within {p.max_travel_m:g} m')
                return
        if self.phase is Phase.APPROACH and in_contact:
            self.phase, self.reason = Phase.FOLLOWING, 'contact'
        elif self.phase is Phase.FOLLOWING:
            if self._since_contact > p.contact_timeout_s:
                self.abort(f'contact lost for {p.contact_timeout_s:g} s')
                return
            if self._bore_evidence(dt, f, magnitude, in_contact, towards_bore=True):
                self.phase, self.reason = Phase.ENTRY, 'in the bore'
                self._mark = self._travel
        elif self.phase is Phase.ENTRY:
            if self._bore_evidence(dt, f, magnitude, in_contact, towards_bore=False):
                self.phase, self.reason = Phase.FOLLOWING, 'pushed back along the axis again'
            elif self._travel - self._mark >= p.insertion_depth_m:
                self.phase, self.reason = Phase.DONE, 'inserted'
        elif self.phase is Phase.BACKING_OFF and \
                self._mark - self._travel >= p.backoff_distance_m:
            self.phase = Phase.ABORTED

    def _velocity(self, f, in_contact, hold):
        p = self.parameters
        if self.phase is Phase.BACKING_OFF:
            return -p.backoff_speed_mps * self.axis
        if hold or not self.phase.inserting:
            return np.zeros(3)
        if self.phase is Phase.ENTRY:
            across = f - float(np.dot(f, self.axis)) * self.axis
            return p.insert_speed_mps * self.axis + p.entry_gain_mps_per_n * across
        if p.law == 'linear':
            return self.linear.velocity(f)
        return normal_tangent_velocity(f if in_contact else np.zeros(3), self.normal, self.axis, p)
