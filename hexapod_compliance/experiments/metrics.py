# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Force-tracking measures of DESIGN section 6, computed from time series (numpy only).

The same functions judge a simulated run and a recorded one, so the names are the contract:
``rise_time_s``, ``overshoot_pct``, ``steady_state_error_pct``, ``force_rms_error_n``.
"""

import math

import numpy as np


def rise_time_s(time, force, desired_force, start=0.1, end=0.9):
    """
    Return the time (s) the force takes from ``start`` to ``end`` of the desired force.

    NaN if the force never reaches ``end * desired_force``.
    """
    force = np.asarray(force, dtype=float)
    time = np.asarray(time, dtype=float)
    low = np.flatnonzero(force >= start * desired_force)
    high = np.flatnonzero(force >= end * desired_force)
    if len(low) == 0 or len(high) == 0:
        return math.nan
    return float(time[high[0]] - time[low[0]])


def overshoot_pct(force, desired_force):
    """Return the largest excess of the force over the desired force, percent (>= 0)."""
    peak = float(np.max(force))
    return max(0.0, 100.0 * (peak - desired_force) / desired_force)


def steady_state_error_pct(force, desired_force, window=None):
    """
    Return the mean absolute force error over the last ``window`` samples, percent.

    The window defaults to the last 20 % of the run.
    """
    force = np.asarray(force, dtype=float)
    count = max(1, len(force) // 5) if window is None else int(window)
    return float(100.0 * np.mean(np.abs(force[-count:] - desired_force)) / abs(desired_force))


def force_rms_error_n(force, desired_force):
    """Return the root-mean-square force error (N) against a desired force (scalar or series)."""
    error = np.asarray(force, dtype=float) - np.asarray(desired_force, dtype=float)
    return float(np.sqrt(np.mean(error ** 2)))


def force_tracking_metrics(time, force, desired_force, steady_window=None):
    """Compute the four force-tracking measures, keyed by their contract names."""
    return {
        'rise_time_s': rise_time_s(time, force, desired_force),
        'overshoot_pct': overshoot_pct(force, desired_force),
        'steady_state_error_pct': steady_state_error_pct(force, desired_force, steady_window),
        'force_rms_error_n': force_rms_error_n(force, desired_force),
    }
