# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""The ``hexapod-compliance`` command: demo, bring-up, experiments, reports and benchmarks."""

import argparse
from pathlib import Path
import shutil
import sys
import time

RIG_SCENARIOS = ('rig_static_sand', 'rig_sand', 'rig_hard', 'rig_soft',
                 'rig_sand_sensor_disturbance', 'rig_sand_command_disturbance', 'rig_mixed')


def run_demo(arguments):
    """
    Bring the graph up on rig_mixed, record a bag, stop, and write the report.

    The report has the measures of the bag and the lockstep comparison of the three
    controllers on every rig scenario, with the paper's figures.
    """
    from hexapod_compliance.bags.reader import bag_records
    from hexapod_compliance.experiments import report
    from hexapod_compliance.experiments.graph_run import run_graph_experiment
    out = Path(arguments.out)
    bag = out / 'rig_mixed_graph'
    if bag.exists():
        shutil.rmtree(bag)
    print(f'1/2  the node graph on rig_mixed under fuzzy_adaptive, recorded to {bag}',
          flush=True)
    run_graph_experiment('rig_mixed', 'fuzzy_adaptive', arguments.duration, bag)
    records = bag_records(bag, settle_s=2.0)
    for record in records:
        _print_record(record)
    print('2/2  lockstep comparison of open_loop, adaptive and fuzzy_adaptive', flush=True)
    path = report.write_report(out, RIG_SCENARIOS, arguments.duration_scale, progress=True,
                               bag_records=records, readings=not arguments.no_readings,
                               command='hexapod-compliance ' + ' '.join(arguments.argv))
    print(f'report: {path.resolve()}')
    return 0


def run_bag(arguments):
    """Salvage a killed recording, or print what a bag holds."""
    from hexapod_compliance.bags.storage import BagError, salvage
    try:
        if arguments.action == 'salvage':
            counts = salvage(arguments.path)
            print('nothing to salvage: the bag is closed' if not counts else
                  f'salvaged {arguments.path}: ' +
                  ', '.join(f'{topic} {count}' for topic, count in sorted(counts.items())))
        else:
            from hexapod_compliance.bags.replay import load_messages
            topics, messages = load_messages(arguments.path)
            span = (messages[-1][0] - messages[0][0]) * 1e-9 if messages else 0.0
            print(f'{arguments.path}: {len(messages)} messages, {span:.2f} s')
            for name, topic in sorted(topics.items()):
                count = sum(1 for m in messages if m[1] == name)
                print(f'  {name:<32} {topic.msgtype:<36} {count:8d}')
    except BagError as error:
        print(f'error: {error}', file=sys.stderr)
        return 2
    return 0


def run_retune(arguments):
    """Replay a recorded walk into the control nodes with other parameters; compare."""
    from hexapod_compliance.experiments import retune
    from hexapod_compliance.experiments.report import write_json
    records = retune.retune(arguments.bag, retune.parse_changes(arguments.set), arguments.out)
    print(retune.format_comparison(records))
    write_json(records, Path(arguments.out) / 'comparison.json')
    return 0


def run_bench(_arguments):
    """Print the benchmarks, measured side by side in one run."""
    from hexapod_compliance.experiments import bench
    print(bench.format_bench(bench.bench_fuzzy(), bench.bench_force_tracking()))
    print(bench.format_force_distribution(bench.bench_force_distribution()))
    print(bench.format_lockstep_bench([bench.bench_lockstep('rig_sand'),
                                       bench.bench_lockstep('hexapod_flat')]))
    simulations = {robot: bench.bench_simulation(robot) for robot in ('rig', 'hexapod')}
    print(bench.format_hardware_bench(simulations, bench.bench_driver_frames()))
    from hexapod_compliance.experiments.latency import bench_latency, format_latency
    print(format_latency(bench_latency()))
    from hexapod_compliance.experiments.graph_load import (format_graph_load, GRAPH_LOAD_RUNS,
                                                           measure_graph)
    print(format_graph_load({
        (scenario, layout): measure_graph(scenario, layout, discovery_probes=probes)
        for scenario, layout, probes in GRAPH_LOAD_RUNS}))
    import tempfile

    from hexapod_compliance.experiments.replay_timing import bench_replay, format_replay
    with tempfile.TemporaryDirectory(prefix='replay-bench-') as directory:
        print(format_replay(bench_replay(directory)))
    with tempfile.TemporaryDirectory(prefix='force-error-bench-') as directory:
        print(bench.format_graph_force_error(bench.bench_graph_force_error(directory)))
    return 0


