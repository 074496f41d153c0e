# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
The DDS environment this package's own tools start rclpy in: discovery kept on the machine.

The experiments, benchmarks and tests set ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` before
``rclpy.init()`` and give it to every process they start. The bring-up keeps a user's discovery
settings (a robot with its operator's station on another machine sets the range and
``ROS_STATIC_PEERS``) and sets LOCALHOST only where no range is given; a robot's ``ros2 run``
keeps its own setting. No ROS here.
"""

import os

LOCAL_DISCOVERY = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}


def keep_dds_local(environment=os.environ):
    """Keep DDS discovery on this machine in ``environment`` (this process's); return it."""
    environment.update(LOCAL_DISCOVERY)
    return environment


def local_environment(**extra):
    """Return a copy of this process's environment for a child: ``extra``, discovery local."""
    return keep_dds_local({**os.environ, **extra})


def keep_user_discovery(environment=os.environ):
    """
    Keep ``environment``'s discovery range, or set LOCALHOST where none is set; return it.

    What the bring-up starts its nodes with, so that the user decides whom they find.
    """
    if not environment.get('ROS_AUTOMATIC_DISCOVERY_RANGE'):
        environment.update(LOCAL_DISCOVERY)
    return environment


DISCOVERY_VARIABLES = ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_STATIC_PEERS',
                       'RMW_IMPLEMENTATION', 'FASTRTPS_DEFAULT_PROFILES_FILE')
"""What decides whom a node's participant finds: what :func:`discovery_settings` reports."""


def discovery_settings(environment):
    """Return ``NAME=value`` of each :data:`DISCOVERY_VARIABLES` in ``environment`` ('unset')."""
    return ', '.join(f'{name}={environment.get(name) or "unset"}'
                     for name in DISCOVERY_VARIABLES)
