# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""A guard before a filter: refuses non-finite or out-of-range samples, holds the last good."""

import numpy as np


def is_fresh(stamp, now, timeout_s):
    """
    Tell whether a value of time ``stamp`` may be used at ``now``: ``0 <= now - stamp <= timeout``.

    A value from the future (the clock jumped back, e.g. a replayed bag looping) is not fresh:
    it is dropped until a new one arrives, instead of being trusted until time catches up.
    """
    return stamp is not None and 0.0 <= now - stamp <= timeout_s


class SampleGuard:
    """
    Pass finite samples inside ``[-limit, limit]``; hold the last good sample otherwise.

    A sample (shape ``(channels,)``) with any NaN, inf or out-of-range channel is refused as a
    whole, counted, and replaced by the last accepted sample, so a bad reading never reaches the
    filter state. Before the first good sample the held value is zero.

    Parameters
    ----------
    channels : int
    limit : float
        Largest magnitude (in the sample's units) that a sensor can really report; ``inf`` turns
        the range check off.

    """

    def __init__(self, channels, limit=np.inf):
        if not limit > 0.0:
            raise ValueError(f'limit must be positive, got {limit}')
        self.channels = int(channels)
        self.limit = float(limit)
        self.last_good = np.zeros(self.channels)
        self.has_good = False
        self.rejected_nonfinite = 0
        self.rejected_out_of_range = 0
        self.consecutive_rejections = 0

    @property
    def rejected(self):
        """Total number of refused samples."""
        return self.rejected_nonfinite + self.rejected_out_of_range

    def check(self, sample):
        """Return ``(value, accepted)``: the sample if good, else the last good sample."""
        x = np.asarray(sample, dtype=float)
        if x.shape != (self.channels,):
            raise ValueError(f'expected a sample of shape ({self.channels},), got {x.shape}')
        if not np.all(np.isfinite(x)):
            self.rejected_nonfinite += 1
        elif np.any(np.abs(x) > self.limit):
            self.rejected_out_of_range += 1
        else:
            self.last_good[:] = x
            self.has_good = True
            self.consecutive_rejections = 0
            return self.last_good.copy(), True
        self.consecutive_rejections += 1
        return self.last_good.copy(), False
