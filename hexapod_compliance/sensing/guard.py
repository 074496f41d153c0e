# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""The sample guard: refused and held samples (freshness: ``hexapod_compliance.freshness``)."""

import numpy as np


class SampleGuard:
    """
    Pass finite samples inside ``[-limit, limit]``; hold the last good sample otherwise.

    A sample (shape ``(channels,)``) with any NaN, inf or out-of-range channel is refused as a
    whole, counted, and replaced by the last accepted sample, so a bad reading never reaches the
    filter state. Before the first good sample the held value is zero.

    Two signs of a failing sensor are watched in the accepted samples, and reported, not
    refused (a real impact is sharp too): a *jump*, a channel that moved by more than
    ``jump_threshold`` since the sample before (a spike makes two), and a *frozen* sensor, the
    very same non-zero sample ``frozen_samples`` times in a row (a live sensor's noise never
    repeats; an all-zero sample is left out: a noiseless simulator's foot in the air).

    Parameters
    ----------
    channels : int
    limit : float
        Largest magnitude (in the sample's units) that a sensor can really report; ``inf`` turns
        the range check off.
    jump_threshold : float
        ``inf`` turns the jump count off.
    frozen_samples : int
        ``0`` turns the frozen check off.

    """

    def __init__(self, channels, limit=np.inf, jump_threshold=np.inf, frozen_samples=0):
        if not limit > 0.0:
            raise ValueError(f'limit must be positive, got {limit}')
        self.channels = int(channels)
        self.limit = float(limit)
        self.configure_checks(jump_threshold, frozen_samples)
        self.last_good = np.zeros(self.channels)
        self.has_good = False
        self.rejected_nonfinite = 0
        self.rejected_out_of_range = 0
        self.consecutive_rejections = 0
        self.jumps = 0
        self.repeats = 0

    def configure_checks(self, jump_threshold, frozen_samples):
        """Set the jump threshold (> 0, inf: off) and the frozen length (>= 2, 0: off)."""
        if not jump_threshold > 0.0:
            raise ValueError(f'jump threshold must be positive, got {jump_threshold}')
        if int(frozen_samples) < 0 or int(frozen_samples) == 1:
            raise ValueError(f'frozen samples must be 0 (off) or at least 2, got {frozen_samples}')
        self.jump_threshold = float(jump_threshold)
        self.frozen_samples = int(frozen_samples)

    @property
    def rejected(self):
        """Total number of refused samples."""
        return self.rejected_nonfinite + self.rejected_out_of_range

    @property
    def frozen(self):
        """Whether the last ``frozen_samples`` accepted samples were one and the same."""
        return self.frozen_samples > 0 and self.repeats >= self.frozen_samples - 1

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
            self._watch(x)
            self.last_good[:] = x
            self.has_good = True
            self.consecutive_rejections = 0
            return self.last_good.copy(), True
        self.consecutive_rejections += 1
        return self.last_good.copy(), False

    def _watch(self, x):
        """Count a jump from the last good sample; count repeats of a non-zero sample."""
        if not self.has_good:
            return
        if np.max(np.abs(x - self.last_good)) > self.jump_threshold:
            self.jumps += 1
        if np.array_equal(x, self.last_good) and np.any(x != 0.0):
            self.repeats += 1
        else:
            self.repeats = 0
