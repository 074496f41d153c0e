# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""docs/nodes.md is what the nodes declare: generated from them, checked against them."""

from pathlib import Path

from hexapod_compliance.dds_environment import keep_dds_local
from hexapod_compliance.nodes import reference
import pytest

pytestmark = pytest.mark.graph
keep_dds_local()

NODES_MD = Path(__file__).resolve().parent.parent / 'docs' / 'nodes.md'


def test_docs_nodes_md_is_what_the_nodes_declare():
    reason = reference.check(NODES_MD)
    assert reason is None, reason


def test_every_console_script_node_is_described():
    executables = [name for name, _ in reference.node_classes()]
    text = NODES_MD.read_text()
    assert len(executables) == 10
    assert all(f'\n## {name}\n' in text for name in executables)


def test_a_parameter_missing_from_the_nodes_table_is_an_error(tmp_path):
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node

    class Undocumented(Node):
        NAME = 'undocumented'
        PARAMETERS = []

        def __init__(self, **kwargs):
            super().__init__(self.NAME, **kwargs)
            self.declare_parameter('secret_gain', 1.0)

    context = Context()
    rclpy.init(context=context, domain_id=reference.REFERENCE_DOMAIN_ID)
    try:
        node = Undocumented(context=context)
        with pytest.raises(RuntimeError, match='secret_gain'):
            reference.describe('undocumented', Undocumented, node)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def test_a_stale_file_is_refused_with_the_difference(tmp_path):
    stale = tmp_path / 'nodes.md'
    stale.write_text(NODES_MD.read_text().replace('| `/joint_states` |', '| `/joint_state` |'))
    reason = reference.check(stale)
    assert reason is not None and 'stale' in reason and '/joint_states' in reason
