# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Every parameter file names real nodes and parameters, with values the nodes accept."""

from hexapod_compliance.control.force_tracking import ForceTrackingConfig
from hexapod_compliance.nodes import (
    body_accommodation, force_filter, gait_generator, impedance_controller, leg_driver,
    sim_hardware)
from hexapod_compliance.resources import resource_path
import pytest
import yaml

MODULES = (body_accommodation, force_filter, gait_generator, impedance_controller, leg_driver,
           sim_hardware)
SPECS = {module.__name__.rsplit('.', 1)[1]: module.STRUCTURAL + module.TUNABLE
         for module in MODULES}
COMMON = {'use_sim_time', 'legs'}
FILES = sorted(p.name for p in resource_path('config').glob('*.yaml')
               if p.name != 'force_tracking.yaml')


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


def test_force_tracking_file_builds_a_valid_controller_config():
    document = yaml.safe_load(resource_path('config/force_tracking.yaml').read_text())
    ForceTrackingConfig.from_mapping(document['impedance_controller']['ros__parameters'])


def test_launch_file_is_valid_python_naming_real_executables():
    import ast
    import re
    source = resource_path('launch/bringup.launch.py').read_text()
    ast.parse(source)
    setup = (resource_path('package.xml').parent / 'setup.py').read_text()
    scripts = set(re.findall(r"'(\w+) = hexapod_compliance", setup))
    names = set(re.findall(r"'(\w+)'", source.split('NODES = ')[1].split(')')[0]))
    assert names | {'sim_hardware'} <= scripts