def run_bringup(arguments):
    """Bring the scenario's node graph up (in processes, or composed) until Ctrl-C."""
    from hexapod_compliance import bringup
    try:
        bringup.scenario_file(arguments.scenario)
        overrides = bringup.override_arguments(arguments.set)
    except (FileNotFoundError, ValueError) as error:
        print(f'hexapod-compliance bringup: {error}', file=sys.stderr)
        return 2
    if arguments.layout == 'composed':
        return bringup.run_composed(arguments.scenario, arguments.duration, overrides)
    log_directory = arguments.log_dir or f'log/bringup-{arguments.scenario}-{int(time.time())}'
    return bringup.run_processes(arguments.scenario, log_directory, arguments.duration,
                                 overrides, arguments.layout)


def _print_record(record):
    from hexapod_compliance.experiments.report import format_table
    print(format_table([record], first=('bag', 'leg') if 'bag' in record and 'leg' in record
                       else ('scenario', 'controller')))


def _checked_settings(command, arguments):
    """Return ``--set``'s ``{node: {name: value}}`` and ``--seeds``' seeds, or None: refused."""
    from hexapod_compliance.experiments.scenarios import scenario
    from hexapod_compliance.experiments.settings import checked_overrides
    try:
        nodes = checked_overrides(arguments.set, scenario(arguments.scenario))
    except ValueError as error:
        print(f'hexapod-compliance {command}: --set refused: {error}', file=sys.stderr)
        return None
    if arguments.seeds < 1:
        print(f'hexapod-compliance {command}: --seeds must be at least 1', file=sys.stderr)
        return None
    return nodes, list(range(arguments.seed, arguments.seed + arguments.seeds))


def _publish_seeds(arguments, records):
    """Print the medians and ranges over the seeds; ``--json`` gets every seed's record."""
    from hexapod_compliance.experiments import report
    aggregated = report.aggregate_seeds(records)
    print(f'medians [min, max] over seeds {records[0]["seed"]}..{records[-1]["seed"]}:')
    print(report.format_table(aggregated))
    if arguments.json:
        report.write_json({'aggregated': aggregated, 'records': records}, arguments.json)
        print(f'measures written to {arguments.json}')


def run_experiment(arguments):
    """Run one scenario under one controller; print and write its measures."""
    from hexapod_compliance.experiments import report
    from hexapod_compliance.experiments.scenarios import INSERTION_LAWS, scenario
    settings = _checked_settings('experiment', arguments)
    if settings is None:
        return 2
    nodes, seeds = settings
    if arguments.graph and len(seeds) > 1:
        print('hexapod-compliance experiment: --seeds is for lockstep runs, not --graph',
              file=sys.stderr)
        return 2
    insertion = scenario(arguments.scenario).insertion_start_s is not None
    if arguments.controller is None:
        arguments.controller = INSERTION_LAWS[0] if insertion else 'fuzzy_adaptive'
    if insertion != (arguments.controller in INSERTION_LAWS):
        print(f'--controller {arguments.controller} does not fit scenario '
              f'{arguments.scenario}: an insertion takes {", ".join(INSERTION_LAWS)}, the other '
              'scenarios a leg mode', file=sys.stderr)
        return 2
    if arguments.graph:
        from hexapod_compliance.experiments.graph_run import run_graph_experiment
        record = run_graph_experiment(arguments.scenario, arguments.controller,
                                      arguments.duration, arguments.bag, nodes=nodes)
        trace = None
    elif len(seeds) > 1:
        _publish_seeds(arguments, report.compare_seeds(
            arguments.scenario, seeds, arguments.duration, True, [arguments.controller], nodes))
        return 0
    else:
        record, trace, _ = report.run_experiment(arguments.scenario, arguments.controller,
                                                 arguments.duration, arguments.seed,
                                                 progress=True, nodes=nodes)
    _print_record(record)
    if arguments.json:
        report.write_json(record, arguments.json)
        print(f'measures written to {arguments.json}')
    if arguments.plots and trace is not None:
        files = report.write_plots(arguments.scenario, {arguments.controller: (record, trace)},
                                   arguments.plots)
        print(f'plots written to {arguments.plots}: {", ".join(files)}')
    return 0


