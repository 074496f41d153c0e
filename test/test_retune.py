# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Offline re-tuning: a walk recorded through the graph, replayed into the control nodes."""

from conftest import fresh_ros_domain
from hexapod_compliance.experiments.graph_run import run_graph_experiment
from hexapod_compliance.experiments.retune import parse_changes, retune
import pytest

pytestmark = [pytest.mark.graph, pytest.mark.slow]


def test_parameter_changes_are_parsed_with_their_node_and_type():
    assert parse_changes(['k_d=400', 'force_filter:order=4', 'mode=adaptive']) == {
        'impedance_controller': {'k_d': 400.0, 'mode': 'adaptive'},
        'force_filter': {'order': 4}}
    with pytest.raises(ValueError, match='name=value'):
        parse_changes(['k_d'])


def test_a_recorded_walk_replayed_with_other_gains_answers_differently(tmp_path):
    fresh_ros_domain()
    bag = tmp_path / 'walk'
    record = run_graph_experiment('rig_sand', 'fuzzy_adaptive', 6.0, bag, log=lambda _: None)
    assert record['runner'] == 'graph'
    same = {r['leg']: r for r in retune(bag, {}, tmp_path / 'same', log=lambda _: None)}
    # Without force feedback the feet follow their references: the commands part clearly.
    other = {r['leg']: r for r in retune(bag, parse_changes(['mode=open_loop']),
                                         tmp_path / 'other', log=lambda _: None)}
    for leg in ('front', 'rear'):
        assert same[leg]['commands_compared'] > 50         # answered the same samples
        assert other[leg]['commands_compared'] > 50
        # The re-tuned open_loop holds xi0 = 80 on every cycle: the change took.
        assert other[leg]['xi_mean_retuned'] == pytest.approx(80.0)
        assert other[leg]['command_rms_difference_rad'] > 0.0
