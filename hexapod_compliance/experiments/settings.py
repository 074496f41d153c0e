# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
An experiment's parameter overrides (``--set [NODE:]NAME=VALUE``), checked before it runs.

Each change is checked as the node would check it on a set: the node must be one of the graph's,
the parameter one it declares, the value of its type, inside its range and choices, and given a
scenario, the node's values with the change must fit together (the node's ``check_values``:
``xi0`` inside ``[xi_min, xi_max]``, a gait for the robot's legs). A bare ``NAME`` changes
every node of the graph that declares it. A bad change raises :class:`ValueError` with the
reason, and nothing runs.
"""

from hexapod_compliance.bringup import NODES
from hexapod_compliance.nodes.runner import node_class
from hexapod_compliance.overrides import parse_overrides


def node_parameters(nodes=NODES):
    """Return ``{node: {name: ParameterSpec}}`` of the graph's nodes."""
    return {node: {spec.name: spec for spec in node_class(node).PARAMETERS} for node in nodes}


def checked_overrides(entries, scenario=None, nodes=NODES):
    """
    Return ``{node: {name: value}}`` of ``--set`` entries, each checked (module docstring).

    ``scenario`` (a :class:`~hexapod_compliance.experiments.scenarios.Scenario`) is what the
    changes apply to: its file's values are the rest of each node's.
    """
    specs = node_parameters(nodes)
    defaults = {node: {name: spec.default for name, spec in by_name.items()}
                for node, by_name in specs.items()}
    changes = {}
    for node, values in parse_overrides(entries, defaults, None).items():
        if node is not None and node not in specs:
            raise ValueError(f'no node {node!r} in the graph (its nodes: {", ".join(nodes)})')
        for name, value in values.items():
            owners = [node] if node is not None else [n for n in nodes if name in specs[n]]
            if not owners or name not in specs[owners[0]]:
                where = node or 'any node of the graph'
                raise ValueError(f'{where} has no parameter {name!r}')
            for owner in owners:
                reason = specs[owner][name].refusal(value)
                if reason:
                    raise ValueError(f'{owner}: {reason}')
                changes.setdefault(owner, {})[name] = value
    if scenario is not None:
        for node, values in changes.items():
            check = getattr(node_class(node), 'check_values', None)
            if check is not None:
                try:
                    check({**defaults[node], **scenario.parameters(node), **values},
                          scenario.robot)
                except ValueError as error:
                    raise ValueError(f'{node}: {error}') from None
    return changes
