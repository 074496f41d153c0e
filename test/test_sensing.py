# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Force sensing: Butterworth against scipy, contact hysteresis, the sample guard."""

from dataclasses import replace
import math

from hexapod_compliance.sensing.contact import CONTACT_THRESHOLD_N, ContactDetector
from hexapod_compliance.sensing.filters import butterworth_lowpass_sos, ButterworthLowpass
from hexapod_compliance.sensing.foot_force import FootForceSettings
from hexapod_compliance.sensing.guard import SampleGuard
from hypothesis import given, settings, strategies as st
import numpy as np
from numpy.testing import assert_allclose
import pytest
from scipy import signal


def stream(lowpass, samples):
    return np.array([lowpass.step(row) for row in samples])


@settings(max_examples=40, deadline=None)
@given(order=st.integers(1, 8), cutoff_fraction=st.floats(0.01, 0.45),
       rate=st.sampled_from([100.0, 500.0, 1000.0]), seed=st.integers(0, 2 ** 16))
def test_streaming_filter_equals_scipy_sosfilt_and_lfilter(order, cutoff_fraction, rate, seed):
    cutoff = cutoff_fraction * rate
    samples = np.random.default_rng(seed).normal(10.0, 5.0, size=(400, 5))
    lowpass = ButterworthLowpass(order, cutoff, rate, channels=5)
    ours = stream(lowpass, samples)
    sos = signal.butter(order, cutoff, fs=rate, output='sos')
    assert_allclose(ours, signal.sosfilt(sos, samples, axis=0), rtol=1e-9, atol=1e-9)
    if order <= 4:   # transfer-function form loses precision at high orders
        b, a = signal.butter(order, cutoff, fs=rate)
        assert_allclose(ours, signal.lfilter(b, a, samples, axis=0), rtol=1e-7, atol=1e-7)


@pytest.mark.parametrize('order', [1, 2, 3, 4, 5, 6])
@pytest.mark.parametrize('cutoff, rate', [(5.0, 100.0), (20.0, 100.0), (50.0, 1000.0)])
def test_sections_equal_scipy_butter(order, cutoff, rate):
    assert_allclose(butterworth_lowpass_sos(order, cutoff, rate),
                    signal.butter(order, cutoff, fs=rate, output='sos'), atol=1e-12)


def test_start_at_rest_equals_sosfilt_with_steady_state_initial_conditions():
    rate, cutoff = 100.0, 10.0
    samples = 12.0 + np.random.default_rng(3).normal(0.0, 1.0, size=(200, 2))
    lowpass = ButterworthLowpass(4, cutoff, rate, channels=2)
    lowpass.reset(at_rest_on=samples[0])
    sos = signal.butter(4, cutoff, fs=rate, output='sos')
    zi = signal.sosfilt_zi(sos)[:, :, None] * samples[0]
    expected, _ = signal.sosfilt(sos, samples, axis=0, zi=zi)
    assert_allclose(stream(lowpass, samples), expected, atol=1e-10)
    constant = ButterworthLowpass(3, cutoff, rate)
    constant.reset(at_rest_on=[7.5])
    assert_allclose(stream(constant, np.full((50, 1), 7.5)), 7.5, atol=1e-12)


@pytest.mark.parametrize('order, cutoff, rate', [(0, 5.0, 100.0), (2, 0.0, 100.0),
                                                 (2, 50.0, 100.0), (2, 80.0, 100.0)])
def test_invalid_designs_are_refused_with_a_reason(order, cutoff, rate):
    with pytest.raises(ValueError, match='order|cutoff'):
        ButterworthLowpass(order, cutoff, rate)


def test_contact_detector_has_hysteresis():
    detector = ContactDetector(threshold=CONTACT_THRESHOLD_N, hysteresis=0.2)
    trace = [0.0, 0.4, 0.5, 0.51, 0.45, 0.31, 0.29, 0.45, 0.5, 0.6, math.nan, 0.0]
    states = [detector.update(f) for f in trace]
    assert states == [False, False, False, True, True, True, False, False, False, True, True,
                      False]


