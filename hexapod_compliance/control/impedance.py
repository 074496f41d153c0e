# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Position-based impedance per Cartesian axis (rig paper eq. 3).

``m_d (x'' - x_r'') + b_d (x' - x_r') + k_d (x - x_r) = -F``, F the environment's reaction
against positive displacement (for the contact normal: compression, x downward). The filter
integrates the deviation ``e = x_c - x_r`` and returns ``x_c = x_r + e``.

Discretisation: backward (implicit) Euler in which the force at the end of the step is predicted
from the contact stiffness K (``F(k+1) = F(k) + K (x_c(k+1) - x(k))``, x where F(k) was read:
the last command by default, or a measured position)::

    v(k+1) = [m v(k) - Ts (F(k) + K (x_r + e(k) - x(k)) + k_d e(k))] / (m + Ts b + Ts^2 (k_d + K))
    e(k+1) = e(k) + Ts v(k+1)

With K = 0 the closed loop on a spring k_e is stable for ``k_e < 4 m / Ts^2 + 2 b / Ts + k_d``
(70 kN/m at 100 Hz with Table 3 gains); with K the bound becomes
``k_e < 2 K + 4 m / Ts^2 + 2 b / Ts + k_d``, so a stiffness estimate of at least half the real one
keeps any ground stable at any rate.
"""

import math

import numpy as np


class ImpedanceFilter:
    """
    Second-order target impedance on ``axes`` independent axes.

    Parameters
    ----------
    m_d, b_d, k_d : float or array_like, shape (axes,)
        Target inertia (kg), damping (N s/m) and stiffness (N/m).
    axes : int

    """

    def __init__(self, m_d=1.0, b_d=150.0, k_d=200.0, axes=1):
        self.axes = int(axes)
        self.configure(m_d, b_d, k_d)
        self.deviation = np.zeros(self.axes)
        self.velocity = np.zeros(self.axes)
        self.command = None

    def configure(self, m_d, b_d, k_d):
        """Set the target impedance; the filter state is kept (continuous command)."""
        gains = [np.broadcast_to(np.asarray(v, dtype=float), (self.axes,)).copy()
                 for v in (m_d, b_d, k_d)]
        for name, value in zip(('m_d', 'b_d', 'k_d'), gains):
            if not np.all(np.isfinite(value)) or np.any(value <= 0.0):
                raise ValueError(f'{name} must be positive and finite, got {value.tolist()}')
        self.m_d, self.b_d, self.k_d = gains

    def reset(self, deviation=0.0, velocity=0.0):
        """Set the state ``e = x_c - x_r`` (m) and its rate (m/s)."""
        self.deviation[:] = deviation
        self.velocity[:] = velocity
        self.command = None

    def update(self, dt, force, reference, measured=None, contact_stiffness=0.0,
               retreat_stiffness=None):
        """
        Advance one control period and return the position command ``x_c = x_r + e`` (m).

        Parameters
        ----------
        dt : float
            Control period (s).
        force : array_like, shape (axes,)
            Measured reaction F (N), positive against positive displacement.
        reference : array_like, shape (axes,)
            Position reference x_r for the end of this step (m).
        measured : array_like, shape (axes,), optional
            Measured position at which ``force`` was read (m); defaults to the last command.
        contact_stiffness : float or array_like
            Stiffness K (N/m) used to predict the force at the end of the step; 0 in free space.
        retreat_stiffness : float or array_like, optional
            Stiffness for a step that moves back (``x_c < x``): ground that yields while it is
            pressed (sand) is stiff when it is unloaded. The step is piecewise linear: solved
            with K, and again with this stiffness if it retreats; when neither fits (the
            press solution retreats, the retreat solution presses), the command stays at x.

        """
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f'dt must be a positive period, got {dt}')
        x_r = np.asarray(reference, dtype=float)
        f = np.asarray(force, dtype=float)
        e = self.deviation
        if measured is None:
            measured = x_r + e if self.command is None else self.command
        measured = np.asarray(measured, dtype=float)
        velocity = self._step(f, dt, x_r, measured, np.asarray(contact_stiffness, dtype=float))
        if retreat_stiffness is not None:
            retreating = x_r + e + dt * velocity < measured
            if np.any(retreating):
                stiff = self._step(f, dt, x_r, measured,
                                   np.asarray(retreat_stiffness, dtype=float))
                still = (x_r + e + dt * stiff >= measured) & retreating
                hold = (measured - x_r - e) / dt
                velocity = np.where(retreating, np.where(still, hold, stiff), velocity)
        self.velocity = velocity
        self.deviation = e + dt * self.velocity
        self.command = x_r + self.deviation
        return self.command

    def _step(self, f, dt, x_r, measured, k_c):
        """Velocity at the end of the step for contact stiffness ``k_c`` (see module doc)."""
        e = self.deviation
        predicted_offset = x_r + e - measured
        numerator = self.m_d * self.velocity - dt * (f + k_c * predicted_offset + self.k_d * e)
        denominator = self.m_d + dt * self.b_d + dt * dt * (self.k_d + k_c)
        return numerator / denominator
