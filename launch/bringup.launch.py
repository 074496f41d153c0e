# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Start the node graph of a scenario on a ROS 2 install (what ``hexapod-compliance bringup`` does).

    ros2 launch hexapod_compliance bringup.launch.py scenario:=rig_sand
    ros2 launch hexapod_compliance bringup.launch.py scenario:=rig_sand simulate:=false

With ``simulate:=false`` no ``sim_hardware`` is started: ``leg_driver`` talks to the real
boards (use a parameter file with ``can_interface: socketcan``, e.g. ``hardware_rig``).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

NODES = ('leg_driver', 'force_filter', 'impedance_controller', 'gait_generator',
         'body_accommodation', 'diagnostics_monitor')


def _nodes(context):
    scenario = LaunchConfiguration('scenario').perform(context)
    parameters = os.path.join(get_package_share_directory('hexapod_compliance'), 'config',
                              f'{scenario}.yaml')
    actions = [Node(package='hexapod_compliance', executable='sim_hardware',
                    name='sim_hardware', parameters=[parameters], output='screen',
                    condition=IfCondition(LaunchConfiguration('simulate')))]
    actions += [Node(package='hexapod_compliance', executable=name, name=name,
                     parameters=[parameters], output='screen') for name in NODES]
    return actions


def generate_launch_description():
    """Declare the arguments and the nodes."""
    return LaunchDescription([
        DeclareLaunchArgument('scenario', default_value='rig_sand',
                              description='config/<scenario>.yaml'),
        DeclareLaunchArgument('simulate', default_value='true',
                              description='start the PyBullet stand-in sim_hardware'),
        OpaqueFunction(function=_nodes),
    ])
