# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
End to end: the hexapod inserts the tube through the node graph, every node its own process.

``hexapod-compliance experiment --scenario insertion --graph`` as a test: the graph of
``bringup --scenario insertion`` with a bag recorder, ``/insertion/start`` called as
``insertion_teleop`` does, and the measures taken from the bag as ``report`` takes them.
"""

from conftest import fresh_ros_domain
from hexapod_compliance.bags.reader import read_trace
from hexapod_compliance.control.insertion import Phase
from hexapod_compliance.experiments.graph_run import run_graph_experiment
import numpy as np
import pytest

pytestmark = [pytest.mark.graph, pytest.mark.slow]


def test_the_graph_inserts_the_tube_when_asked_and_the_bag_shows_it(tmp_path):
    fresh_ros_domain()
    bag = tmp_path / 'insertion'
    # From its start (2-3.5 s in, once the tool force has come steadily) the graph's insertion
    # took about 21.5-22.5 s to 'done' in 2026-12-20's runs: 30 s leaves it room.
    record = run_graph_experiment('insertion', 'normal_tangent', 30.0, bag, log=lambda _: None)
    trace = read_trace(bag)
    by_index = {phase.index: phase.value for phase in Phase}
    phases = [by_index[int(i)] for i in np.rint(trace.tool['phase'])]
    order = [p for i, p in enumerate(phases) if i == 0 or phases[i - 1] != p]
    assert order[:3] == ['idle', 'approach', 'following'] and order[-2:] == ['entry', 'done'], \
        order
    assert record['inserted'], record
    assert record['contact_lost_s'] < 1.0
    assert record['normal_force_rms_error_n'] < 4.0
    force = np.linalg.norm(np.column_stack([trace.tool[a] for a in ('fx', 'fy', 'fz')]), axis=1)
    assert np.nanmax(force) < 40.0
    assert abs(trace.body['y'][-1] - 0.04) < 0.012      # the body went to the hole's side
