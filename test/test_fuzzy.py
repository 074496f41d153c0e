# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Fuzzy tuner: exact inference against scikit-fuzzy, the precomputed surface, xi schedules."""

import math

from hexapod_compliance.control.fuzzy import force_deviation, FuzzyTuner, XiSchedule
from hexapod_compliance.experiments.bench import scikit_fuzzy_step
from hypothesis import given, strategies as st
import numpy as np
import pytest


@pytest.fixture(scope='module')
def tuner():
    return FuzzyTuner()


@pytest.fixture(scope='module')
def oracle(tuner):
    """Build the same Mamdani system in scikit-fuzzy, inputs sampled finely."""
    return scikit_fuzzy_step(tuner, input_resolution=1001)


def test_exact_inference_equals_scikit_fuzzy_on_a_grid(tuner, oracle):
    # The sets' centres (steps of 1/3) and the points halfway: 169 scikit-fuzzy runs (~1/4 of
    # the 25 x 25 grid's time).
    grid = np.linspace(-1.0, 1.0, 13)
    worst = max(abs(tuner.infer(d, i) - oracle(d, i)) for d in grid for i in grid)
    assert worst < 2e-3


def test_surface_stays_within_half_a_percent_of_the_output_range(tuner):
    # Every cell's corners, edge midpoints and centre: 0.212 % of the range at most. A grid of
    # 701 points off the cells found 0.218 % in five times as long (16 s, the quick tier's most).
    dense = np.linspace(-1.0, 1.0, 2 * (len(tuner.grid) - 1) + 1)
    dev, inc = np.meshgrid(dense, dense)
    exact = tuner.infer(dev, inc)
    surface = np.vectorize(tuner.surface)(dev, inc)
    output_range = exact.max() - exact.min()
    assert np.abs(surface - exact).max() <= 0.005 * output_range


def test_surface_is_the_table_at_grid_points_and_clips_outside(tuner):
    grid = tuner.grid
    for i in (0, 17, len(grid) - 1):
        for j in (0, 80, len(grid) - 1):
            assert tuner.surface(grid[j], grid[i]) == pytest.approx(tuner.surface_table[i, j])
    assert tuner.surface(5.0, -7.0) == pytest.approx(tuner.infer(1.0, -1.0), abs=1e-9)


def test_rule_table_shape_of_the_surface(tuner):
    """Centre of the table: ZO/ZO gives zero; large positive deviation with rising force PB."""
    assert tuner.infer(0.0, 0.0) == pytest.approx(0.0, abs=1e-9)
    assert tuner.infer(1.0, 1.0) > 0.7
    assert tuner.infer(-1.0, -1.0) < -0.7
    assert tuner.infer(1.0, 0.0) > 0.5          # row ZO, column PB -> PB (clipped at 1)


def test_physical_face_applies_the_gains(tuner):
    dev_f, inc_f = 20.0, -0.1
    expected = 5.0 * tuner.surface(20.0 / 50.0, -0.1 / 0.4)
    assert tuner.delta_xi(dev_f, inc_f) == pytest.approx(expected)
    assert tuner.delta_xi(1e6, 1e6) == pytest.approx(5.0 * tuner.surface(1.0, 1.0))


@given(st.floats(-1e3, 1e3), st.floats(-10.0, 10.0))
def test_delta_xi_is_bounded_by_the_output_gain(dev_f, inc_f):
    tuner = FuzzyTuner(surface_resolution=21)
    assert abs(tuner.delta_xi(dev_f, inc_f)) <= tuner.gamma_delta_xi


def test_force_deviation_is_zero_out_of_contact():
    assert force_deviation(12.0, 4.0, in_contact=True) == 8.0
    assert force_deviation(12.0, 0.3, in_contact=False) == 0.0


def test_xi_schedules_absolute_and_incremental_stay_in_range():
    absolute = XiSchedule(80.0, 10.0, 200.0, form='absolute')
    incremental = XiSchedule(80.0, 10.0, 200.0, form='incremental')
    for _ in range(100):
        absolute.update(5.0)
        incremental.update(5.0)
    assert absolute.xi == 85.0
    assert incremental.xi == 200.0
    for _ in range(100):
        incremental.update(-5.0)
    assert incremental.xi == 10.0


@pytest.mark.parametrize('arguments, message', [
    ((80.0, 10.0, 200.0, 'sideways'), 'form'),
    ((300.0, 10.0, 200.0, 'absolute'), 'outside'),
    ((80.0, 0.0, 200.0, 'absolute'), 'xi_min'),
    ((80.0, 100.0, 50.0, 'absolute'), 'xi_min'),
])
def test_xi_outside_its_range_is_refused(arguments, message):
    with pytest.raises(ValueError, match=message):
        XiSchedule(*arguments)


def test_bad_gains_are_refused():
    with pytest.raises(ValueError, match='gamma_dev_f'):
        FuzzyTuner(gamma_dev_f=0.0)
    with pytest.raises(ValueError, match='gamma_inc_f'):
        FuzzyTuner(gamma_inc_f=math.nan)
