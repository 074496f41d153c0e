# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
The latency benchmark's probe, its floor (relay nodes that compute nothing) and its verdicts.

No timing is asserted: the figures are the benchmark's (``hexapod-compliance bench``). These
tests prove that each path answers the probe's samples and that the goals are judged right.
"""

from hexapod_compliance.experiments import latency
import numpy as np
import pytest

pytestmark = [pytest.mark.graph, pytest.mark.usefixtures('ros_in_a_domain_of_its_own')]


def answered_a_share(result):
    assert result['published'] > 0
    assert result['answered'] > 0, result
    assert np.all(result['latencies'] > 0.0), 'a command stamped after its answer arrived'
    return result['answered'] / result['published']


@pytest.mark.parametrize('relay, trigger', [(False, 'timer'), (True, 'force'), (True, 'timer')])
def test_the_nodes_and_their_relays_answer_the_probes_force_samples_composed(relay, trigger):
    result = latency.measure(100.0, composed=True, trigger=trigger, executor='single',
                             seconds=1.0, relay=relay)
    answered_a_share(result)


@pytest.mark.slow
@pytest.mark.parametrize('relay', [False, True])
def test_node_and_relay_processes_answer_and_stop_cleanly_on_sigint(relay):
    result = latency.measure(100.0, composed=False, trigger='force', executor='events',
                             seconds=1.0, relay=relay)
    answered_a_share(result)
    # A relay that spun on after its SIGTERM once took 60 % of a core each for 20 minutes.
    assert result['exit_codes'] == [0, 0]


def run(p99_s, published=100, answered=100):
    """Return a result whose latencies have the 99th percentile ``p99_s``."""
    return {'latencies': np.full(100, p99_s), 'published': published, 'answered': answered}


def test_a_goal_is_met_by_the_best_run_under_it_and_across_processes_only_without_loss():
    results = {(1000.0, True, 'timer', 'single', False): run(5e-3),
               (1000.0, True, 'force', 'events', False): run(0.5e-3),
               (1000.0, True, 'force', 'events', True): run(1.5e-3),
               (500.0, False, 'timer', 'events', False): run(1e-3, answered=99),
               (500.0, False, 'timer', 'events', True): run(1.9e-3),
               (100.0, True, 'timer', 'single', False): run(1e-4)}
    verdicts = latency.goal_verdicts(results)
    assert len(verdicts) == 4
    composed_nodes, composed_relays, processes_nodes, processes_relays = verdicts
    assert 'the nodes best 0.50 ms (force, events)' in composed_nodes
    assert composed_nodes.endswith(': met')
    assert composed_relays.endswith('not met')
    assert 'answered 99 of 100' in processes_nodes and processes_nodes.endswith('not met')
    assert processes_relays.endswith(': met')
    assert 'goal 1000 Hz composed p99 < 1 ms' in latency.format_latency(results)
