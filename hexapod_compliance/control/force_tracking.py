# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Per-leg force tracking: impedance + adaptive ground estimate + fuzzy-tuned adaptation gain.

Along the contact normal n (default: straight down, -z of the mount frame) the foot coordinate is
``x = n . p`` (m, downward from the mount) and the force ``F = -n . f`` (N, compression), f the
ground reaction on the foot in the mount frame. Per cycle, in contact:

* ``fuzzy_adaptive``: ``xi`` from :class:`~hexapod_compliance.control.fuzzy.FuzzyTuner`
  (``devF = F_r - F``, ``incF = F(k) - F(k-1)``); ``adaptive``: ``xi = xi0``;
* the ground estimate (:class:`~hexapod_compliance.control.adaptive.GroundEstimator`) adapts and
  gives ``x_r = x_e_hat + F_r / k_eq_hat``;
* the impedance (:class:`~hexapod_compliance.control.impedance.ImpedanceFilter`, contact
  stiffness k_e_hat) gives ``x_c = x_r + e``.

* ``active_compliance`` (hexapod paper eq. 3-4,
  :mod:`~hexapod_compliance.control.active_compliance`): no force tracking estimate; the
  impedance is eq. 3's first-order compliance (stiffness ``1 / compliance_m_per_n``, damping
  ``compliance_time_s / compliance_m_per_n``) about ``x_r = x_p + Lambda F_r``, x_p the
  reference foot position, which the gait has already lowered by the expected sinkage s_p.
  Its retreats are predicted with the stiffness the foot has been seen to unload
  (:mod:`~hexapod_compliance.control.contact_stiffness`), so that a leg on foam gives up its
  load as fast as the next one takes it; the other modes predict every retreat as stiff.

For a swing leg, before a stance leg's first touchdown, and in ``open_loop``, x_r is the
reference foot position along n; a stance leg that loses contact keeps its x_r and so pushes
down to find the ground again. ``open_loop`` has no force feedback (the impedance sees zero
force), so the foot follows the reference. Tangential components of the command follow the
reference. The estimator also runs in ``open_loop`` (it only observes) so that a switch to an
adaptive mode starts from a warm estimate. At touchdown x_e_hat starts at the foot position and
xi at xi0. Whenever a mode or gain change moves x_r, the impedance deviation absorbs the jump
(bumpless transfer): the command stays continuous and relaxes to its new value with the
impedance dynamics.