def _publish_table(arguments, records, first=('scenario', 'controller')):
    """Print the records' table; write it (``--markdown``) and the records (``--json``)."""
    from hexapod_compliance.experiments import report
    table = report.format_table(records, first=first)
    print(table)
    if arguments.json:
        report.write_json(records, arguments.json)
    if arguments.markdown:
        with open(arguments.markdown, 'w', encoding='utf-8') as stream:
            stream.write(table + '\n')


def run_compare(arguments):
    """Run every controller on one scenario and print the side-by-side table."""
    from hexapod_compliance.experiments import report
    settings = _checked_settings('compare', arguments)
    if settings is None:
        return 2
    nodes, seeds = settings
    if arguments.study and (nodes or len(seeds) > 1):
        print('--set and --seeds are not for a --study', file=sys.stderr)
        return 2
    obstacle_study = arguments.study and arguments.scenario == 'hexapod_obstacle'
    if (arguments.study and arguments.scenario not in ('insertion', 'hexapod_obstacle')) or \
            (arguments.block_height is not None and not obstacle_study):
        print('--study is the insertion study (--scenario insertion) or the obstacle study '
              '(--scenario hexapod_obstacle, which alone takes --block-height)', file=sys.stderr)
        return 2
    if arguments.study and arguments.scenario == 'insertion':
        _publish_table(arguments, report.insertion_study(seed=arguments.seed, progress=True),
                       first=('offset_y_m', 'offset_z_m', 'law'))
        return 0
    if obstacle_study:
        records = report.obstacle_study(block_height_m=arguments.block_height,
                                        seed=arguments.seed, progress=True)
        _publish_table(arguments, records, first=('block_shift_m', 'controller'))
        print('\n' + report.obstacle_summary(records))
        return 0
    if len(seeds) > 1:
        records = report.compare_seeds(arguments.scenario, seeds, arguments.duration, True,
                                       nodes=nodes)
        _publish_seeds(arguments, records)
        if arguments.markdown:
            with open(arguments.markdown, 'w', encoding='utf-8') as stream:
                stream.write(report.format_table(report.aggregate_seeds(records)) + '\n')
        return 0
    results = report.compare(arguments.scenario, arguments.duration, arguments.seed,
                             progress=True, nodes=nodes)
    _publish_table(arguments, [record for record, _ in results.values()])
    if arguments.plots:
        report.write_plots(arguments.scenario, results, arguments.plots)
    return 0


def run_report(arguments):
    """Measure bags and/or write the full report of lockstep comparisons, or the xi study."""
    from hexapod_compliance.experiments import report
    if arguments.results:
        from hexapod_compliance.experiments.results import TABLES, write_results
        if arguments.bags or arguments.scenarios or arguments.study or arguments.seeds:
            print('hexapod-compliance report --results: takes --tables and --seed only',
                  file=sys.stderr)
            return 2
        started = time.monotonic()
        try:
            written = write_results(arguments.results, arguments.tables or tuple(TABLES),
                                    arguments.seed, progress=True,
                                    command='hexapod-compliance ' + ' '.join(arguments.argv))
        except (OSError, ValueError) as error:
            print(f'hexapod-compliance report --results: {error}', file=sys.stderr)
            return 2
        print(f'{arguments.results}: {", ".join(written)} written in '
              f'{time.monotonic() - started:.0f} s')
        return 0
    if arguments.study == 'xi':
        from hexapod_compliance.experiments.xi_study import write_study
        arguments.seeds = 3 if arguments.seeds is None else arguments.seeds
        if arguments.seeds < 1 or arguments.bags or arguments.scenarios:
            print('hexapod-compliance report --study xi: takes --seeds >= 1, no bags and no '
                  '--scenarios', file=sys.stderr)
            return 2
        started = time.monotonic()
        command = 'hexapod-compliance ' + ' '.join(arguments.argv)
        path, records = write_study(arguments.out, list(range(arguments.seed, arguments.seed +
                                                              arguments.seeds)),
                                    arguments.duration_scale,
                                    made_by=f'Made by `{command}` on {time.strftime("%Y-%m-%d")}.')
        if arguments.json:
            report.write_json(records, arguments.json)
        print(f'{path} written: {len(records)} runs in {time.monotonic() - started:.0f} s')
        return 0
    bag_records = []
    for bag in arguments.bags:
        from hexapod_compliance.bags.reader import bag_records as measure_bag
        records = measure_bag(bag, arguments.settle)
        for record in records:
            _print_record(record)
        bag_records += records
    if arguments.json and bag_records:
        report.write_json(bag_records, arguments.json)
    if arguments.scenarios or not arguments.bags:
        arguments.seeds = 1 if arguments.seeds is None else arguments.seeds
        if arguments.seeds < 1:
            print('hexapod-compliance report: --seeds must be at least 1', file=sys.stderr)
            return 2
        scenarios = arguments.scenarios or list(RIG_SCENARIOS)
        path = report.write_report(arguments.out, scenarios, arguments.duration_scale,
                                   arguments.seed, progress=True, bag_records=bag_records,
                                   readings=not arguments.no_readings,
                                   command='hexapod-compliance ' + ' '.join(arguments.argv),
                                   seeds=arguments.seeds)
        print(f'report written to {path}')
    return 0


