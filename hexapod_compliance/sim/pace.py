# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Whether the simulation keeps its pace: the real-time factor over a sliding window. No ROS here.

A machine that cannot keep up makes the simulated robot run slow in wall time: every
``use_sim_time`` node still sees a consistent clock, so nothing else would notice. The factor
is measured over ``window_s`` of wall time; the simulation lags when it stayed below
``threshold`` times the target factor over a whole window.
"""

from collections import deque
import math

LAG_THRESHOLD = 0.95
"""A factor below this share of the target is lagging."""
LAG_WINDOW_S = 5.0
"""Wall seconds over which the factor is measured before a lag is reported."""


class PaceWatch:
    """
    Real-time factor over a sliding window: ``factor = Δt_sim / Δt_wall`` over ``window_s``.

    :meth:`update` takes ``(wall_s, sim_s)`` samples (a report's, a few per second). The
    factor is unknown (NaN) until the samples span the window; the target changing (the
    ``real_time_factor`` parameter) starts the window again, and a target of 0 (as fast as
    possible) never lags.
    """

    def __init__(self, threshold=LAG_THRESHOLD, window_s=LAG_WINDOW_S):
        if not 0.0 < threshold <= 1.0 or window_s <= 0.0:
            raise ValueError(f'threshold {threshold} must be in (0, 1], window {window_s} > 0')
        self.threshold, self.window_s = threshold, window_s
        self.samples = deque()
        self.target = None

    def update(self, wall_s, sim_s, target):
        """Add a sample at ``target`` simulated seconds per wall second; return :meth:`factor`."""
        if target != self.target or (self.samples and wall_s < self.samples[-1][0]):
            self.samples.clear()
            self.target = target
        self.samples.append((wall_s, sim_s))
        while len(self.samples) > 2 and wall_s - self.samples[1][0] >= self.window_s:
            self.samples.popleft()
        return self.factor()

    def factor(self):
        """Return the factor over the last window, NaN before the samples span one."""
        if len(self.samples) < 2:
            return math.nan
        (wall_0, sim_0), (wall_1, sim_1) = self.samples[0], self.samples[-1]
        if wall_1 - wall_0 < self.window_s:
            return math.nan
        return (sim_1 - sim_0) / (wall_1 - wall_0)

    def lagging(self):
        """Return True when the windowed factor is below ``threshold`` x the target."""
        factor = self.factor()
        return bool(self.target) and not math.isnan(factor) and \
            factor < self.threshold * self.target
