# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Body accommodation (hexapod paper eq. 5): a body velocity from the force error.

``V_p = G_f (F - F_p)``, G_f diagonal (large across the hole axis and small along it for an
insertion), F the measured force (the tool's, or the sum of the feet's), F_p the programmed
force. The result is limited to ``max_speed`` (m/s) by scaling, so its direction is kept.
"""

import math

import numpy as np


def limit_speed(velocity, max_speed):
    """Return ``velocity`` scaled down to ``|v| <= max_speed``, its direction kept."""
    speed = float(np.linalg.norm(velocity))
    return velocity * (max_speed / speed) if speed > max_speed else velocity


class Accommodation:
    """
    Linear accommodation law.

    Parameters
    ----------
    gains : array_like, shape (3,)
        Diagonal of G_f, (m/s)/N.
    programmed_force : array_like, shape (3,)
        F_p (N).
    max_speed : float
        Limit of |V_p| (m/s).

    """

    def __init__(self, gains=(0.0, 0.0, 0.0), programmed_force=(0.0, 0.0, 0.0), max_speed=0.05):
        self.configure(gains, programmed_force, max_speed)

    def configure(self, gains, programmed_force, max_speed):
        """Set the law's constants; ValueError (nothing changed) if one is invalid."""
        g = np.asarray(gains, dtype=float)
        f_p = np.asarray(programmed_force, dtype=float)
        if g.shape != (3,) or f_p.shape != (3,):
            raise ValueError('gains and programmed_force need 3 values each')
        if not (np.all(np.isfinite(g)) and np.all(g >= 0.0)):
            raise ValueError(f'gains must be finite and non-negative, got {g.tolist()}')
        if not np.all(np.isfinite(f_p)):
            raise ValueError(f'programmed_force must be finite, got {f_p.tolist()}')
        if not (math.isfinite(max_speed) and max_speed >= 0.0):
            raise ValueError(f'max_speed must be non-negative, got {max_speed}')
        self.gains, self.programmed_force, self.max_speed = g, f_p, float(max_speed)

    def velocity(self, force):
        """Return ``V_p = G_f (F - F_p)`` (m/s) for a measured force (N), speed-limited."""
        f = np.asarray(force, dtype=float)
        if f.shape != (3,) or not np.all(np.isfinite(f)):
            raise ValueError(f'force must be 3 finite values, got {f.tolist()}')
        return limit_speed(self.gains * (f - self.programmed_force), self.max_speed)
