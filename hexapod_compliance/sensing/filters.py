# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Streaming Butterworth low-pass filter in second-order sections (numpy only).

The design follows the textbook route that ``scipy.signal.butter(order, cutoff, fs=rate,
output='sos')`` takes: analog prototype poles ``p_k = -exp(j pi (2k - N + 1) / 2N)``, frequency
pre-warping ``w = 2 fs tan(pi fc / fs)``, bilinear transform ``z = (2 fs + s) / (2 fs - s)``, all
N zeros at ``z = -1``, the gain on the first section. Each section runs as transposed direct
form II, sample by sample, on several channels at once.
"""

import math

import numpy as np


def butterworth_lowpass_sos(order, cutoff_hz, sample_rate_hz):
    """
    Second-order sections of a digital Butterworth low-pass, shape (ceil(order/2), 6).

    Rows are ``[b0, b1, b2, 1, a1, a2]`` as in ``scipy.signal.sosfilt``.
    """
    order = int(order)
    if order < 1:
        raise ValueError(f'filter order must be at least 1, got {order}')
    nyquist = sample_rate_hz / 2.0
    if not 0.0 < cutoff_hz < nyquist:
        raise ValueError(
            f'cutoff {cutoff_hz} Hz must lie strictly between 0 and the Nyquist frequency '
            f'{nyquist} Hz of a {sample_rate_hz} Hz signal')
    fs2 = 2.0 * sample_rate_hz
    warped = fs2 * math.tan(math.pi * cutoff_hz / sample_rate_hz)
    k = np.arange(-order + 1, order, 2)
    analog_poles = -warped * np.exp(1j * math.pi * k / (2.0 * order))
    poles = (fs2 + analog_poles) / (fs2 - analog_poles)
    gain = float(np.real(warped ** order / np.prod(fs2 - analog_poles)))
    # One conjugate pair per section, poles nearest the unit circle last; an odd order puts the
    # real pole first. The zeros pair as scipy pairs them: double zeros everywhere but the last
    # section of an odd order, which takes the single one.
    upper = sorted((p for p in poles if p.imag > 1e-12), key=lambda p: abs(p))
    denominators = [[1.0, -2.0 * p.real, abs(p) ** 2] for p in upper]
    if order % 2:
        real_pole = float(np.real(poles[np.argmin(np.abs(poles.imag))]))
        denominators.insert(0, [1.0, -real_pole, 0.0])
    numerators = [[1.0, 2.0, 1.0] for _ in denominators]
    if order % 2:
        numerators[-1] = [1.0, 1.0, 0.0]
    sections = [b + a for b, a in zip(numerators, denominators)]
    sos = np.array(sections)
    sos[0, :3] *= gain
    return sos


class ButterworthLowpass:
    """
    Butterworth low-pass applied sample by sample to ``channels`` signals.

    Equal to ``scipy.signal.sosfilt(butter(order, cutoff_hz, fs=sample_rate_hz, output='sos'),
    x, axis=0)`` on the same samples (zero initial state), or started at rest on a given value.
    """

    def __init__(self, order, cutoff_hz, sample_rate_hz, channels=1):
        self.sos = butterworth_lowpass_sos(order, cutoff_hz, sample_rate_hz)
        self.order = int(order)
        self.cutoff_hz = float(cutoff_hz)
        self.sample_rate_hz = float(sample_rate_hz)
        self.channels = int(channels)
        self._state = np.zeros((len(self.sos), 2, self.channels))
        self._coefficients = [tuple(float(c) for c in row) for row in self.sos]

    def reset(self, at_rest_on=None):
        """
        Clear the state, or set it to the steady state of a constant input ``at_rest_on``.

        Starting at rest on the first sample avoids the start-up transient from zero.
        """
        self._state[:] = 0.0
        if at_rest_on is None:
            return
        u = np.broadcast_to(np.asarray(at_rest_on, dtype=float), (self.channels,)).copy()
        for section, (b0, b1, b2, _, a1, a2) in enumerate(self._coefficients):
            y = u * (b0 + b1 + b2) / (1.0 + a1 + a2)
            z2 = b2 * u - a2 * y
            self._state[section, 0] = b1 * u - a1 * y + z2
            self._state[section, 1] = z2
            u = y

    def step(self, sample):
        """Filter one sample (shape ``(channels,)``) and return the filtered sample."""
        x = np.asarray(sample, dtype=float)
        state = self._state
        for section, (b0, b1, b2, _, a1, a2) in enumerate(self._coefficients):
            z = state[section]
            y = b0 * x + z[0]
            z[0] = b1 * x - a1 * y + z[1]
            z[1] = b2 * x - a2 * y
            x = y
        return x
