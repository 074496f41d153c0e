# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Ground models at one foot: normal reaction from the foot's penetration (numpy only).

* :class:`ElasticSoil` -- hard or soft (foam-like) ground, a linear spring with damping.
* :class:`PlasticSoil` -- sand: Bekker loading curve ``p = (k_c / b + k_phi) z^n`` with
  irreversible sinkage. Below the largest load seen so far the foot meets a stiff elastic
  support; the sinkage grows only when the load exceeds its previous maximum.

Penetration z is measured from the undisturbed surface downward (m); the reaction is the
compressive normal force (N, >= 0).
"""

import math


class ElasticSoil:
    """``F = max(0, k z + c dz/dt)`` for ``z > 0``: ground that gives way and springs back."""

    def __init__(self, stiffness, damping=0.0):
        if not (math.isfinite(stiffness) and stiffness > 0.0):
            raise ValueError(f'stiffness must be positive, got {stiffness}')
        if not (math.isfinite(damping) and damping >= 0.0):
            raise ValueError(f'damping must be non-negative, got {damping}')
        self.stiffness = float(stiffness)
        self.damping = float(damping)

    def reset(self):
        """Elastic ground keeps no history."""

    def reaction(self, penetration, rate=0.0):
        """Return the normal force (N) at ``penetration`` (m) moving at ``rate`` (m/s, inward)."""
        if penetration <= 0.0:
            return 0.0
        return max(0.0, self.stiffness * penetration + self.damping * rate)


class PlasticSoil:
    """
    Elastic-plastic soil whose yield load follows a Bekker curve.

    The foot compresses an elastic layer of stiffness ``unloading_stiffness`` on top of the
    permanent sinkage s. Where ``k_u (z - s)`` would exceed the virgin loading curve
    ``F_v(z) = area (k_c / b + k_phi) z^n``, the soil yields: the force is ``F_v(z)``, s grows to
    ``z - F_v(z) / k_u``. Dry sand (defaults): n = 1.1, k_c = 0.99 kN/m^(n+1),
    k_phi = 1528 kN/m^(n+2), a 30 cm^2 foot (b its radius): about 36 mm sinkage at 120 N.
    """

    def __init__(self, k_c=0.99e3, k_phi=1528.0e3, exponent=1.1, foot_area=30.0e-4,
                 foot_width=None, unloading_stiffness=1.0e5, damping=0.0):
        for name, value in (('k_phi', k_phi), ('exponent', exponent), ('foot_area', foot_area),
                            ('unloading_stiffness', unloading_stiffness)):
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'{name} must be positive, got {value}')
        if not (math.isfinite(k_c) and k_c >= 0.0):
            raise ValueError(f'k_c must be non-negative, got {k_c}')
        width = math.sqrt(foot_area / math.pi) if foot_width is None else float(foot_width)
        self.modulus = foot_area * (k_c / width + k_phi)
        self.exponent = float(exponent)
        self.unloading_stiffness = float(unloading_stiffness)
        self.damping = float(damping)
        self.sinkage = 0.0

    def reset(self):
        """Undisturbed soil: no permanent sinkage."""
        self.sinkage = 0.0

    def virgin_load(self, penetration):
        """Return the load (N) on the virgin loading curve at ``penetration`` (m)."""
        return self.modulus * max(penetration, 0.0) ** self.exponent

    def sinkage_at_load(self, load):
        """Return the penetration (m) at which the virgin curve carries ``load`` (N)."""
        return (max(load, 0.0) / self.modulus) ** (1.0 / self.exponent)

    def reaction(self, penetration, rate=0.0):
        """Return the normal force (N) at ``penetration`` (m); sink further on a new maximum."""
        elastic = self.unloading_stiffness * (penetration - self.sinkage)
        if elastic <= 0.0:
            return 0.0
        yield_load = self.virgin_load(penetration)
        if elastic > yield_load:
            self.sinkage = penetration - yield_load / self.unloading_stiffness
            elastic = yield_load
        return max(0.0, elastic + self.damping * rate)
