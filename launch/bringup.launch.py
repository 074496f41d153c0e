# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Start the node graph of a scenario on a ROS 2 install (what ``hexapod-compliance bringup`` does).

    ros2 launch hexapod_compliance bringup.launch.py scenario:=rig_sand
    ros2 launch hexapod_compliance bringup.launch.py scenario:=rig_sand layout:=nodes
    ros2 launch hexapod_compliance bringup.launch.py scenario:=hardware_rig simulate:=false

``layout:=grouped`` (the default) runs two ``container`` processes, the hardware (the simulator
and the driver, over an in-process CAN bus) and the control nodes; ``layout:=nodes`` a process
per node (``hexapod_compliance.bringup.LAYOUTS``). With ``simulate:=false`` no ``sim_hardware``
is started: ``leg_driver`` talks to the real boards (use a parameter file with
``can_interface: socketcan``, e.g. ``hardware_rig``).
"""

import os

from ament_index_python.packages import get_package_share_directory
from hexapod_compliance.bringup import HARDWARE, LAYOUTS
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = 'hexapod_compliance'


def _nodes(context):
    scenario = LaunchConfiguration('scenario').perform(context)
    simulate = LaunchConfiguration('simulate').perform(context).lower() == 'true'
    layout = LaunchConfiguration('layout').perform(context)
    if layout not in LAYOUTS:
        raise ValueError(f'layout:={layout}: expected one of {", ".join(LAYOUTS)}')
    parameters = os.path.join(get_package_share_directory(PACKAGE), 'config', f'{scenario}.yaml')
    actions = []
    for members in LAYOUTS[layout].values():
        members = [name for name in members if simulate or name != 'sim_hardware']
        if len(members) == 1:
            actions.append(Node(package=PACKAGE, executable=members[0], name=members[0],
                                parameters=[parameters], output='screen'))
        elif members:
            # The simulator and the driver in one process share an in-process bus.
            bus = [{'can_interface': 'virtual'}] if set(HARDWARE) <= set(members) else []
            actions.append(Node(package=PACKAGE, executable='container', arguments=members,
                                parameters=[parameters, *bus], output='screen'))
    return actions


def generate_launch_description():
    """Declare the arguments and the nodes."""
    return LaunchDescription([
        DeclareLaunchArgument('scenario', default_value='rig_sand',
                              description='config/<scenario>.yaml'),
        DeclareLaunchArgument('simulate', default_value='true',
                              description='start the PyBullet stand-in sim_hardware'),
        DeclareLaunchArgument('layout', default_value='grouped',
                              description='grouped (a hardware and a control process) or '
                              'nodes (a process per node)'),
        OpaqueFunction(function=_nodes),
    ])