def test_contact_detector_refuses_bad_settings():
    with pytest.raises(ValueError, match='positive'):
        ContactDetector(threshold=-1.0)
    with pytest.raises(ValueError, match='hysteresis'):
        ContactDetector(threshold=0.5, hysteresis=0.6)


def test_guard_holds_the_last_good_sample_and_counts_rejections():
    guard = SampleGuard(channels=3, limit=500.0)
    lowpass = ButterworthLowpass(2, 20.0, 100.0, channels=3)
    good = np.array([1.0, 2.0, 12.0])
    clean = ButterworthLowpass(2, 20.0, 100.0, channels=3)
    outputs, reference = [], []
    for sample in (good, [math.nan, 2.0, 12.0], [1.0, math.inf, 12.0], [0.0, 0.0, 1e4], good):
        value, _ = guard.check(sample)
        outputs.append(lowpass.step(value))
        reference.append(clean.step(good))
    assert guard.rejected_nonfinite == 2
    assert guard.rejected_out_of_range == 1
    assert guard.consecutive_rejections == 0
    # The filter saw the held good sample in place of every bad one: same output as all good.
    assert_allclose(outputs, reference)
    assert np.all(np.isfinite(outputs))


def test_guard_before_any_good_sample_holds_zero():
    guard = SampleGuard(channels=2)
    value, accepted = guard.check([math.nan, 1.0])
    assert not accepted and not guard.has_good
    assert_allclose(value, [0.0, 0.0])
    assert guard.consecutive_rejections == 1
    with pytest.raises(ValueError, match='shape'):
        guard.check([1.0, 2.0, 3.0])


def test_guard_counts_jumps_a_spike_makes_two_and_walking_makes_none():
    guard = SampleGuard(channels=1, jump_threshold=20.0)
    rng = np.random.default_rng(0)
    walking = 12.0 * (np.sin(np.linspace(0, 20, 2000)) > 0) * np.minimum(
        1.0, np.abs(np.sin(np.linspace(0, 20, 2000))) * 5) + rng.normal(0, 0.05, 2000)
    for value in walking:
        guard.check([value])
    assert guard.jumps == 0
    for value in (12.0, 35.0, 12.0, 12.1):                  # a 35 N spike in stance
        _, accepted = guard.check([value])
        assert accepted                                     # reported, not refused
    assert guard.jumps == 2


def test_guard_calls_a_sensor_frozen_after_that_many_identical_samples_but_not_at_zero():
    guard = SampleGuard(channels=2, frozen_samples=5)
    rng = np.random.default_rng(1)
    for value in rng.normal(12.0, 0.05, 100):
        guard.check([value, 0.0])
        assert not guard.frozen                             # noise never repeats
    for count in range(1, 8):
        guard.check([11.97, 0.2])
        assert guard.frozen == (count >= 5)
    guard.check([11.98, 0.2])
    assert not guard.frozen                                 # it lives again
    for _ in range(20):
        guard.check([0.0, 0.0])                             # a noiseless foot in the air
    assert not guard.frozen


@pytest.mark.parametrize('threshold, samples', [(0.0, 0), (-1.0, 0), (10.0, -1), (10.0, 1)])
def test_guard_refuses_meaningless_checks(threshold, samples):
    with pytest.raises(ValueError):
        SampleGuard(channels=1, jump_threshold=threshold, frozen_samples=samples)


@pytest.mark.parametrize('changes, message', [
    ({'order': 9}, 'order must lie in'),
    ({'cutoff_hz': 60.0}, 'Nyquist'),
    ({'contact_hysteresis_n': 0.5}, 'hysteresis'),
    ({'jump_threshold_n': math.nan}, 'must be finite'),
])
def test_the_chain_settings_refuse_what_no_chain_can_be(changes, message):
    with pytest.raises(ValueError, match=message):
        replace(FootForceSettings(), **changes).validated()
    chain = FootForceSettings(frozen_after_s=0.05, sample_rate_hz=200.0).chain()
    assert chain.guard.frozen_samples == 10 and chain.guard.limit == 300.0