def run_reference(arguments):
    """Write docs/nodes.md from the nodes' declarations; with --check, say if it is stale."""
    from hexapod_compliance.nodes import reference
    if arguments.check:
        reason = reference.check(arguments.out)
        print(reason or f'{arguments.out} is up to date')
        return 1 if reason else 0
    text = reference.generate()
    with open(arguments.out, 'w') as file:
        file.write(text)
    print(f'{arguments.out} written')
    return 0


def build_parser():
    """Build the argument parser, one sub-command per job."""
    parser = argparse.ArgumentParser(
        prog='hexapod-compliance',
        description='Fuzzy-adaptive compliance control for a hexapod and its two-leg test rig.')
    commands = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')
    demo = commands.add_parser('demo', help='graph on rig_mixed with a bag, then the report')
    demo.add_argument('--out', default='report', help='directory of the report and the bag')
    demo.add_argument('--duration', type=float, default=24.0,
                      help='simulated seconds of the graph run')
    demo.add_argument('--duration-scale', type=float, default=1.0,
                      help='shorten every lockstep run by this factor')
    demo.add_argument('--no-readings', action='store_true',
                      help='leave out the study of the readings of the paper')
    demo.set_defaults(handler=run_demo)
    tuning = commands.add_parser('retune', help='replay a bag into the control nodes with '
                                 'other parameters and compare their answers')
    tuning.add_argument('bag', help="a recording with the control loop's inputs and outputs")
    tuning.add_argument('--set', action='append', default=[], metavar='[NODE:]NAME=VALUE',
                        help='a changed parameter (node: impedance_controller by default)')
    tuning.add_argument('--out', default='retune', help='where the new recording goes')
    tuning.set_defaults(handler=run_retune)
    bags = commands.add_parser('bag', help='salvage a killed recording, or show a bag')
    bags.add_argument('action', choices=('salvage', 'info'))
    bags.add_argument('path', help='the bag directory')
    bags.set_defaults(handler=run_bag)
    bench = commands.add_parser('bench', help='benchmarks, measured side by side')
    bench.set_defaults(handler=run_bench)
    up = commands.add_parser('bringup', help='start the node graph of a scenario')
    up.add_argument('--scenario', default='rig_sand', help='config/<scenario>.yaml')
    from hexapod_compliance.bringup import DEFAULT_LAYOUT, LAYOUTS
    up.add_argument('--layout', choices=(*LAYOUTS, 'composed'), default=DEFAULT_LAYOUT,
                    help='grouped: a hardware and a control process (the default); nodes: a '
                    'process per node; composed: every node in this one process')
    up.add_argument('--duration', type=float, help='stop after this many seconds')
    up.add_argument('--log-dir', help='where each node writes its output')
    up.add_argument('--set', action='append', default=[], metavar='[NODE:]NAME=VALUE',
                    help="a parameter instead of the scenario file's (a bare NAME: every node)")
    up.set_defaults(handler=run_bringup)
    from hexapod_compliance.control.force_tracking import MODES
    from hexapod_compliance.experiments.scenarios import INSERTION_LAWS, SCENARIOS
    experiment = commands.add_parser('experiment', help='run one scenario under one controller')
    experiment.add_argument('--scenario', required=True, choices=sorted(SCENARIOS))
    experiment.add_argument('--controller', choices=MODES + INSERTION_LAWS,
                            help="the legs' mode (default fuzzy_adaptive), or on the insertion "
                            'the law (default normal_tangent)')
    experiment.add_argument('--duration', type=float, help='simulated seconds (default: the '
                            "scenario's own)")
    experiment.add_argument('--seed', type=int, default=0, help='seeds the sensor noise')
    experiment.add_argument('--seeds', type=int, default=1, help='run seeds SEED..SEED+N-1: '
                            'medians and [min, max] in the table, every seed in --json')
    experiment.add_argument('--set', action='append', default=[], metavar='[NODE:]NAME=VALUE',
                            help="a parameter instead of the scenario file's (a bare NAME: "
                            'every node that has it), checked before the run')
    experiment.add_argument('--json', help='write the measures to this file')
    experiment.add_argument('--plots', help='write the figures into this directory')
    experiment.add_argument('--graph', action='store_true',
                            help='run through the node graph (processes) and record a bag')
    experiment.add_argument('--bag', help='with --graph: the bag directory to write')
    experiment.set_defaults(handler=run_experiment)
    comparison = commands.add_parser('compare', help='every controller on one scenario')
    comparison.add_argument('--scenario', required=True, choices=sorted(SCENARIOS))
    comparison.add_argument('--duration', type=float)
    comparison.add_argument('--seed', type=int, default=0)
    comparison.add_argument('--seeds', type=int, default=1, help='run seeds SEED..SEED+N-1: '
                            'medians and [min, max] in the table, every seed in --json')
    comparison.add_argument('--set', action='append', default=[], metavar='[NODE:]NAME=VALUE',
                            help="a parameter instead of the scenario file's (a bare NAME: "
                            'every node that has it), checked before the run')
    comparison.add_argument('--json', help='write the measures to this file')
    comparison.add_argument('--markdown', help='write the table to this file')
    comparison.add_argument('--plots', help='write the figures into this directory')
    comparison.add_argument('--study', action='store_true', help='insertion: both laws (and '
                            'eq. 6 as written) from hole offsets across the funnel mouth; '
                            'hexapod_obstacle: every controller with the block at 20 places '
                            'over a stride')
    comparison.add_argument('--block-height', type=float,
                            help="with hexapod_obstacle --study: the block's height, m")
    comparison.set_defaults(handler=run_compare)
    reporting = commands.add_parser('report', help='measure bags; write the full report')
    reporting.add_argument('bags', nargs='*', help='rosbag2 directories to measure')
    reporting.add_argument('--settle', type=float, default=2.0,
                           help='seconds at the start of a bag left out of the measures')
    reporting.add_argument('--json', help="write the bags' measures to this file")
    reporting.add_argument('--scenarios', nargs='*', choices=sorted(SCENARIOS),
                           help='lockstep comparisons for the report (default: all rig ones '
                           'when no bag is given)')
    reporting.add_argument('--out', default='report', help='directory of report.md')
    reporting.add_argument('--duration-scale', type=float, default=1.0,
                           help='shorten every lockstep run by this factor')
    reporting.add_argument('--seed', type=int, default=0)
    reporting.add_argument('--no-readings', action='store_true',
                           help='leave out the study of the readings of the paper')
    reporting.add_argument('--study', choices=('xi',), help='xi: the study of xi0 on the '
                           "rig's terrains (xi_study.md and its figures; 540 runs, about 25 "
                           'minutes on two cores with 3 seeds)')
    reporting.add_argument('--seeds', type=int, help='seeds SEED..SEED+N-1 of every run '
                           '(default: 1, and 3 for --study); the findings are judged on their '
                           'ranges')
    reporting.add_argument('--results', metavar='FILE', help='write the measured tables of '
                           'docs/results.md (between its report markers) into FILE instead')
    reporting.add_argument('--tables', nargs='*',
                           choices=('rig', 'hexapod', 'obstacle', 'insertion'),
                           help='with --results: these tables only (default: all; about 10 '
                           'minutes on two cores)')
    reporting.set_defaults(handler=run_report)
    nodes_reference = commands.add_parser(
        'reference', help="write docs/nodes.md from the nodes' own declarations")
    nodes_reference.add_argument('--out', default='docs/nodes.md', help='the file to write')
    nodes_reference.add_argument('--check', action='store_true',
                                 help='write nothing; exit 1 if the file is stale')
    nodes_reference.set_defaults(handler=run_reference)
    return parser


def main(argv=None):
    """Entry point of ``hexapod-compliance``."""
    argv = sys.argv[1:] if argv is None else list(argv)
    arguments = build_parser().parse_args(argv)
    arguments.argv = argv
    return arguments.handler(arguments)


if __name__ == '__main__':
    sys.exit(main())
