# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""The ROS-free core imports and runs with rclpy made unavailable."""

import subprocess
import sys

CORE_MODULES = (
    'hexapod_compliance.bags.reader',
    'hexapod_compliance.bags.replay',
    'hexapod_compliance.bags.storage',
    'hexapod_compliance.control.accommodation',
    'hexapod_compliance.control.active_compliance',
    'hexapod_compliance.control.adaptive',
    'hexapod_compliance.control.contact_stiffness',
    'hexapod_compliance.control.force_tracking',
    'hexapod_compliance.control.force_distribution',
    'hexapod_compliance.control.fuzzy',
    'hexapod_compliance.control.impedance',
    'hexapod_compliance.control.insertion',
    'hexapod_compliance.control.leg_controller',
    'hexapod_compliance.experiments.lockstep',
    'hexapod_compliance.experiments.metrics',
    'hexapod_compliance.experiments.plots',
    'hexapod_compliance.experiments.replay_timing',
    'hexapod_compliance.experiments.report',
    'hexapod_compliance.experiments.scenarios',
    'hexapod_compliance.experiments.timeseries',
    'hexapod_compliance.hardware.bus',
    'hexapod_compliance.hardware.driver',
    'hexapod_compliance.hardware.monitor',
    'hexapod_compliance.hardware.motor',
    'hexapod_compliance.hardware.protocol',
    'hexapod_compliance.locomotion.body',
    'hexapod_compliance.locomotion.gait',
    'hexapod_compliance.locomotion.kinematics',
    'hexapod_compliance.robot_messages',
    'hexapod_compliance.sensing.contact',
    'hexapod_compliance.sensing.filters',
    'hexapod_compliance.sensing.guard',
    'hexapod_compliance.sim.boards',
    'hexapod_compliance.sim.funnel',
    'hexapod_compliance.sim.models',
    'hexapod_compliance.sim.point_foot',
    'hexapod_compliance.sim.simulation',
    'hexapod_compliance.sim.socketcand_server',
    'hexapod_compliance.sim.soil',
    'hexapod_compliance.sim.terrain',
)

PROBE = f"""
import sys
sys.modules['rclpy'] = None          # any "import rclpy" now raises ImportError
import importlib
for name in {CORE_MODULES!r}:
    importlib.import_module(name)
from hexapod_compliance.control.force_tracking import ForceTrackingController
command = ForceTrackingController().update([0, 0, 5.0], True, [0, 0, -0.2], [0, 0, -0.2],
                                           12.0, 0.01)
assert not any(name == 'rclpy' or name.startswith('rclpy.') for name in sys.modules
               if sys.modules[name] is not None), 'rclpy was imported'
print('ok', command[2])
"""


def test_core_imports_and_runs_without_rclpy():
    result = subprocess.run([sys.executable, '-c', PROBE], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith('ok')
