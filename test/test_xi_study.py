# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""The xi study: its grid, its judgement on the seeds' spread, and a small study run for real."""

import math

from hexapod_compliance.experiments import xi_study
import pytest


def test_the_jobs_cover_the_grid_and_the_readings_with_xi_min_below_every_xi0():
    jobs = xi_study.study_jobs(seeds=(0, 1, 2))
    grid = len(xi_study.TERRAINS) * len(xi_study.REFERENCES) * len(xi_study.MODES) * \
        len(xi_study.XI0)
    readings = len(xi_study.TERRAINS) * len(xi_study.MODES) * \
        sum(len(xi0s) for *_, xi0s in xi_study.READINGS)
    assert len(jobs) == 3 * (grid + readings)
    for labels, job in jobs:
        nodes, overrides = job['nodes'], job['nodes']['impedance_controller']
        assert overrides['xi_min'] <= min(xi_study.XI0) and overrides['xi0'] == labels['xi0']
        assert (nodes.get('gait_generator') == {'load_ramp_s': 0.05}) == \
            (labels['reference'] == 'step')
        assert ('sim_hardware' in nodes) == (labels['terrain'] == 'foam')
        assert (overrides.get('xi_update') == 'absolute') == (labels['mode'] == 'fuzzy absolute')
        assert (job['controller'] == 'adaptive') == (labels['mode'] == 'adaptive')
        if labels['reading'] == 'forward-Euler estimator step':
            assert overrides['estimator_step'] == 'euler'


def cell(mode, xi0, lag, spread, iae=1.0, terrain='sand', reference='ramp'):
    return {'terrain': terrain, 'reference': reference, 'reading': 'as built', 'mode': mode,
            'xi0': xi0, 'lag_s': lag, 'lag_s_range': (lag - spread, lag + spread),
            'early_iae_ns': iae, 'early_iae_ns_range': (iae, iae),
            'rise_time_s': 0.4 * xi0 ** -0.25, 'rise_time_s_range': (0.1, 0.5)}


def test_a_mode_is_faster_only_when_its_whole_range_beats_the_others():
    assert xi_study.beats(cell('f', 1, 0.08, 0.01), cell('a', 1, 0.16, 0.01))
    assert not xi_study.beats(cell('f', 1, 0.12, 0.03), cell('a', 1, 0.16, 0.02))
    assert not xi_study.beats(cell('f', 1, 0.08, 0.01), {})          # no range: no claim


def test_the_sensitivity_is_the_log_slope_around_table_3s_xi0():
    cells = [cell('adaptive', xi0, 0.1, 0.0) for xi0 in xi_study.XI0]
    assert xi_study.sensitivity(cells, 'rise_time_s') == pytest.approx(-0.25)
    assert math.isnan(xi_study.sensitivity(cells[:2], 'rise_time_s'))   # no 30 or 300


def test_the_findings_name_where_the_tuner_helps_at_every_seed():
    cells = [cell('adaptive', xi0, 0.16, 0.01) for xi0 in xi_study.XI0] + \
        [cell('fuzzy incremental', xi0, 0.08 if xi0 == 1.0 else 0.16, 0.01)
         for xi0 in xi_study.XI0]
    sand_ramp = next(line for line in xi_study.findings(cells) if '**sand, F_r ramp**' in line)
    assert 'for xi0 = 1 (0.160 -> 0.080 s)' in sand_ramp
    assert 'lower at every seed for xi0 = none' in sand_ramp
    assert 'd ln(rise)/d ln(xi0) at 80 is -0.250' in sand_ramp


@pytest.mark.slow
def test_a_small_study_runs_writes_its_figures_and_measures_every_cell(tmp_path, monkeypatch):
    monkeypatch.setattr(xi_study, 'TERRAINS', xi_study.TERRAINS[3:])          # foam
    monkeypatch.setattr(xi_study, 'XI0', (1.0, 80.0))
    monkeypatch.setattr(xi_study, 'READINGS', xi_study.READINGS[:1])
    monkeypatch.setattr(xi_study, 'REFERENCES', xi_study.REFERENCES[:1])
    path, records = xi_study.write_study(tmp_path, seeds=(0,))
    assert len(records) == 3 * 2 + 3 * 2
    assert all(math.isfinite(r['lag_s']) and math.isfinite(r['early_iae_ns']) for r in records)
    text = path.read_text()
    assert '**foam, F_r ramp**' in text and '| foam | ramp | as built | adaptive | 1.0 |' in text
    for figure in ('xi_study.png', 'xi_touchdown.png'):
        assert (tmp_path / 'figures' / figure).stat().st_size > 10000


def test_the_readings_are_set_beside_the_defaults_and_a_missing_measure_is_a_dash():
    built = cell('adaptive', 80.0, 0.03, 0.0)
    euler = {**built, 'reading': 'forward-Euler estimator step', 'lag_s': -0.09,
             'overshoot_pct': 203.5, 'steady_state_error_pct': float('nan')}
    line = next(line for line in xi_study.reading_findings([built, euler])
                if line.startswith('- **sand, forward-Euler'))
    assert 'adaptive at 80: lag -0.090 s (0.030 s), overshoot 203.5 % (-)' in line
    assert 'steady error - (-)' in line
