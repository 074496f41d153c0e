# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Every parameter file names real nodes and parameters, with values the nodes accept."""

import sys

from hexapod_compliance.bringup import HARDWARE, NODES
from hexapod_compliance.nodes.runner import node_class
from hexapod_compliance.resources import resource_path
import pytest
import yaml

SPECS = {node: node_class(node).PARAMETERS for node in NODES}
"""Every node of the graph: what its ``--help`` and docs/nodes.md list."""
COMMON = {'use_sim_time', 'legs'}
FILES = sorted(p.name for p in resource_path('config').glob('*.yaml'))


@pytest.mark.parametrize('name', FILES)
def test_parameter_files_match_the_nodes(name):
    document = yaml.safe_load(resource_path(f'config/{name}').read_text())
    for node, section in document.items():
        if node == '/**':
            for key in section['ros__parameters']:
                assert key in COMMON | {'robot'}, f'{name}: /** sets {key}'
            continue
        specs = {spec.name: spec for spec in SPECS[node]}
        for key, value in section['ros__parameters'].items():
            assert key in specs or key in COMMON, f'{name}: {node} has no parameter {key}'
            if key in specs:
                spec = specs[key]
                assert type(value) is type(spec.default), f'{name}: {key} has the wrong type'
                assert spec.check(value) is None
                if spec.low is not None:
                    assert spec.low <= value <= spec.high


LAUNCH_STUBS = {
    'ament_index_python': {}, 'launch.actions': {}, 'launch.substitutions': {},
    'ament_index_python.packages': {'get_package_share_directory': lambda package: '/share'},
    'launch': {'LaunchDescription': list},
    'launch_ros': {}, 'launch_ros.actions': {'Node': lambda **action: action},
}


def launched(monkeypatch, **arguments):
    """Return the actions ``bringup.launch.py`` makes for ``arguments`` (launch stubbed out)."""
    import importlib.util
    import types
    for name, attributes in LAUNCH_STUBS.items():
        monkeypatch.setitem(sys.modules, name, types.SimpleNamespace(**attributes))
    configuration = {'scenario': 'rig_sand', 'simulate': 'true', 'layout': 'grouped',
                     **arguments}
    stubs = sys.modules
    stubs['launch.actions'].DeclareLaunchArgument = lambda *a, **k: None
    stubs['launch.actions'].OpaqueFunction = lambda function: function
    stubs['launch.substitutions'].LaunchConfiguration = lambda name: types.SimpleNamespace(
        perform=lambda context: configuration[name])
    spec = importlib.util.spec_from_file_location(
        'bringup_launch', resource_path('launch/bringup.launch.py'))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module._nodes(None)


def test_the_launch_file_starts_the_bring_ups_processes_with_real_executables(monkeypatch):
    import re
    setup = (resource_path('package.xml').parent / 'setup.py').read_text()
    scripts = set(re.findall(r"'(\w+) = hexapod_compliance", setup))
    hardware, control = launched(monkeypatch)
    assert (hardware['executable'], hardware['arguments']) == ('container', list(HARDWARE))
    assert hardware['parameters'][1] == {'can_interface': 'virtual'}
    assert control['arguments'] == [n for n in NODES if n not in HARDWARE]
    assert hardware['parameters'][0] == '/share/config/rig_sand.yaml'
    per_node = launched(monkeypatch, layout='nodes')
    assert [action['executable'] for action in per_node] == list(NODES)
    assert all(action['name'] == action['executable'] for action in per_node)
    assert {action['executable'] for action in per_node} <= scripts and 'container' in scripts
    robot = launched(monkeypatch, simulate='false', scenario='hardware_rig')
    assert robot[0] == {'package': 'hexapod_compliance', 'executable': 'leg_driver',
                        'name': 'leg_driver', 'output': 'screen',
                        'parameters': ['/share/config/hardware_rig.yaml']}
    with pytest.raises(ValueError, match='layout:=one'):
        launched(monkeypatch, layout='one')


def test_the_force_filters_ranges_are_its_cores_bounds():
    """Stated once: on FootForceSettings, read by the node's declarations."""
    from hexapod_compliance.bounds import bounds_of
    from hexapod_compliance.sensing.foot_force import FootForceSettings
    bounded = {spec.name: spec for spec in SPECS['force_filter']
               if spec.name in FootForceSettings.__dataclass_fields__}
    assert len(bounded) == len(FootForceSettings.__dataclass_fields__)
    for name, spec in bounded.items():
        assert (spec.default, spec.low, spec.high) == bounds_of(FootForceSettings, name), name


def parameter_sets():
    from hexapod_compliance.control.force_tracking import ForceTrackingConfig
    from hexapod_compliance.control.insertion import InsertionParameters
    from hexapod_compliance.locomotion.gait import GaitParameters
    from hexapod_compliance.sensing.foot_force import FootForceSettings
    return [ForceTrackingConfig, InsertionParameters, GaitParameters, FootForceSettings]


@pytest.mark.parametrize('kind', parameter_sets(), ids=lambda kind: kind.__name__)
def test_a_parameter_set_takes_its_fields_from_a_node_mapping(kind):
    """As a parameter file writes them: ints for floats and lists for vectors, other keys too."""
    from dataclasses import fields
    defaults = kind()
    mapping = {'legs': ['front'], 'use_sim_time': True}
    for item in fields(kind):
        value = getattr(defaults, item.name)
        if item.type is float and float(value).is_integer():
            value = int(value)
        elif item.type is tuple:
            value = list(value)
        mapping[item.name] = value
    built = kind.from_mapping(mapping)
    assert built == defaults
    for item in fields(kind):
        assert type(getattr(built, item.name)) is type(getattr(defaults, item.name)), item.name
