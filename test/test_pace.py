# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""The simulation's pace watch: the windowed real-time factor and when it lags."""

import math

from hexapod_compliance.sim.pace import PaceWatch
from hypothesis import given, strategies as st
import pytest


def feed(watch, factor, seconds, target=1.0, period=0.25, start=(0.0, 0.0)):
    """Sample a simulation running at ``factor`` for ``seconds`` of wall time."""
    wall, simulated = start
    for _ in range(round(seconds / period)):
        wall += period
        simulated += factor * period
        watch.update(wall, simulated, target)
    return wall, simulated


@given(factor=st.floats(0.01, 10.0), target=st.floats(0.1, 10.0))
def test_the_windowed_factor_is_simulated_over_wall_time(factor, target):
    watch = PaceWatch(window_s=5.0)
    feed(watch, factor, 12.0, target)
    assert watch.factor() == pytest.approx(factor, rel=1e-9)
    assert watch.lagging() == (factor < 0.95 * target)


def test_no_lag_is_reported_before_the_samples_span_the_window():
    watch = PaceWatch(window_s=5.0)
    end = feed(watch, 0.2, 5.0)                # samples from 0.25 s to 5 s: 4.75 s
    assert math.isnan(watch.factor()) and not watch.lagging()
    feed(watch, 0.2, 0.25, start=end)
    assert watch.lagging() and watch.factor() == pytest.approx(0.2)


def test_a_lag_ends_once_the_window_holds_the_pace_again():
    watch = PaceWatch(window_s=5.0)
    end = feed(watch, 0.5, 6.0)
    assert watch.lagging()
    feed(watch, 1.0, 5.0, start=end)
    assert not watch.lagging() and watch.factor() == pytest.approx(1.0)


def test_a_new_target_starts_the_window_again_and_zero_never_lags():
    watch = PaceWatch(window_s=5.0)
    end = feed(watch, 0.5, 6.0)
    assert watch.lagging()
    end = feed(watch, 0.5, 1.0, target=0.5, start=end)
    assert math.isnan(watch.factor()) and not watch.lagging()
    feed(watch, 3.0, 8.0, target=0.0, start=end)
    assert not watch.lagging()


@pytest.mark.parametrize('threshold, window', [(0.0, 5.0), (1.5, 5.0), (0.95, 0.0)])
def test_a_bad_threshold_or_window_is_refused(threshold, window):
    with pytest.raises(ValueError):
        PaceWatch(threshold, window)
