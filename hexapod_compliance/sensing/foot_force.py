# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
One foot's force sensing chain: sample guard -> Butterworth low-pass -> contact detector.

A wrench sample ``(Fx, Fy, Fz, Mx, My, Mz)`` that is non-finite or beyond the sensor's range is
refused (counted, the last good one held; jumps and a frozen sensor are watched: see
:class:`~hexapod_compliance.sensing.guard.SampleGuard`); the good ones are low-pass
filtered channel by channel; contact follows the filtered normal force Fz with hysteresis.
Changing the filter's order or cutoff while running restarts the new filter at rest on the
last filtered value, so the output does not jump. :class:`FootForceSettings` states each
setting's bounds once (the ``force_filter`` node's parameter ranges are read from it).
"""

from dataclasses import dataclass

from hexapod_compliance.bounds import bounded, check_bounds, ParameterSet
from hexapod_compliance.sensing.contact import ContactDetector
from hexapod_compliance.sensing.filters import ButterworthLowpass
from hexapod_compliance.sensing.guard import SampleGuard

CHANNELS = 6


@dataclass(frozen=True)
class FootForceSettings(ParameterSet):
    """The settings of a foot's sensing chain, SI units, each with its bounds."""

    sample_rate_hz: float = bounded(100.0, 1.0, 10000.0)
    cutoff_hz: float = bounded(20.0, 0.1, 5000.0)
    order: int = bounded(2, 1, 8)
    contact_threshold_n: float = bounded(0.5, 0.01, 100.0)
    contact_hysteresis_n: float = bounded(0.2, 0.0, 100.0)
    force_limit_n: float = bounded(300.0, 1.0, 10000.0)
    jump_threshold_n: float = bounded(20.0, 0.1, 10000.0)
    frozen_after_s: float = bounded(0.2, 0.0, 60.0)
    """The very same non-zero sample for this long is a frozen sensor (0: not watched)."""

    @property
    def frozen_samples(self):
        """Return how many identical samples mean a frozen sensor (0: off; at least 2)."""
        if self.frozen_after_s <= 0.0:
            return 0
        return max(2, round(self.frozen_after_s * self.sample_rate_hz))

    def validated(self):
        """
        Return self, or raise :class:`ValueError` saying what is wrong.

        Each number within its bounds; the cutoff below the Nyquist frequency and the
        hysteresis below the threshold (checked by building the chain once).
        """
        check_bounds(self)
        self.chain()
        return self

    def chain(self):
        """Return a new :class:`FootForceFilter` with these settings."""
        return FootForceFilter(self.order, self.cutoff_hz, self.sample_rate_hz,
                               self.contact_threshold_n, self.contact_hysteresis_n,
                               self.force_limit_n, self.jump_threshold_n, self.frozen_samples)


class FootForceFilter:
    """The sensing chain of one foot (see module docstring)."""

    def __init__(self, order=2, cutoff_hz=20.0, sample_rate_hz=100.0, threshold=0.5,
                 hysteresis=0.2, limit=300.0, jump_threshold=float('inf'), frozen_samples=0):
        self.guard = SampleGuard(CHANNELS, limit, jump_threshold, frozen_samples)
        self.lowpass = ButterworthLowpass(order, cutoff_hz, sample_rate_hz, CHANNELS)
        self.contact = ContactDetector(threshold, hysteresis)
        self.filtered = None

    def configure(self, settings):
        """Take ``settings`` (a :class:`FootForceSettings`, validated) but the force limit."""
        self.configure_filter(settings.order, settings.cutoff_hz, settings.sample_rate_hz)
        self.contact.configure(settings.contact_threshold_n, settings.contact_hysteresis_n)
        self.guard.configure_checks(settings.jump_threshold_n, settings.frozen_samples)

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
