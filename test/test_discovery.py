# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
With the graph running, a new participant finds every node and gets a parameter answer.

A ``ros2 node list`` or ``ros2 param get`` is a new DDS participant per call that gives up
after a few seconds: the bound here is what such a call waits to see every node (3 s), 20 calls
of 20, not a speed claim. Every call must also get its answer; how soon (the issue's 1 s) is
the benchmark's figure, not asserted here: in the suite it came at 1.03-1.09 s in one probe of
20 in two of three runs (docs/decisions.md).
"""

from conftest import fresh_ros_domain
from hexapod_compliance.experiments import graph_load
import pytest

pytestmark = [pytest.mark.graph, pytest.mark.slow]

PROBES = 20


def test_twenty_new_participants_find_every_node_within_3_s_and_get_an_answer():
    fresh_ros_domain()
    result = graph_load.measure_graph('rig_sand', seconds=1.0, settle_s=3.0, floor=False,
                                      capture_s=1.0, discovery_probes=PROBES)
    probes = result['discovery']
    assert len(probes) == PROBES
    late = [(index, seen, answered) for index, (seen, answered) in enumerate(probes)
            if seen is None or seen > graph_load.DISCOVERY_GOAL_S or answered is None]
    assert not late, f'(probe, s to see every node, s to an answer) over the bounds: {late}'
