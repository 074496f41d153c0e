# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""The ROS-free core imports and runs with rclpy made unavailable."""

import subprocess
import sys

from layers import modules, ROS_FREE, unit_of

ROS_FREE_EXPERIMENTS = (
    'hexapod_compliance.experiments.lockstep',
    'hexapod_compliance.experiments.plots',
    'hexapod_compliance.experiments.report',
    'hexapod_compliance.experiments.scenarios',
)
"""The experiments that run without a graph (the others start rclpy inside their functions)."""
CORE_MODULES = tuple(sorted(module for module in modules() if unit_of(module) in ROS_FREE)) + \
    ROS_FREE_EXPERIMENTS
"""Every module of the ROS-free layers (test/layers.py), found, not listed."""

PROBE = f"""
import sys
sys.modules['rclpy'] = None          # any "import rclpy" now raises ImportError
import importlib
for name in {CORE_MODULES!r}:
    importlib.import_module(name)
from hexapod_compliance.control.force_tracking import ForceTrackingController
command = ForceTrackingController().update(0.01, [0, 0, 5.0], True, [0, 0, -0.2],
                                           [0, 0, -0.2], 12.0)
assert not any(name == 'rclpy' or name.startswith('rclpy.') for name in sys.modules
               if sys.modules[name] is not None), 'rclpy was imported'
print('ok', command[2])
"""


def test_core_imports_and_runs_without_rclpy():
    result = subprocess.run([sys.executable, '-c', PROBE], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith('ok')


def test_the_core_is_found_not_listed():
    assert 'hexapod_compliance.frames' in CORE_MODULES
    assert 'hexapod_compliance.sim.terrain' in CORE_MODULES
    assert len(CORE_MODULES) > 45 and not any('.nodes.' in module for module in CORE_MODULES)