The impedance's implicit step predicts the force with the stiffness k_e_hat from the last
command (not the measured position, so a servo that sags under load does not ratchet the leg
shorter cycle by cycle), which makes each cycle a Newton step on the force error: the error
shrinks by about ``k_e / k_e_hat`` per cycle, and the loop oscillates when the ground is more
than about twice as stiff as k_e_hat (less with the sensor filter's lag). k_e_hat should
therefore start at or above the stiffest ground the foot will meet
(:attr:`ForceTrackingConfig.k_e0`).
"""

from dataclasses import dataclass, replace
import math

from hexapod_compliance.bounds import bounded, check_bounds, ParameterSet
from hexapod_compliance.control.active_compliance import compliance_reference
from hexapod_compliance.control.adaptive import ESTIMATOR_STEPS, GroundEstimator
from hexapod_compliance.control.contact_stiffness import PRESSING, SecantStiffness, UNLOADING
from hexapod_compliance.control.fuzzy import (
    force_deviation, FuzzyTuner, XI_UPDATE_FORMS, XiSchedule)
from hexapod_compliance.control.impedance import ImpedanceFilter
import numpy as np

MODES = ('open_loop', 'adaptive', 'fuzzy_adaptive', 'active_compliance')
PRESSING_STIFFNESS = ('observed', 'fixed')
REFERENCE_FORMS = ('setpoint', 'trajectory')
GROUND_STARTS = ('touchdown', 'nominal')
"""Where x_e_hat starts a stance: the foot's position at touchdown, or ``nominal_ground_m``."""
STATE_LABELS = ('k_e_hat', 'x_e_hat', 'xi', 'x_r', 'f_error')
"""Layout of :meth:`ForceTrackingController.state` and of a row of ``/impedance/state``."""
TOUCHDOWN_MEMORY_S = 0.2
"""A contact seen this long (s) before the gait's stance flag arrives is the stance's touchdown.

The gait lands a foot on the contact it sees and says so a message later; a light touch on sand
can be over by then. Without this memory the controller took the stance for one before its
touchdown and followed the reference just above the ground, never pressing: a restarted gait
waited for that foot for ever (a fault campaign failure)."""


@dataclass(frozen=True)
class ForceTrackingConfig(ParameterSet):
    """
    Gains of one leg's force tracking, SI units (rig paper Table 3 by default).

    These fields are the one source of the defaults (the node's parameters and the scenario
    files take them from here). Table 3 gives x_e_hat(0) = 2000 and k_e_hat(0) = 10000 without
    units. No SI reading of 2000 fits a ground location, so x_e_hat starts at the foot's
    position at touchdown. k_e0 is Table 3's 10000 read as N/m: the impedance's implicit step
    predicts the force with the stiffness the foot is seen to press into
    (``pressing_stiffness``), not with k_e_hat, so a k_e_hat below the ground's stiffness no
    longer makes the loop oscillate (it did on hard ground and on sand's stiff unloading branch
    before that observer, when the default was 2e5 N/m). The paper's literal readings are
    choices here, for the studies: ``estimator_step: euler`` (the forward-Euler step of the
    law) and ``ground_start: nominal`` (x_e_hat starts every stance at ``nominal_ground_m``:
    0.2 m, where the rig's feet touch hard ground, 0.199-0.200 m measured).
    """

    mode: str = 'fuzzy_adaptive'
    m_d: float = bounded(1.0, 0.001, 100.0)
    b_d: float = bounded(150.0, 0.001, 100000.0)
    k_d: float = bounded(200.0, 0.001, 1000000.0)
    beta: float = bounded(1.0, 1e-06, 1000.0)
    xi0: float = bounded(80.0, 0.001, 100000.0)
    xi_min: float = bounded(10.0, 0.001, 100000.0)
    xi_max: float = bounded(400.0, 0.001, 100000.0)
    xi_update: str = 'incremental'
    k_e0: float = bounded(1.0e4, 1.0, 100000000.0)
    contact_stiffness: float = 2.0e5
    pressing_stiffness: str = 'observed'
    stiffness_margin: float = 4.0
    pressing_stiffness_min: float = 2.0e3
    pressing_window_s: float = 0.1
    pressing_travel_m: float = 1.0e-4
    reference_form: str = 'setpoint'
    estimator_step: str = 'exact'
    ground_start: str = 'touchdown'
    nominal_ground_m: float = bounded(0.2, -1.0, 1.0)
    search_speed_mps: float = 0.02
    compliance_m_per_n: float = bounded(2.0e-4, 1e-06, 0.1)
    compliance_time_s: float = bounded(0.08, 0.001, 5.0)
    k_e_min: float = bounded(50.0, 1.0, 100000000.0)
    k_e_max: float = bounded(1.0e7, 1.0, 1000000000.0)
    x_e_min: float = bounded(-0.1, -1.0, 1.0)
    x_e_max: float = bounded(0.5, -1.0, 1.0)
    gamma_dev_f: float = bounded(50.0, 0.001, 10000.0)
    gamma_inc_f: float = bounded(0.4, 0.0001, 1000.0)
    gamma_delta_xi: float = bounded(5.0, 0.0001, 10000.0)

    def validated(self):
        """Return self, or raise :class:`ValueError` saying which field is invalid and why."""
        if self.mode not in MODES:
            raise ValueError(f'mode must be one of {MODES}, got {self.mode!r}')
        if self.pressing_stiffness not in PRESSING_STIFFNESS:
            raise ValueError(f'pressing_stiffness must be one of {PRESSING_STIFFNESS}, got '
                             f'{self.pressing_stiffness!r}')
        if self.reference_form not in REFERENCE_FORMS:
            raise ValueError(f'reference_form must be one of {REFERENCE_FORMS}, got '
                             f'{self.reference_form!r}')
        for name, choices in (('estimator_step', ESTIMATOR_STEPS),
                              ('ground_start', GROUND_STARTS)):
            if getattr(self, name) not in choices:
                raise ValueError(f'{name} must be one of {choices}, got {getattr(self, name)!r}')
        if self.xi_update not in XI_UPDATE_FORMS:
            raise ValueError(f'xi_update must be one of {XI_UPDATE_FORMS}, got {self.xi_update!r}')
        check_bounds(self)
        for name in ('contact_stiffness', 'stiffness_margin', 'pressing_stiffness_min',
                     'pressing_window_s', 'pressing_travel_m', 'search_speed_mps'):
            if getattr(self, name) <= 0.0:
                raise ValueError(f'{name} must be positive, got {getattr(self, name)}')
        if not self.xi_min <= self.xi0 <= self.xi_max:
            raise ValueError(f'xi0 = {self.xi0} must lie in [xi_min, xi_max] = '
                             f'[{self.xi_min}, {self.xi_max}] (change xi_min or xi_max with it)')
        if not self.k_e_min <= self.k_e0 <= self.k_e_max:
            raise ValueError(f'k_e0 = {self.k_e0} N/m must lie in [k_e_min, k_e_max] = '
                             f'[{self.k_e_min}, {self.k_e_max}]')
        if not self.x_e_min < self.x_e_max:
            raise ValueError(
                f'x_e_min = {self.x_e_min} m must be below x_e_max = {self.x_e_max} m')
        return self


class ForceTrackingController:
    """
    One leg's force tracking along the contact normal.

    Parameters
    ----------
    config : ForceTrackingConfig
    normal : array_like, shape (3,)
        Unit contact normal pointing into the ground, in the mount frame.

    """

    def __init__(self, config=None, normal=(0.0, 0.0, -1.0)):
        n = np.asarray(normal, dtype=float)
        if n.shape != (3,) or not np.isfinite(n).all() or np.linalg.norm(n) < 1e-9:
            raise ValueError(f'normal must be a non-zero 3-vector, got {normal}')
        self.normal = n / np.linalg.norm(n)
        self.config = ForceTrackingConfig() if config is None else config.validated()
        c = self.config
        self.impedance = ImpedanceFilter(*self._impedance_gains(c))
        self.estimator = GroundEstimator(c.k_e0, c.beta, (c.k_e_min, c.k_e_max),
                                         (c.x_e_min, c.x_e_max), c.estimator_step)
        self.tuner = FuzzyTuner(c.gamma_dev_f, c.gamma_inc_f, c.gamma_delta_xi)
        self.xi_schedule = XiSchedule(c.xi0, c.xi_min, c.xi_max, c.xi_update)
        self.pressing, self.unloading = (
            SecantStiffness(c.contact_stiffness, min(c.pressing_stiffness_min,
                                                     c.contact_stiffness),
                            min_travel=c.pressing_travel_m, direction=direction)
            for direction in (PRESSING, UNLOADING))
        self.reset()

    def reset(self, x_e_hat=None, k_e_hat=None):
        """
        Forget the history; optionally preset the ground estimate (m, N/m).

        With ``x_e_hat`` given the next update is treated as already in contact (no touchdown
        re-initialisation), which lets a test start from a wrong estimate.
        """
        self.impedance.reset()
        self.xi_schedule.reset()
        self.pressing.reset()
        self.unloading.reset()
        self.estimator.reset(0.0 if x_e_hat is None else x_e_hat,
                             self.config.k_e0 if k_e_hat is None else k_e_hat)
        self._estimate_valid = x_e_hat is not None
        self._last_force = None
        self._since_contact_s = math.inf
        self._x_r = None
        self._f_error = 0.0
        self._depth = None
        self._source = None
        self._reconfigured = False

    def configure(self, **changes):
        """
        Change mode or gains at run time (names of :class:`ForceTrackingConfig`).

        The new configuration is validated as a whole before anything changes, so a bad value
        raises :class:`ValueError` and the old configuration stays. The next command continues
        from the last one (bumpless transfer).
        """
        new = replace(self.config, **changes).validated()
        self.config = new
        self.impedance.configure(*self._impedance_gains(new))
        self.estimator.configure(new.k_e0, new.beta, (new.k_e_min, new.k_e_max),
                                 (new.x_e_min, new.x_e_max), new.estimator_step)
        self.tuner.set_gains(new.gamma_dev_f, new.gamma_inc_f, new.gamma_delta_xi)
        self.xi_schedule.configure(new.xi0, new.xi_min, new.xi_max, new.xi_update)
        for observer in (self.pressing, self.unloading):
            observer.configure(new.contact_stiffness,
                               min(new.pressing_stiffness_min, new.contact_stiffness),
                               observer.window, new.pressing_travel_m)
        self._reconfigured = True

    @staticmethod
    def _impedance_gains(config):
        """``(m, b, k)`` of the impedance: eq. 3's compliance in ``active_compliance``."""
        if config.mode == 'active_compliance':
            stiffness = 1.0 / config.compliance_m_per_n
            return config.m_d, config.compliance_time_s * stiffness, stiffness
        return config.m_d, config.b_d, config.k_d

    def update(self, dt, force, in_contact, foot_position, reference_position, desired_force,
               stance=True):
        """
        One control cycle; returns the foot position command (m, mount frame), shape (3,).

        Parameters
        ----------
        dt : float
            Control period (s).
        force : array_like, shape (3,)
            Filtered ground reaction on the foot (N, mount frame, +z: ground pushes up).
        in_contact : bool
            Contact flag from the contact detector.
        foot_position, reference_position : array_like, shape (3,)
            Measured and reference foot positions (m, mount frame).
        desired_force : float
            Desired normal force F_r (N, compression positive).
        stance : bool
            The gait's stance flag. A stance leg tracks F_r from its first touchdown on (a
            contact in stance, or one at most :data:`TOUCHDOWN_MEMORY_S` before it), and
            keeps pushing towards the ground estimate when contact is lost (it searches for
            the ground instead of lifting); a swing leg follows its reference.

        Raises :class:`ValueError` on non-finite input, before any state changes.

        """
        c = self.config
        n = self.normal
        f = -float(np.dot(n, force))
        reference = np.asarray(reference_position, dtype=float)
        x = float(np.dot(n, foot_position))
        x_reference = float(np.dot(n, reference))
        if not all(math.isfinite(v) for v in (f, x, x_reference, desired_force)) or \
                not (math.isfinite(dt) and dt > 0.0):
            raise ValueError('force tracking needs finite force, positions and F_r, and dt > 0')
        increment = 0.0 if self._last_force is None else f - self._last_force
        self._last_force = f
        self._since_contact_s = 0.0 if in_contact else self._since_contact_s + dt
        if not stance:
            self._estimate_valid = False
        # The stance's first contact (not a bounce), or one just before the stance flag came.
        first_contact = stance and not self._estimate_valid and \
            self._since_contact_s <= TOUCHDOWN_MEMORY_S
        if first_contact:
            self._estimate_valid = True
            self.estimator.reset(x if c.ground_start == 'touchdown' else c.nominal_ground_m)
            self.xi_schedule.reset()
            self.pressing.reset()
            self.unloading.reset()
        if in_contact and stance:
            window = max(1, round(c.pressing_window_s / dt))
            for observer in (self.pressing, self.unloading):
                if window != observer.window:
                    observer.configure(observer.k_max, observer.k_min, window,
                                       observer.min_travel)
                observer.update(x, f)
            if c.mode == 'fuzzy_adaptive':
                deviation = force_deviation(desired_force, f, in_contact)
                self.xi_schedule.update(self.tuner.delta_xi(deviation, increment))
            self.estimator.update(dt, x, f, self.xi)
        self._f_error = desired_force - f if stance and self._estimate_valid else 0.0
        force_tracking = stance and self._estimate_valid and c.mode != 'open_loop'
        if not force_tracking:
            source, x_r = 'reference', x_reference
        elif c.mode == 'active_compliance':
            source = 'compliance'
            x_r = compliance_reference(x_reference, c.compliance_m_per_n, desired_force)
        else:
            source, x_r = 'estimate', self.estimator.reference(desired_force, c.k_d)
        if self._depth is None or (first_contact and c.mode != 'open_loop'):
            self.impedance.reset(x - x_r)          # at touchdown the foot stops where it is
        elif source != self._source or self._reconfigured or \
                (force_tracking and c.reference_form == 'setpoint'):
            self.impedance.reset(self._depth - x_r, self.impedance.velocity[0])
        if force_tracking and not in_contact:
            # Contact lost in stance: search down at a bounded speed, not with the pull of
            # the impedance towards x_r (which lies F_r / k_d below the ground): no slam.
            depth = self._depth + c.search_speed_mps * dt
            self.impedance.reset(depth - x_r, c.search_speed_mps)
        elif c.mode == 'open_loop':
            # No force feedback: a deviation left by a switch decays as in free space.
            depth = float(self.impedance.update(dt, [0.0], [x_r])[0])
        else:
            depth = float(self.impedance.update(dt, [f], [x_r], **self._contact_model(
                in_contact and stance))[0])
        self._source = source
        self._reconfigured = False
        self._x_r, self._depth = x_r, depth
        return reference + (depth - x_reference) * n

    def limit(self, achieved_position):
        """
        Anti-windup: the joint limits held the last command at ``achieved_position`` (m, mount).

        The impedance goes on from the normal coordinate the foot can reach, at rest, not from
        the command beyond it: a leg stretched to its reach under a planned sinkage (soft soil)
        that is then asked to unload moves up at once instead of first winding back.
        """
        if self._depth is None:
            return
        self._depth = float(np.dot(self.normal, achieved_position))
        self.impedance.reset(self._depth - self._x_r)

    def _contact_model(self, in_contact):
        """Stiffnesses the impedance step predicts the force with (none in the air)."""
        c = self.config
        if not in_contact:
            return {'contact_stiffness': 0.0}
        if c.pressing_stiffness == 'fixed':
            return {'contact_stiffness': c.contact_stiffness}
        pressing = min(c.contact_stiffness, c.stiffness_margin * self.pressing.stiffness)
        retreat = c.contact_stiffness
        if c.mode == 'active_compliance':
            # Measured: the force-tracking modes on the rig's sand lose accuracy with it (steady
            # error 1.5 -> 2.3 % under sensor spikes), so there every retreat stays stiff.
            retreat = min(retreat, c.stiffness_margin * self.unloading.stiffness)
        return {'contact_stiffness': pressing, 'retreat_stiffness': retreat}

    @property
    def xi(self):
        """Adaptation gain in use: tuned in ``fuzzy_adaptive``, xi0 otherwise."""
        return self.xi_schedule.xi if self.config.mode == 'fuzzy_adaptive' else self.config.xi0

    def state(self):
        """``(k_e_hat, x_e_hat, xi, x_r, f_error)`` in SI units; see :data:`STATE_LABELS`."""
        x_r = math.nan if self._x_r is None else self._x_r
        return np.array([self.estimator.k_e_hat, self.estimator.x_e_hat, self.xi, x_r,
                         self._f_error])
