# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""A node's parameter sets: validated on set, applied once stored, never half-applied."""

from hexapod_compliance.nodes.parameters import declare, ParameterLog, ParameterSpec
import pytest
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter

pytestmark = pytest.mark.graph

SPECS = [ParameterSpec('gain', 1.0, 'A gain', 0.0, 10.0),
         ParameterSpec('limit', 5.0, 'Above the gain', 0.0, 10.0)]


@pytest.fixture
def node():
    rclpy.init()
    node = Node('parameters_under_test')
    yield node
    node.destroy_node()
    rclpy.try_shutdown()


def test_a_set_is_checked_before_and_applied_after_it_is_stored(node):
    values = declare(node, SPECS)
    applied = []

    def check(changes):
        merged = {**values, **changes}
        if merged['gain'] > merged['limit']:
            raise ValueError('gain must not exceed limit')

    def apply(changes):
        applied.append((changes, node.get_parameter('gain').value))   # already stored
        values.update(changes)

    log = ParameterLog(node, SPECS, check, apply)
    assert node.set_parameters([Parameter('gain', value=4.0)])[0].successful
    assert applied == [({'gain': 4.0}, 4.0)]
    refused = node.set_parameters([Parameter('gain', value=6.0)])[0]
    assert not refused.successful and refused.reason == 'gain must not exceed limit'
    # Fine for the node's check, but rclpy refuses the other one: nothing of it is applied.
    result = node.set_parameters_atomically([Parameter('limit', value=8.0),
                                             Parameter('gain', value=12.0)])
    assert not result.successful
    assert len(applied) == 1 and values == {'gain': 4.0, 'limit': 5.0}
    assert node.get_parameter('limit').value == 5.0
    assert (log.accepted, log.status().values[1].value) == (1, '2')
