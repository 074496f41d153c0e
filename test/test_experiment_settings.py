# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""An experiment's --set and --seeds: overrides checked before the run, seeds aggregated."""

import json

from hexapod_compliance import cli
from hexapod_compliance.experiments.report import aggregate_seeds, format_table, the_bar
from hexapod_compliance.experiments.scenarios import scenario
from hexapod_compliance.experiments.settings import checked_overrides
import pytest


def test_overrides_are_typed_and_go_to_their_nodes():
    changes = checked_overrides(['impedance_controller:xi0=1', 'force_filter:cutoff_hz=10',
                                 'gait_generator:walking=true'])
    assert changes == {'impedance_controller': {'xi0': 1.0},
                       'force_filter': {'cutoff_hz': 10.0}, 'gait_generator': {'walking': True}}
    assert type(changes['impedance_controller']['xi0']) is float


def test_a_bare_name_changes_every_node_that_declares_it():
    changes = checked_overrides(['robot=hexapod'])
    assert set(changes) >= {'sim_hardware', 'leg_driver', 'force_filter',
                            'impedance_controller', 'gait_generator'}
    assert all(values == {'robot': 'hexapod'} for values in changes.values())


@pytest.mark.parametrize('entry, reason', [
    ('planner:xi0=1', "no node 'planner'"),
    ('impedance_controller:xi_zero=1', "impedance_controller has no parameter 'xi_zero'"),
    ('no_such_parameter=1', "any node of the graph has no parameter 'no_such_parameter'"),
    ('impedance_controller:xi0=-1', 'xi0 must lie in [0.001, 100000], got -1.0'),
    ('impedance_controller:mode=fast', 'mode must be one of'),
    ('gait_generator:walking=3', 'walking takes a bool, got 3'),
    ('impedance_controller:xi0', 'is not [node:]name=value'),
])
def test_a_bad_override_is_refused_with_its_reason(entry, reason):
    with pytest.raises(ValueError, match=None) as refused:
        checked_overrides([entry])
    assert reason in str(refused.value)


def test_values_that_do_not_fit_together_are_refused_before_the_run():
    with pytest.raises(ValueError, match=r'impedance_controller: xi0 = 1.0 must lie in \[xi_min.*'
                       r'\(change xi_min or xi_max with it\)'):
        checked_overrides(['impedance_controller:xi0=1'], scenario('rig_soft'))
    assert checked_overrides(['xi0=1', 'xi_min=1'], scenario('rig_soft')) == {
        'impedance_controller': {'xi0': 1.0, 'xi_min': 1.0}}
    with pytest.raises(ValueError, match='gait_generator: gait tripod is for legs'):
        checked_overrides(['gait_generator:gait=tripod'], scenario('rig_soft'))


def test_a_refused_set_runs_nothing_and_says_why(capsys, monkeypatch):
    from hexapod_compliance.experiments import report
    monkeypatch.setattr(report, 'run_many', lambda jobs: pytest.fail('something ran'))
    code = cli.main(['compare', '--scenario', 'rig_soft', '--seeds', '3',
                     '--set', 'impedance_controller:xi0=-1'])
    assert code == 2
    assert 'xi0 must lie in' in capsys.readouterr().err


def test_seeds_become_medians_with_their_ranges():
    records = [{'scenario': 's', 'controller': c, 'seed': seed, 'rise_time_s': rise,
                'overshoot_pct': float('nan') if seed == 2 else 10.0 * seed, 'inserted': seed > 0}
               for c, rises in (('adaptive', (0.3, 0.5, 0.4)), ('fuzzy_adaptive', (0.2,) * 3))
               for seed, rise in enumerate(rises)]
    adaptive, fuzzy = aggregate_seeds(records)
    assert (adaptive['controller'], adaptive['seeds']) == ('adaptive', [0, 1, 2])
    assert adaptive['rise_time_s'] == pytest.approx(0.4)
    assert adaptive['rise_time_s_range'] == (0.3, 0.5)
    assert adaptive['overshoot_pct'] == 5.0 and adaptive['overshoot_pct_range'] == (0.0, 10.0)
    assert adaptive['inserted'] == '2 of 3'
    assert fuzzy['rise_time_s_range'] == (0.2, 0.2)
    without_insertion = {k: v for k, v in adaptive.items() if k != 'inserted'}
    row = next(line for line in format_table([without_insertion]).splitlines() if '| s |' in line)
    assert '| 0.40 [0.30, 0.50] | - | - | 5.0 [0.0, 10.0] |' in row   # no lag or IAE given
    assert '| 2 of 3 |' in format_table([adaptive])


@pytest.mark.slow
def test_compare_over_seeds_with_an_override_prints_medians_for_each_controller(
        capsys, tmp_path):
    out = tmp_path / 'runs.json'
    code = cli.main(['compare', '--scenario', 'rig_soft', '--seeds', '2', '--duration', '1.0',
                     '--set', 'impedance_controller:xi0=1', '--set', 'xi_min=1',
                     '--json', str(out)])
    assert code == 0
    printed = capsys.readouterr().out
    assert 'medians [min, max] over seeds 0..1' in printed
    for controller in ('open_loop', 'adaptive', 'fuzzy_adaptive'):
        assert f'| rig_soft | {controller} |' in printed
    written = json.loads(out.read_text())
    assert len(written['records']) == 6 and len(written['aggregated']) == 3
    assert {r['seed'] for r in written['records']} == {0, 1}
    assert all(r['nodes'] == {'impedance_controller': {'xi0': 1.0, 'xi_min': 1.0}}
               for r in written['records'])


def test_faster_is_a_finding_only_when_every_seed_is():
    """The bar's "clearly faster" compares fuzzy's slowest seed with adaptive's fastest."""
    def sand(controller, rises):
        return [{'scenario': 'rig_sand', 'controller': controller, 'seed': seed,
                 'rise_time_s': rise} for seed, rise in enumerate(rises)]
    faster = 'fuzzy_adaptive rises clearly faster'

    def verdict(fuzzy, adaptive):
        records = aggregate_seeds(sand('fuzzy_adaptive', fuzzy) + sand('adaptive', adaptive))
        return next((measured, met) for finding, measured, met in the_bar(records)
                    if finding.startswith(faster))
    assert verdict((0.30, 0.32, 0.34), (0.40, 0.42, 0.44)) == (
        '0.32 [0.30, 0.34] s against 0.42 [0.40, 0.44] s', True)
    assert verdict((0.30, 0.32, 0.38), (0.40, 0.42, 0.44))[1] is False   # 0.38 > 0.9 x 0.40
    assert verdict((0.30,), (0.40,)) == ('0.30 s against 0.40 s', True)   # one seed each
