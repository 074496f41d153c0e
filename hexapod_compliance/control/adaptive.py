# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Seraji-Colbaugh indirect adaptive estimate of the ground (rig paper eq. 6 and 9).

The ground is modelled as a spring ``F = k_e (x - x_e)``, x the foot coordinate along the contact
normal measured from the leg mount downward (m). With ``f_hat = k_e_hat (x - x_e_hat)``::

    dk_e_hat/dt = -xi x (f_hat - F)
    dx_e_hat/dt =  xi (f_hat - F) / k_e_hat * (x x_e_hat + beta)

This is the gradient estimator ``d theta/dt = -xi W phi (phi^T theta - F)`` on
``theta = (k_e, p = k_e x_e)`` with regressor ``phi = (x, -1)`` and ``W = diag(1, beta)``. Over one
control period, with x and F held, the fit error then decays as ``exp(-xi Ts (x^2 + beta))``;
:meth:`GroundEstimator.update` takes that exact step, so the discrete law is stable for any xi
(the forward-Euler step, the paper's literal discretisation and ``step='euler'`` here, would need
``Ts xi (x^2 + beta) < 2``). The reference that tracks F_r::

    x_r = x_e_hat + F_r / k_eq_hat,    k_eq_hat = k_e_hat k_d / (k_e_hat + k_d)
"""

import math

ESTIMATOR_STEPS = ('exact', 'euler')
"""How :meth:`GroundEstimator.update` steps the law over a period: see the module docstring."""


class GroundEstimator:
    """
    Online estimate of ground stiffness ``k_e`` (N/m) and location ``x_e`` (m).

    Parameters
    ----------
    k_e0 : float
        Initial stiffness estimate (N/m); Table 3's 10000 read in SI.
    beta : float
        Ratio xi2 / xi1 of the two adaptation gains (m^2).
    k_e_bounds : (float, float)
        The estimate stays inside these positive bounds (N/m).
    x_e_bounds : (float, float)
        The location estimate stays inside these bounds (m along the normal from the mount).
    step : str
        ``exact`` (the error decays by ``exp(-xi Ts (x^2 + beta))``) or ``euler``.

    """

    def __init__(self, k_e0=1.0e4, beta=1.0, k_e_bounds=(50.0, 1.0e7), x_e_bounds=(-0.1, 0.5),
                 step='exact'):
        self.configure(k_e0, beta, k_e_bounds, x_e_bounds, step)
        self.k_e_hat = self.k_e0
        self.x_e_hat = 0.0

    def configure(self, k_e0, beta, k_e_bounds, x_e_bounds, step='exact'):
        """Set the estimator's constants; the current estimates are kept (clamped)."""
        if step not in ESTIMATOR_STEPS:
            raise ValueError(f'estimator step must be one of {ESTIMATOR_STEPS}, got {step!r}')
        k_min, k_max = (float(v) for v in k_e_bounds)
        x_min, x_max = (float(v) for v in x_e_bounds)
        if not (math.isfinite(k_max) and 0.0 < k_min < k_max):
            raise ValueError(f'k_e bounds must satisfy 0 < min < max, got {k_e_bounds}')
        if not (math.isfinite(x_min) and math.isfinite(x_max) and x_min < x_max):
            raise ValueError(f'x_e bounds must satisfy min < max, got {x_e_bounds}')
        if not k_min <= k_e0 <= k_max:
            raise ValueError(f'k_e0 = {k_e0} N/m lies outside its bounds {k_e_bounds}')
        if not (math.isfinite(beta) and beta > 0.0):
            raise ValueError(f'beta must be positive, got {beta}')
        self.k_e0, self.beta, self.exact = float(k_e0), float(beta), step == 'exact'

        self.k_e_bounds, self.x_e_bounds = (k_min, k_max), (x_min, x_max)
        if hasattr(self, 'k_e_hat'):
            self.k_e_hat = min(k_max, max(k_min, self.k_e_hat))
            self.x_e_hat = min(x_max, max(x_min, self.x_e_hat))

    def reset(self, x_e_hat, k_e_hat=None):
        """Restart at ground location ``x_e_hat`` (m), e.g. the foot position at touchdown."""
        if k_e_hat is not None:
            self.k_e_hat = min(self.k_e_bounds[1], max(self.k_e_bounds[0], float(k_e_hat)))
        self.x_e_hat = min(self.x_e_bounds[1], max(self.x_e_bounds[0], float(x_e_hat)))

    def predicted_force(self, x):
        """Model force ``f_hat = k_e_hat (x - x_e_hat)`` (N) at foot coordinate ``x`` (m)."""
        return self.k_e_hat * (x - self.x_e_hat)

    def update(self, dt, x, force, xi):
        """
        One step of the adaptive law over ``dt`` (s) with ``x``, ``force`` held (exact or Euler).

        Returns the fit error ``f_hat - F`` (N) before the step.
        """
        error = self.predicted_force(x) - force
        regressor_norm = x * x + self.beta
        shrink = -math.expm1(-xi * dt * regressor_norm) / regressor_norm if self.exact \
            else xi * dt
        k_e = self.k_e_hat - shrink * x * error
        p = self.k_e_hat * self.x_e_hat + shrink * self.beta * error
        fitted_force = k_e * x - p
        k_min, k_max = self.k_e_bounds
        if not k_min <= k_e <= k_max:
            k_e = min(k_max, max(k_min, k_e))
        # Keep the fit at the current x when k_e is projected onto its bounds.
        x_e = x - fitted_force / k_e
        self.k_e_hat = k_e
        self.x_e_hat = min(self.x_e_bounds[1], max(self.x_e_bounds[0], x_e))
        return error

    def equivalent_stiffness(self, k_d):
        """``k_eq_hat = k_e_hat k_d / (k_e_hat + k_d)`` (N/m)."""
        return self.k_e_hat * k_d / (self.k_e_hat + k_d)

    def reference(self, desired_force, k_d):
        """Position reference ``x_r = x_e_hat + F_r / k_eq_hat`` (m) that yields F_r."""
        return self.x_e_hat + desired_force / self.equivalent_stiffness(k_d)
