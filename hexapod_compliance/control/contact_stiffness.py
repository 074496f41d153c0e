# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
The stiffness a foot meets while it presses into the ground or unloads it, from force and travel.

Over the last ``window`` samples of the normal force F and the measured foot coordinate x (m,
along the contact normal, into the ground), with ``d = +1`` for pressing and ``d = -1`` for
unloading::

    k = (F(k) - F(k - window)) / (x(k) - x(k - window))

within ``[k_min, k_max]``, when the foot has travelled at least ``min_travel`` in direction d
(travel without a force change, as when both feet of the rig lift the body, is ``k_min``);
otherwise (no measurable travel, or travel the other way) the ground counts as the stiffest
one assumed, ``k_max``: stiff until shown soft. A foot that turns back by more than half of
``min_travel`` forgets what it saw: reloading sand below its largest load meets the stiff
elastic branch, and so does unloading it. The force impedance predicts the force of its next
step with them (:mod:`hexapod_compliance.control.force_tracking`,
:mod:`hexapod_compliance.control.impedance`): on ground that yields (fresh sand, foam) the foot
then presses at the ground's pace instead of the stiff ground's; under active compliance, on
ground that gives back as it is unloaded (foam), it retreats at that pace too, while sand shows
its stiff elastic branch and is unloaded as stiff ground is.
"""

from collections import deque
import math

PRESSING = 1.0
"""Direction of :class:`SecantStiffness` that observes a foot pressing into the ground."""
UNLOADING = -1.0
"""Direction of :class:`SecantStiffness` that observes a foot coming back out of it."""


class SecantStiffness:
    """
    Observer of the pressing or the unloading stiffness (see module docstring).

    Parameters
    ----------
    k_max, k_min : float
        Bounds of the observed stiffness (N/m); ``k_max`` also stands for "not shown soft".
    window : int
        Samples between the two ends of the secant (a few times the force filter's delay).
    min_travel : float
        Travel (m) below which the secant is not trusted.
    direction : float
        :data:`PRESSING` or :data:`UNLOADING`.

    """

    def __init__(self, k_max=2.0e5, k_min=2.0e3, window=10, min_travel=1.0e-4,
                 direction=PRESSING):
        if direction not in (PRESSING, UNLOADING):
            raise ValueError(f'direction must be PRESSING or UNLOADING, got {direction}')
        self.direction = direction
        self.configure(k_max, k_min, window, min_travel)
        self.reset()

    def configure(self, k_max, k_min, window, min_travel):
        """Set the observer's constants (ValueError when invalid); the history is kept."""
        if not (math.isfinite(k_max) and 0.0 < k_min <= k_max):
            raise ValueError(f'need 0 < k_min <= k_max, got k_min={k_min}, k_max={k_max}')
        if int(window) < 1 or not (math.isfinite(min_travel) and min_travel > 0.0):
            raise ValueError(f'need window >= 1 and min_travel > 0, got {window}, {min_travel}')
        self.k_max, self.k_min = float(k_max), float(k_min)
        self.window, self.min_travel = int(window), float(min_travel)
        history = getattr(self, 'history', ())
        self.history = deque(history, maxlen=self.window + 1)

    def reset(self):
        """Forget the samples (e.g. at touchdown): the ground is stiff until shown soft."""
        self.history = deque(maxlen=self.window + 1)
        self.stiffness = self.k_max

    def update(self, x, force):
        """Add one sample (m, N) and return the observed stiffness (N/m)."""
        d = self.direction
        if self.history and d * x < max(d * h[0] for h in self.history) - self.min_travel / 2.0:
            # The foot turned back: it goes up the ground's stiff elastic branch (sand), so it
            # is stiff again until shown soft anew.
            self.history.clear()
        self.history.append((float(x), float(force)))
        self.stiffness = self.k_max
        if len(self.history) == self.history.maxlen:
            x_old, f_old = self.history[0]
            travel, change = d * (x - x_old), d * (force - f_old)
            if travel >= self.min_travel:
                self.stiffness = min(self.k_max, max(self.k_min, change / travel))
        return self.stiffness
