# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""The ``main()`` of every node: ``--help`` lists the parameters, then the Jazzy spin idiom."""

import argparse
import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.utilities import remove_ros_args


def parameter_help(specs):
    """Format parameter specs as help text: name, default, range or choices, description."""
    lines = ['parameters (set with --ros-args -p NAME:=VALUE or --params-file FILE):']
    for spec in specs:
        allowed = f' [{spec.low}, {spec.high}]' if spec.low is not None else ''
        allowed += f' one of {", ".join(spec.choices)}' if spec.choices else ''
        fixed = ' (read-only at run time)' if spec.read_only else ''
        lines.append(f'  {spec.name} = {spec.default!r}{allowed}{fixed}\n      {spec.description}')
    return '\n'.join(lines)


def run(node_class, specs, args=None):
    """Parse ``--help``, start rclpy, spin ``node_class()`` until Ctrl-C or shutdown."""
    argv = list(sys.argv if args is None else args)
    parser = argparse.ArgumentParser(
        prog=node_class.NAME, description=sys.modules[node_class.__module__].__doc__,
        epilog=parameter_help(specs), formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.parse_args(remove_ros_args(argv)[1:])
    rclpy.init(args=argv)
    node = None
    try:
        node = node_class()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        # A take interrupted by the shutdown that Ctrl-C/SIGTERM started is not an error.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
