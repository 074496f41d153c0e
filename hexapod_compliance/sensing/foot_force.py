# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
One foot's force sensing chain: sample guard -> Butterworth low-pass -> contact detector.

A wrench sample ``(Fx, Fy, Fz, Mx, My, Mz)`` that is non-finite or beyond the sensor's range is
refused (counted, the last good one held; jumps and a frozen sensor are watched: see
:class:`~hexapod_compliance.sensing.guard.SampleGuard`); the good ones are low-pass
filtered channel by channel; contact follows the filtered normal force Fz with hysteresis.
Changing the filter's order or cutoff while running restarts the new filter at rest on the
last filtered value, so the output does not jump.
"""

from hexapod_compliance.sensing.contact import ContactDetector
from hexapod_compliance.sensing.filters import ButterworthLowpass
from hexapod_compliance.sensing.guard import SampleGuard

CHANNELS = 6


class FootForceFilter:
    """The sensing chain of one foot (see module docstring)."""

    def __init__(self, order=2, cutoff_hz=20.0, sample_rate_hz=100.0, threshold=0.5,
                 hysteresis=0.2, limit=300.0, jump_threshold=float('inf'), frozen_samples=0):
        self.guard = SampleGuard(CHANNELS, limit, jump_threshold, frozen_samples)
        self.lowpass = ButterworthLowpass(order, cutoff_hz, sample_rate_hz, CHANNELS)
        self.contact = ContactDetector(threshold, hysteresis)
        self.filtered = None

    def configure_filter(self, order, cutoff_hz, sample_rate_hz):
        """Redesign the low-pass (ValueError if invalid; the old one stays), bumplessly."""
        lowpass = ButterworthLowpass(order, cutoff_hz, sample_rate_hz, CHANNELS)
        if self.filtered is not None:
            lowpass.reset(at_rest_on=self.filtered)
        self.lowpass = lowpass

    def step(self, wrench):
        """Filter one wrench sample; return ``(filtered wrench, in contact, accepted)``."""
        value, accepted = self.guard.check(wrench)
        if self.filtered is None:
            if not accepted:
                return value, False, False
            self.lowpass.reset(at_rest_on=value)
        self.filtered = self.lowpass.step(value)
        return self.filtered, self.contact.update(float(self.filtered[2])), accepted
