# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Active compliance with sinkage compensation (hexapod paper eq. 3-4).

With x the foot coordinate along the normal (m, from the mount into the ground), F the normal
force (N, compression) and F_p the planned one, the foot is commanded to::

    x = x_p + s_p - Lambda (F - F_p)                                   (eq. 3)

x_p the planned foot position, Lambda the compliance (m/N) and s_p the sinkage the soil is
expected to give under the planned load (eq. 4)::

    s_p = c_hat F_p,      c_hat = sum z F / sum F^2                    (load-sinkage fit)

z the foot's sinkage (m, the drop of its height in the world since its touchdown) and c_hat
the soil's compliance (m/N), fitted through the origin over the loading samples of the leg's
stances, older ones forgotten (a step on new soil counts most). On ground that gives
``1 / c_hat`` per metre the law settles at ``F = F_p`` with the body at its planned height
whatever the sinkage: the body's clearance above the ground is held. The gait owns the fit
(it knows the body's height, so the sinkage is the foot's, not the leg's extension) and
lowers x_p by s_p (:mod:`hexapod_compliance.locomotion.gait`); the leg's controller runs eq. 3
as a first-order impedance, ``b x' + (x - x_r) / Lambda = -F`` about
``x_r = x_p + Lambda F_p`` (time constant ``b Lambda``), stepped implicitly like the force
impedance (:mod:`hexapod_compliance.control.force_tracking`) so that stiff ground does not
make it oscillate.
"""

import math


def compliance_reference(planned_position, compliance, planned_force):
    """Return ``x_r = x_p + Lambda F_p`` (m): eq. 3's rest point (x_p with s_p in it)."""
    return planned_position + compliance * planned_force


class SinkageEstimator:
    """
    Online load-sinkage fit of one leg's soil (see module docstring).

    Parameters
    ----------
    forgetting : float
        Per-sample factor on the old sums (0.95 at 100 Hz: about 0.2 s of loading remembered,
        so the fit follows the soil under the stance in progress: a foot that steps from foam
        onto sand is not pushed 6 cm into the sand by what the foam taught).
    min_load : float
        Samples below this load (N) are not fitted (contact noise).
    max_sinkage : float
        Bound of the expected sinkage (m): what the leg's reach can compensate (0: none).

    """

    def __init__(self, forgetting=0.95, min_load=2.0, max_sinkage=0.06):
        if not 0.0 < forgetting <= 1.0:
            raise ValueError(f'forgetting must lie in (0, 1], got {forgetting}')
        if not (math.isfinite(min_load) and min_load >= 0.0):
            raise ValueError(f'min_load must be non-negative, got {min_load}')
        if not (math.isfinite(max_sinkage) and max_sinkage >= 0.0):
            raise ValueError(f'max_sinkage must be non-negative, got {max_sinkage}')
        self.forgetting = float(forgetting)
        self.min_load = float(min_load)
        self.max_sinkage = float(max_sinkage)
        self.forget()

    def forget(self):
        """Forget the soil: assume it does not sink (hard ground) until shown otherwise."""
        self._zf = 0.0
        self._ff = 0.0
        self.surface = None

    def touch_down(self, height):
        """Start a stance: the foot met the surface at world ``height`` (m)."""
        self.surface = float(height)

    def lift_off(self):
        """End a stance: the next touchdown meets a new surface."""
        self.surface = None

    def update(self, height, force):
        """Fit one loading sample: the foot at world ``height`` (m) under ``force`` (N)."""
        if self.surface is None or not (math.isfinite(height) and math.isfinite(force)) or \
                force < self.min_load:
            return
        sinkage = max(0.0, self.surface - float(height))
        self._zf = self.forgetting * self._zf + sinkage * force
        self._ff = self.forgetting * self._ff + force * force

    @property
    def compliance(self):
        """Return the fitted soil compliance c_hat (m/N); 0 before any loading."""
        return self._zf / self._ff if self._ff > 0.0 else 0.0

    @property
    def stiffness(self):
        """Return the soil stiffness ``1 / c_hat`` (N/m); inf for ground that has not sunk."""
        c = self.compliance
        return 1.0 / c if c > 0.0 else math.inf

    def expected_sinkage(self, load):
        """Return ``s_p = c_hat F_p`` (m) for the planned ``load`` (N), within the bound."""
        return min(self.max_sinkage, self.compliance * max(0.0, float(load)))
