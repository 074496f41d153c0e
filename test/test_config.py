# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Every parameter file names real nodes and parameters, with values the nodes accept."""

from hexapod_compliance.control.force_tracking import ForceTrackingConfig
from hexapod_compliance.nodes import leg_driver, sim_hardware
from hexapod_compliance.resources import resource_path
import pytest
import yaml

SPECS = {'leg_driver': leg_driver.STRUCTURAL + leg_driver.TUNABLE,
         'sim_hardware': sim_hardware.STRUCTURAL + sim_hardware.TUNABLE}
COMMON = {'use_sim_time', 'legs'}


@pytest.mark.parametrize('name', ['hardware_rig.yaml', 'sim_rig.yaml'])
def test_hardware_parameter_files_match_the_nodes(name):
    document = yaml.safe_load(resource_path(f'config/{name}').read_text())
    for node, section in document.items():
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
