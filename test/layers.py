# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
The package's layers, lowest first, and its imports read from the source (no module run).

A unit is a subpackage (``control``) or a top-level module (``frames``) of hexapod_compliance.
A unit may import units of lower layers only, never one of its own layer but itself: the
algorithms do not know the simulator, the bags do not know the experiments, and so on.
"""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / 'hexapod_compliance'
LAYERS = (
    ('bounds', 'frames', 'names', 'freshness', 'robot_messages', 'resources', 'dds_environment',
     'overrides'),
    ('control', 'sensing', 'hardware'),
    ('locomotion',),
    ('sim', 'analysis'),
    ('bags',),
    ('nodes',),
    ('bringup',),
    ('experiments',),
    ('cli',),
)
ROS_FREE = tuple(unit for layer in LAYERS[:LAYERS.index(('bags',)) + 1] for unit in layer)
"""The units under the nodes: no rclpy, no ROS message package, at any level of a module."""
ROS_PACKAGES = ('rclpy', 'builtin_interfaces', 'rcl_interfaces', 'rosgraph_msgs', 'std_srvs',
                'launch', 'launch_ros')


def layer_of(unit):
    """Return the index of ``unit``'s layer."""
    return next(index for index, layer in enumerate(LAYERS) if unit in layer)


def modules():
    """Return ``{dotted module name: path}`` of every module of the package."""
    found = {}
    for path in sorted(PACKAGE.rglob('*.py')):
        parts = path.relative_to(PACKAGE.parent).with_suffix('').parts
        found['.'.join(parts[:-1] if parts[-1] == '__init__' else parts)] = path
    return found


def unit_of(module):
    """Return the unit of a dotted name inside the package (None for the package itself)."""
    parts = module.split('.')
    return parts[1] if len(parts) > 1 else None


def imports(path):
    """Return ``[(line, imported dotted name)]`` of every import in ``path``, at any level."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            if node.module == 'hexapod_compliance':     # from hexapod_compliance import names
                found += [(node.lineno, f'{node.module}.{alias.name}') for alias in node.names]
            else:
                found.append((node.lineno, node.module))
    return found


def is_ros(name):
    """Tell whether an imported name is ROS's (rclpy, a message or service package)."""
    top = name.split('.')[0]
    return top in ROS_PACKAGES or top.endswith(('_msgs', '_interfaces'))
