# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""The ``hexapod-compliance`` command: demo and benchmarks of the compliance controller."""

import argparse
import sys


def run_demo(_arguments):
    """Print the force tracking of the control core on sand, hard and soft ground."""
    from hexapod_compliance.experiments.point_foot_demo import (
        DESIRED_FORCE, format_table, run_point_foot_comparison, SURFACE_DEPTH)
    print(f'One foot, 100 Hz control, pressing to F_r = {DESIRED_FORCE} N on ground '
          f'{SURFACE_DEPTH} m below the mount\n(point-foot loop: servo, soil, Butterworth '
          'sensor filter, contact detector, force tracking).\n')
    print(format_table(run_point_foot_comparison()))
    return 0


def run_bench(_arguments):
    """Print the core's benchmarks."""
    from hexapod_compliance.experiments import bench
    print(bench.format_bench(bench.bench_fuzzy(), bench.bench_force_tracking()))
    simulations = {robot: bench.bench_simulation(robot) for robot in ('rig', 'hexapod')}
    print(bench.format_hardware_bench(simulations, bench.bench_driver_frames()))
    return 0


def build_parser():
    """Build the argument parser, one sub-command per job."""
    parser = argparse.ArgumentParser(
        prog='hexapod-compliance',
        description='Fuzzy-adaptive compliance control for a hexapod and its two-leg test rig.')
    commands = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')
    demo = commands.add_parser('demo', help='run the control core on simulated ground')
    demo.set_defaults(handler=run_demo)
    bench = commands.add_parser('bench', help='benchmarks, measured side by side')
    bench.set_defaults(handler=run_bench)
    return parser


def main(argv=None):
    """Entry point of ``hexapod-compliance``."""
    arguments = build_parser().parse_args(argv)
    return arguments.handler(arguments)


if __name__ == '__main__':
    sys.exit(main())
