# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
``container``: several of the package's nodes in one process, spun on one executor.

``container sim_hardware leg_driver --ros-args --params-file config/rig_sand.yaml`` runs the
nodes named as ``bringup --composed`` runs all of them: one interpreter and one DDS
participant, so what they send one another does not leave the process, and a process's fixed
costs (its executor's wake-ups, its participant's threads) are paid once. The bring-up's
``grouped`` layout starts two (``hardware`` and ``control``); on a ROS install, ``ros2 run
hexapod_compliance container ...`` does the same. Each node keeps its name, parameters and
topics; a node that rejoins the graph remakes every node of its container.
"""

import argparse
import sys

from hexapod_compliance.nodes.runner import node_class, run_until_signalled
from rclpy.utilities import remove_ros_args

NAME = 'container'


def main(args=None):
    """Run the nodes named on the command line in this process."""
    argv = list(sys.argv if args is None else args)
    parser = argparse.ArgumentParser(prog=NAME, description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('nodes', nargs='+', help='node executables, e.g. sim_hardware leg_driver')
    names = parser.parse_args(remove_ros_args(argv)[1:]).nodes
    if len(set(names)) != len(names):
        parser.error(f'a node named twice: {" ".join(names)}')
    try:
        classes = [node_class(name) for name in names]
    except ValueError as error:
        parser.error(str(error))
    run_until_signalled(classes, argv)


if __name__ == '__main__':
    main()
