# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""The ``hexapod-compliance`` command: demo, bring-up and benchmarks."""

import argparse
import sys
import time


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
    from hexapod_compliance.experiments.latency import bench_latency, format_latency
    print(format_latency(bench_latency()))
    return 0


def run_bringup(arguments):
    """Bring the scenario's node graph up (processes, or composed) until Ctrl-C."""
    from hexapod_compliance import bringup
    if arguments.composed:
        return bringup.run_composed(arguments.scenario, arguments.duration)
    log_directory = arguments.log_dir or f'log/bringup-{arguments.scenario}-{int(time.time())}'
    return bringup.run_processes(arguments.scenario, log_directory, arguments.duration)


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
    up = commands.add_parser('bringup', help='start the node graph of a scenario')
    up.add_argument('--scenario', default='rig_sand', help='config/<scenario>.yaml')
    up.add_argument('--composed', action='store_true',
                    help='all nodes in one process on one executor')
    up.add_argument('--duration', type=float, help='stop after this many seconds')
    up.add_argument('--log-dir', help='where each node writes its output')
    up.set_defaults(handler=run_bringup)
    return parser


def main(argv=None):
    """Entry point of ``hexapod-compliance``."""
    arguments = build_parser().parse_args(argv)
    return arguments.handler(arguments)


if __name__ == '__main__':
    sys.exit(main())
