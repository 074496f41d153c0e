# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Body accommodation (eq. 5) and one foot's sensing chain."""

import copy
import math

from hexapod_compliance.control.accommodation import Accommodation
from hexapod_compliance.sensing.foot_force import FootForceFilter
from hypothesis import given, strategies as st
import numpy as np
import pytest
from scipy import signal


def test_accommodation_is_the_gain_times_the_force_error():
    law = Accommodation(gains=(0.01, 0.01, 0.001), programmed_force=(0.0, 0.0, 10.0))
    np.testing.assert_allclose(law.velocity([1.0, -2.0, 15.0]), [0.01, -0.02, 0.005])


@given(st.tuples(*[st.floats(-1e4, 1e4)] * 3))
def test_accommodation_speed_is_limited_and_keeps_its_direction(force):
    law = Accommodation(gains=(0.01, 0.02, 0.005), max_speed=0.05)
    v = law.velocity(force)
    raw = np.array([0.01, 0.02, 0.005]) * np.array(force)
    assert np.linalg.norm(v) <= 0.05 + 1e-12
    if np.linalg.norm(raw) > 0:
        assert np.allclose(np.cross(v, raw), 0.0, atol=1e-9)


def test_accommodation_refuses_bad_input():
    law = Accommodation()
    with pytest.raises(ValueError, match='finite'):
        law.velocity([math.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match='non-negative'):
        law.configure((-1.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.05)


def test_sensing_chain_equals_scipy_on_good_samples_and_holds_through_bad_ones():
    rng = np.random.default_rng(2)
    samples = np.column_stack([rng.normal(0, 1, 300), rng.normal(0, 1, 300),
                               12.0 + rng.normal(0, 1, 300), np.zeros((300, 3))])
    chain = FootForceFilter(order=2, cutoff_hz=20.0, sample_rate_hz=100.0)
    ours = np.array([chain.step(s)[0] for s in samples])
    sos = signal.butter(2, 20.0, fs=100.0, output='sos')
    zi = signal.sosfilt_zi(sos)[:, :, None] * samples[0]
    np.testing.assert_allclose(ours, signal.sosfilt(sos, samples, axis=0, zi=zi)[0], atol=1e-9)
    twin = copy.deepcopy(chain)
    out, contact, accepted = chain.step([0.0, 0.0, math.inf, 0.0, 0.0, 0.0])
    assert not accepted and contact
    assert np.all(np.isfinite(out)) and chain.guard.rejected_nonfinite == 1
    np.testing.assert_allclose(out, twin.step(samples[-1])[0])   # the held sample, filtered


def test_changing_the_filter_while_running_does_not_jump():
    chain = FootForceFilter()
    for _ in range(50):
        last = chain.step([0.0, 0.0, 12.0, 0.0, 0.0, 0.0])[0]
    chain.configure_filter(4, 5.0, 100.0)
    nxt = chain.step([0.0, 0.0, 12.0, 0.0, 0.0, 0.0])[0]
    np.testing.assert_allclose(nxt, last, atol=1e-9)
    with pytest.raises(ValueError, match='Nyquist'):
        chain.configure_filter(2, 60.0, 100.0)
    assert chain.lowpass.order == 4
