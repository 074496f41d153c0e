# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""The imports go down the layers (test/layers.py), the core imports no ROS, nodes stand alone."""

from importlib import metadata

from layers import imports, is_ros, layer_of, LAYERS, modules, PACKAGE, ROS_FREE, unit_of


def test_every_unit_of_the_package_has_a_layer():
    units = {unit_of(module) for module in modules()} - {None}
    placed = {unit for layer in LAYERS for unit in layer}
    assert units == placed, f'without a layer: {units - placed}; gone: {placed - units}'


def test_imports_only_go_down_the_layers():
    wrong = []
    for module, path in modules().items():
        unit = unit_of(module)
        if unit is None:
            continue
        for line, name in imports(path):
            target = unit_of(name) if name.startswith('hexapod_compliance.') else None
            if target is None or target == unit:
                continue
            if layer_of(target) >= layer_of(unit):
                wrong.append(f'{path.relative_to(PACKAGE.parent)}:{line}: {unit} imports '
                             f'{target} ({name})')
    assert not wrong, 'imports up or across the layers:\n' + '\n'.join(wrong)


def test_the_core_imports_no_ros_at_any_level():
    wrong = [f'{path.relative_to(PACKAGE.parent)}:{line}: {name}'
             for module, path in modules().items() if unit_of(module) in ROS_FREE
             for line, name in imports(path) if is_ros(name)]
    assert not wrong, 'ROS in the ROS-free units:\n' + '\n'.join(wrong)


def test_a_node_module_imports_no_other_node():
    nodes = {entry.value.split(':')[0] for entry in metadata.entry_points(group='console_scripts')
             if entry.value.startswith('hexapod_compliance.nodes.')}
    assert len(nodes) == 11                       # the ten nodes and the container
    wrong = [f'{module} imports {name}' for module in nodes
             for _, name in imports(modules()[module]) if name in nodes - {module}]
    assert not wrong, '\n'.join(wrong)


def test_the_check_sees_a_forbidden_import(tmp_path):
    module = tmp_path / 'gait.py'
    module.write_text('import math\nfrom hexapod_compliance.sim.terrain import Terrain\n'
                      'def f():\n    import rclpy\n')
    found = imports(module)
    assert (2, 'hexapod_compliance.sim.terrain') in found and (4, 'rclpy') in found
    assert layer_of(unit_of(found[1][1])) > layer_of('locomotion') and is_ros(found[2][1])
