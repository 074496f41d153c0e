# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
The command line's parameter overrides, ``--set [NODE:]NAME=VALUE``, one spelling everywhere.

A value is read as YAML (``400``, ``adaptive``, ``[0.02, 0, 0]``, ``true``); an integer given
for a parameter whose default is not an integer is a float (``k_d=400`` means 400.0, which a
double parameter needs), in a list too. No ROS here.
"""

import yaml


def parse_overrides(entries, defaults, default_node):
    """
    Parse ``['k_d=400', 'force_filter:cutoff_hz=10']`` into ``{node: {name: value}}``.

    ``defaults`` is ``{node: {name: default}}``; an entry without ``NODE:`` goes to
    ``default_node`` (``None``: typed by the first node that has the parameter). ValueError
    names an entry that is not ``[node:]name=value``.
    """
    changes = {}
    for entry in entries:
        name, separator, text = entry.partition('=')
        if not separator or not name:
            raise ValueError(f'parameter change {entry!r} is not [node:]name=value')
        node, _, parameter = name.rpartition(':')
        node = node or default_node
        owners = [defaults.get(node, {})] if node else defaults.values()
        default = next((d[parameter] for d in owners if parameter in d), None)
        changes.setdefault(node, {})[parameter] = _typed(yaml.safe_load(text), default)
    return changes


def _is_integer(value):
    return isinstance(value, int) and not isinstance(value, bool)


def _typed(value, default):
    """Return ``value`` with its integers as floats where ``default`` is not integer."""
    if isinstance(value, list):
        element = default[0] if isinstance(default, list) and default else None
        return [_typed(v, element) for v in value]
    return float(value) if _is_integer(value) and not _is_integer(default) else value


def ros_arguments(changes):
    """Return ``{node: {name: value}}`` as ROS arguments, ``-p node:name:=value``."""
    arguments = []
    for node, values in changes.items():
        for name, value in values.items():
            text = yaml.safe_dump(value, default_flow_style=True, width=1 << 16)
            text = text.strip().removesuffix('...').strip()
            arguments += ['-p', f'{node}:{name}:={text}']
    return arguments
