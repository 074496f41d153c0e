# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Experiments, comparisons and the report: the answer to "does it do what the paper shows?".

:func:`run_experiment` runs one scenario under one controller in lockstep and measures it;
:func:`compare` runs every controller; :func:`write_plots` draws the paper's figures for a
comparison; :func:`write_report` ties a table of every scenario, the readings of the paper
that were tried, the pictures and (optionally) the measures of a recorded bag into
``report.md``.
"""

from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
import json
import math
import multiprocessing
import os
from pathlib import Path

from hexapod_compliance.analysis.metrics import evaluate
from hexapod_compliance.experiments import plots
from hexapod_compliance.experiments.lockstep import LockstepExperiment
from hexapod_compliance.experiments.scenarios import scenario as find_scenario
from hexapod_compliance.sim.terrain import parse_obstacles
import numpy as np

METRIC_COLUMNS = (
    ('rise_time_s', 'rise [s]', '{:.2f}'), ('lag_s', 'lag [s]', '{:.3f}'),
    ('early_iae_ns', 'IAE 1 s [N s]', '{:.2f}'), ('overshoot_pct', 'overshoot [%]', '{:.1f}'),
    ('steady_state_error_pct', 'steady err [%]', '{:.2f}'),
    ('force_rms_error_n', 'rms err [N]', '{:.2f}'),
    ('body_height_fluctuation_mm', 'height p-p [mm]', '{:.1f}'),
    ('attitude_fluctuation_deg', 'attitude p-p [deg]', '{:.2f}'),
    ('energy_j', 'energy [J]', '{:.1f}'), ('slip_m', 'slip [mm]', '{:.2f}'),
    ('swing_force_peak_n', 'swing F_x peak [N]', '{:.1f}'))
INSERTION_COLUMNS = (
    ('inserted', 'inserted', '{}'), ('insertion_time_s', 'time to insert [s]', '{:.1f}'),
    ('contact_lost_s', 'contact lost [s]', '{:.2f}'),
    ('normal_force_rms_error_n', 'F_n rms err [N]', '{:.2f}'),
    ('attitude_fluctuation_deg', 'attitude p-p [deg]', '{:.2f}'))
"""Columns of an insertion's table."""
FIRST_TITLES = {'offset_y_m': 'hole y [m]', 'offset_z_m': 'hole z [m]',
                'block_shift_m': 'block shift [m]'}
"""Headers of the labelling columns that are not a scenario or a controller."""
"""Columns of the tables: metric name, header, format (slip is shown in mm)."""

READINGS = (
    ('as built (defaults)', {}),
    ('xi(k) = xi0 + dxi (absolute)', {'impedance_controller': {'xi_update': 'absolute'}}),
    ('beta = 1 mm^2 (1e-6 m^2)', {'impedance_controller': {'beta': 1.0e-6}}),
    ('k_e_hat(0) = 2e5 N/m', {'impedance_controller': {'k_e0': 2.0e5}}),
    ('fixed contact stiffness (no pressing observer)',
     {'impedance_controller': {'pressing_stiffness': 'fixed'}}),
    ('x_r as a trajectory (eq. 3 literally)',
     {'impedance_controller': {'reference_form': 'trajectory'}}),
    ('F_r stepped at touchdown (50 ms ramp)', {'gait_generator': {'load_ramp_s': 0.05}}),
)
"""Readings of the paper tried on the walk on sand: label, and what changes in the scenario's
file (``{node: {name: value}}``; the force tracking takes any ``ForceTrackingConfig`` field)."""


def run_experiment(name, controller, duration_s=None, seed=0, progress=False, keep_frame=False,
                   nodes=None):
    """
    Run scenario ``name`` under ``controller`` in lockstep.

    Returns ``(record, trace, frame)``: the JSON record (``scenario``, ``controller``, the run's
    settings and every measure), the :class:`~hexapod_compliance.analysis.timeseries.Trace`,
    and a rendered picture of the end of the run (None unless ``keep_frame``). ``nodes``
    ``{node: {parameter: value}}`` replaces parameters of the scenario's file.
    """
    scenario = find_scenario(name)
    if nodes:
        scenario = replace(scenario, overrides={**scenario.overrides, **nodes})
    with LockstepExperiment(scenario, controller, seed) as experiment:
        trace = experiment.run(duration_s, progress)
        frame = experiment.simulation.render() if keep_frame else None
    record = {'scenario': name, 'controller': controller, 'seed': int(seed),
              'runner': 'lockstep', 'figure': scenario.figure,
              'duration_s': float(trace.body['time'][-1]) if len(trace.body) else 0.0,
              'measured_leg': scenario.measured_leg,
              **evaluate(trace, scenario.measured_leg, scenario.settle_s, scenario.step_time)}
    if nodes:
        record['nodes'] = {node: dict(values) for node, values in nodes.items()}
    return record, trace, frame


def _run_job(job):
    record, trace, _ = run_experiment(**job)
    return record, trace


def _run_record(job):
    return run_experiment(**job)[0]


def run_many(jobs, workers=None, record_only=False):
    """
    Run ``run_experiment`` keyword arguments, in parallel processes; ``[(record, trace)]``.

    Each lockstep run is independent and single-threaded, so they share the machine's cores
    (``workers``: default the number of cores). Processes are spawned, not forked: the caller
    may hold DDS threads. ``record_only``: return the records alone (no trace crosses back).
    """
    jobs = list(jobs)
    job = _run_record if record_only else _run_job
    workers = min(len(jobs), workers or os.cpu_count() or 1)
    if workers <= 1:
        return [job(arguments) for arguments in jobs]
    context = multiprocessing.get_context('spawn')
    with ProcessPoolExecutor(workers, mp_context=context) as pool:
        return list(pool.map(job, jobs, chunksize=1))


def compare(name, duration_s=None, seed=0, progress=False, controllers=None, nodes=None):
    """
    Run the controllers compared on scenario ``name``; ``{controller: (record, trace)}``.

    ``nodes`` ``{node: {parameter: value}}`` replaces parameters of the scenario's file.
    """
    controllers = find_scenario(name).controllers if controllers is None else controllers
    return dict(zip(controllers, run_many(_jobs(name, controllers, duration_s, [seed], progress,
                                                nodes))))


def _jobs(name, controllers, duration_s, seeds, progress, nodes):
    """Return the :func:`run_experiment` arguments of every seed and controller."""
    return [{'name': name, 'controller': controller, 'duration_s': duration_s, 'seed': seed,
             'progress': progress, 'nodes': nodes}
            for seed in seeds for controller in controllers]


def compare_seeds(name, seeds, duration_s=None, progress=False, controllers=None, nodes=None):
    """
    Run the controllers on scenario ``name`` once per seed of ``seeds``; return every record.

    All the runs share the machine's cores (:func:`run_many`).
    """
    controllers = find_scenario(name).controllers if controllers is None else controllers
    return [record for record, _ in run_many(_jobs(name, controllers, duration_s, seeds,
                                                   progress, nodes))]


def aggregate_seeds(records, keys=('scenario', 'controller')):
    """
    Return one record per ``keys``: every measure's median over the seeds, and its range.

    A measure ``m`` becomes the median of its finite values, with ``m_range`` ``(min, max)``;
    a yes/no measure (``inserted``) becomes ``'k of n'``. ``seeds`` lists the seeds. Records
    keep the order of their first seed.
    """
    groups = {}
    for record in records:
        groups.setdefault(tuple(record.get(key) for key in keys), []).append(record)
    aggregated = []
    for group in groups.values():
        summary = {key: group[0].get(key) for key in keys}
        summary['seeds'] = [record.get('seed') for record in group]
        for metric in {name for record in group for name in record}:
            values = [record.get(metric) for record in group]
            if metric not in keys and all(isinstance(v, bool) for v in values):
                summary[metric] = f'{sum(values)} of {len(values)}'
                continue
            numbers = [float(v) for v in values if isinstance(v, (int, float))
                       and not isinstance(v, bool)]
            if metric in keys or metric == 'seed' or len(numbers) != len(values):
                continue
            finite = [v for v in numbers if math.isfinite(v)]
            summary[metric] = float(np.median(finite)) if finite else math.nan
            summary[f'{metric}_range'] = (min(finite), max(finite)) if finite else None
        aggregated.append(summary)
    return aggregated


INSERTION_OFFSETS = ((0.04, 0.015), (-0.05, 0.0), (0.0, -0.025), (0.03, -0.02), (-0.035, 0.02),
                     (0.045, 0.0))
"""Hole axis offsets (y, z) from the tube's axis (m) of the insertion study: across the mouth."""


def insertion_study(offsets=INSERTION_OFFSETS, seed=0, progress=False):
    """
    Run both laws, and eq. 6 with n = f/|f| as written, from each offset; return the records.

    The mouth is 82.5 mm in radius: from 52 mm off on, the tube's rim meets the plate's face
    instead of the cone. Each record has ``offset_y_m``, ``offset_z_m`` and ``law``.
    """
    variants = (('normal_tangent', {}), ('linear', {}),
                ('normal_tangent', {'friction_coefficient': 0.0}))
    jobs, labels = [], []
    gap = find_scenario('insertion').parameters('sim_hardware')['funnel_offset_m'][0]
    for y, z in offsets:
        for law, accommodation in variants:
            nodes = {'sim_hardware': {'funnel_offset_m': [gap, y, z]},
                     'body_accommodation': accommodation}
            jobs.append({'name': 'insertion', 'controller': law, 'seed': seed,
                         'progress': progress, 'nodes': nodes})
            labels.append((y, z, law if not accommodation else f'{law} (n = f/|f|)'))
    records = []
    for (y, z, label), (record, _) in zip(labels, run_many(jobs)):
        records.append({**record, 'offset_y_m': y, 'offset_z_m': z, 'law': label})
    return records


OBSTACLE_SHIFTS = tuple(round(-0.075 + 0.15 * index / 19, 5) for index in range(20))
"""Shifts (m, along x) of hexapod_obstacle's block in the obstacle study: 7.5 cm nearer to
7.5 cm further, over more than a stride, at steps that no stride divides."""
SWING_FORCE_LIMIT_N = 40.0
"""The obstacle's bar: no swing force along the body's x above this (the stated limit)."""


def obstacle_study(shifts=OBSTACLE_SHIFTS, block_height_m=None, seed=0, progress=False):
    """
    Run hexapod_obstacle's controllers with its block moved by each shift; return the records.

    Which foot meets the block, and how, turns on where the block lies in the stride, so one
    position proves little. Each record has ``block_shift_m``, ``block_height_m`` and
    ``travelled_m`` (the body's x at the end: a stalled gait shows).
    """
    scenario = find_scenario('hexapod_obstacle')
    (block,) = parse_obstacles(scenario.parameters('sim_hardware')['obstacles'])
    height = block.height if block_height_m is None else float(block_height_m)
    jobs, job_shifts = [], []
    for shift in shifts:
        placed = f'{block.x_start + shift:.5f}:{block.x_end + shift:.5f}:{height:.5f}'
        parse_obstacles(placed)                    # a bad height is refused before any run
        for controller in scenario.controllers:
            jobs.append({'name': 'hexapod_obstacle', 'controller': controller, 'seed': seed,
                         'progress': progress, 'nodes': {'sim_hardware': {'obstacles': placed}}})
            job_shifts.append(shift)
    return [{**record, 'block_shift_m': shift, 'block_height_m': height,
             'travelled_m': float(trace.body['x'][-1])}
            for shift, (record, trace) in zip(job_shifts, run_many(jobs))]


def obstacle_summary(records):
    """Return a Markdown table per controller: median (min-max) of the obstacle's measures."""
    measures = (('swing_force_peak_n', 'swing F_x peak [N]', 1.0),
                ('attitude_fluctuation_deg', 'attitude p-p [deg]', 1.0),
                ('body_height_fluctuation_mm', 'height p-p [mm]', 1.0),
                ('slip_m', 'slip [mm]', 1000.0), ('travelled_m', 'travelled [m]', 1.0))
    lines = ['| controller | positions | ' + ' | '.join(title for _, title, _ in measures) +
             f' | peaks above {SWING_FORCE_LIMIT_N:g} N |', '|' + '---|' * (len(measures) + 3)]
    for controller in dict.fromkeys(r['controller'] for r in records):
        rows = [r for r in records if r['controller'] == controller]
        cells = []
        for name, _, scale in measures:
            values = scale * np.array([r[name] for r in rows], dtype=float)
            cells.append(f'{np.median(values):.2f} ({values.min():.2f}-{values.max():.2f})')
        above = sum(r['swing_force_peak_n'] > SWING_FORCE_LIMIT_N for r in rows)
        lines.append(f'| {controller} | {len(rows)} | ' + ' | '.join(cells) + f' | {above} |')
    return '\n'.join(lines)


def _cell(value, form):
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return '-'
    return form.format(value)


def format_table(records, first=('scenario', 'controller'), columns=None):
    """
    Format records (dicts of measures) as a Markdown table (insertion measures if any).

    A measure with a ``<measure>_range`` (:func:`aggregate_seeds`) shows it: ``median [min,
    max]``. ``columns`` ``(measure, title, format)`` replaces the default ones.
    """
    if columns is None:
        columns = INSERTION_COLUMNS if any('inserted' in r for r in records) \
            else METRIC_COLUMNS
    header = [FIRST_TITLES.get(name, name) for name in first] + \
        [title for _, title, _ in columns]
    lines = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    for record in records:
        cells = [str(record.get(name, '')).replace('|', '\\|') for name in first]
        for metric, _, form in columns:
            scale = 1000.0 if metric == 'slip_m' else 1.0
            value = record.get(metric)
            number = isinstance(value, (int, float)) and not isinstance(value, bool)
            cell = _cell(scale * value if number else value, form)
            spread = record.get(f'{metric}_range')
            if spread is not None and cell != '-':
                cell += f' [{_cell(scale * spread[0], form)}, {_cell(scale * spread[1], form)}]'
            cells.append(cell)
        lines.append('| ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


def write_plots(name, results, directory):
    """Draw the figures of one comparison into ``directory``; return the file names."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    scenario = find_scenario(name)
    traces = {controller: trace for controller, (_, trace) in results.items()}
    if scenario.insertion_start_s is not None:
        return [Path(plots.insertion_plot(traces, directory / f'{name}_fig8.png',
                                          f'{name}: tool force and body ({scenario.figure})'))
                .name]
    events = [(start, f'{value:g} N') for _, start, _, value in
              scenario.sensor_spikes + scenario.force_overrides]
    files = [
        plots.force_plot(traces, scenario.measured_leg, directory / f'{name}_force.png',
                         f'{name}: {scenario.measured_leg} foot force ({scenario.figure})',
                         events),
        plots.height_plot(traces, directory / f'{name}_height.png',
                          title=f'{name}: body height'),
        plots.power_energy_plot(traces, directory / f'{name}_energy.png',
                                title=f'{name}: power and energy'),
    ]
    if scenario.robot == 'hexapod':
        files.append(plots.attitude_plot(traces, directory / f'{name}_attitude.png',
                                         f'{name}: roll and pitch'))
        for controller, trace in traces.items():
            files.append(plots.leg_forces_plot(
                trace, directory / f'{name}_{controller}_leg_forces.png',
                f"{name}: every leg's force and F_r ({controller})"))
            files.append(plots.sinkage_plot(
                trace, directory / f'{name}_{controller}_sinkage.png',
                f'{name}: stance feet in the soil ({controller})'))
    if 'fuzzy_adaptive' in traces:
        files.append(plots.estimates_plot(traces['fuzzy_adaptive'], scenario.measured_leg,
                                          directory / f'{name}_estimates.png',
                                          f'{name}: xi and ground estimates (fuzzy_adaptive)'))
    return [Path(f).name for f in files]


def readings_study(duration_s=None, seed=0, progress=False, name='rig_sand'):
    """Run adaptive and fuzzy_adaptive under each of :data:`READINGS`; return records."""
    jobs, labels = [], []
    for label, nodes in READINGS:
        for controller in ('adaptive', 'fuzzy_adaptive'):
            jobs.append({'name': name, 'controller': controller, 'duration_s': duration_s,
                         'seed': seed, 'progress': progress, 'nodes': nodes})
            labels.append(label)
    records = []
    for label, (record, _) in zip(labels, run_many(jobs)):
        record['reading'] = label
        records.append(record)
    return records


def write_json(record, path):
    """Write one record (or a list) as JSON, NaN written as null."""
    def clean(value):
        if isinstance(value, float) and not math.isfinite(value):
            return None
        if isinstance(value, dict):
            return {k: clean(v) for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return [clean(v) for v in value]
        return value
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps(clean(record), indent=2) + '\n', encoding='utf-8')
    return path


def _find(records, scenario, controller):
    return next((r for r in records if r['scenario'] == scenario and
                 r['controller'] == controller), None)


def _value(record, name):
    value = None if record is None else record.get(name)
    return value if isinstance(value, (int, float)) and math.isfinite(value) else math.nan


def _spread(record, name):
    """Return ``(min, max)`` of ``name`` over the record's seeds (one seed: the value twice)."""
    spread = None if record is None else record.get(f'{name}_range')
    return tuple(spread) if spread else (_value(record, name),) * 2


def _shown(record, name, form='{:.2f}'):
    low, high = _spread(record, name)
    value = form.format(_value(record, name))
    return value if low == high else f'{value} [{form.format(low)}, {form.format(high)}]'


def the_bar(records):
    """
    Judge the paper's findings (DESIGN section 5) on the records: ``[(finding, measured, met)]``.

    ``met`` is None where the records needed are missing.
    """
    checks = []

    def check(finding, needed, measured, met):
        if any(r is None for r in needed):
            checks.append((finding, 'not run', None))
        else:
            checks.append((finding, measured, bool(met)))
    fuzzy, adaptive, open_loop = (_find(records, 'rig_sand', c) for c in
                                  ('fuzzy_adaptive', 'adaptive', 'open_loop'))
    rise_f = _value(fuzzy, 'rise_time_s')
    check('rise time on sand, fuzzy_adaptive, about 0.4 s or better', [fuzzy],
          f"{_shown(fuzzy, 'rise_time_s')} s, bounded by the load ramp's own "
          f"{_value(fuzzy, 'reference_rise_s'):.2f} s (the loop's lag "
          f"{_shown(fuzzy, 'lag_s', '{:.3f}')} s)", rise_f <= 0.45)
    check('fuzzy_adaptive rises clearly faster than adaptive on sand (by 10 % or more, at '
          "every seed: its slowest rise within 0.9 times adaptive's fastest)",
          [fuzzy, adaptive], f"{_shown(fuzzy, 'rise_time_s')} s against "
          f"{_shown(adaptive, 'rise_time_s')} s",
          _spread(fuzzy, 'rise_time_s')[1] <= 0.9 * _spread(adaptive, 'rise_time_s')[0])
    static = _find(records, 'rig_static_sand', 'fuzzy_adaptive')
    error = _value(static, 'steady_state_error_pct')
    check('steady-state error under 0.4 % in static support', [static], f'{error:.2f} %',
          error < 0.4)
    height_f = _value(fuzzy, 'body_height_fluctuation_mm')
    height_o = _value(open_loop, 'body_height_fluctuation_mm')
    check('body height fluctuation far below open loop on sand (a third or less)',
          [fuzzy, open_loop], f'{height_f:.1f} mm against {height_o:.1f} mm open loop',
          height_f <= height_o / 3.0)
    energy_f, energy_o = _value(fuzzy, 'energy_j'), _value(open_loop, 'energy_j')
    check('energy lower than open loop on sand', [fuzzy, open_loop],
          f'{energy_f:.1f} J against {energy_o:.1f} J', energy_f < energy_o)
    slip = _value(fuzzy, 'slip_m')
    check('no slip on sand (a loaded foot moves under 2 mm)', [fuzzy],
          f'{1000.0 * slip:.2f} mm', slip < 2e-3)
    for name in ('rig_sand_sensor_disturbance', 'rig_sand_command_disturbance'):
        disturbed = _find(records, name, 'fuzzy_adaptive')
        height = _value(disturbed, 'body_height_fluctuation_mm')
        error = _value(disturbed, 'steady_state_error_pct')
        check(f'{name}: only small deviations (height p-p within 1.5 x the undisturbed '
              "walk's, steady error under 2 %)", [disturbed, fuzzy],
              f'height {height:.1f} mm against {height_f:.1f} mm, steady error {error:.2f} %',
              height <= 1.5 * height_f and error < 2.0)
    return checks


def findings_table(records):
    """Return :func:`the_bar` of ``records`` as a Markdown table: finding, measured, met."""
    lines = ['| finding | measured | met |', '|---|---|---|']
    for finding, measured, met in the_bar(records):
        lines.append(f'| {finding} | {measured} | '
                     f'{"-" if met is None else ("yes" if met else "**no**")} |')
    return '\n'.join(lines)


def write_report(directory, scenarios, duration_scale=1.0, seed=0, progress=False,
                 bag_records=(), readings=True, command='', seeds=1):
    """
    Run ``scenarios`` under every controller, draw and write ``directory/report.md``.

    ``duration_scale`` shortens every run (1: the scenarios' own durations); ``bag_records``
    are measures of recorded bags (``hexapod-compliance report BAG``) to include; ``seeds``
    runs seeds ``seed..seed+seeds-1`` (the tables show medians and ranges, the findings are
    judged on the ranges, the figures are of the first seed). Returns the report's path.
    """
    directory = Path(directory)
    figures = directory / 'figures'
    figures.mkdir(parents=True, exist_ok=True)
    records, sections = [], []
    for name in scenarios:
        duration = find_scenario(name).duration_s * duration_scale
        results = compare(name, duration, seed, progress)
        records += [record for record, _ in results.values()]
        if seeds > 1:
            records += compare_seeds(name, range(seed + 1, seed + seeds), duration, progress)
        files = write_plots(name, results, figures)
        scenario = find_scenario(name)
        sections.append(f'### {name} ({scenario.figure})\n\n{scenario.description}.\n\n' +
                        '\n'.join(f'![{f}](figures/{f})' for f in files))
    frame_scenario = scenarios[0] if scenarios else 'rig_mixed'
    _, _, frame = run_experiment(frame_scenario, 'fuzzy_adaptive',
                                 find_scenario(frame_scenario).duration_s * duration_scale / 2,
                                 seed, keep_frame=True)
    plots.save_image(frame, figures / 'frame.png')
    plots.membership_plot(figures / 'membership.png')
    plots.surface_plot(figures / 'surface.png')
    study = readings_study(find_scenario('rig_sand').duration_s * duration_scale, seed,
                           progress) if readings else []
    write_json({'records': records, 'readings': study, 'bags': list(bag_records)},
               directory / 'results.json')
    if seeds > 1:
        records = aggregate_seeds(records)
    lines = ['# hexapod_compliance: the rig paper, reproduced in simulation', '']
    if command:
        lines += [f'Made by `{command}`; every number below is measured in this run '
                  '(lockstep simulation unless marked as a bag)' +
                  (f', the median [min, max] of seeds {seed}..{seed + seeds - 1}.'
                   if seeds > 1 else ', one seed.'), '']
    lines += ["## The paper's findings", '', findings_table(records)]
    lines += ['', '## Every scenario and controller', '', format_table(records), '']
    if study:
        lines += ['## Readings of the paper (walking on sand)', '',
                  'Each line changes one reading of the paper against the defaults; the '
                  'defaults are the best found (docs/results.md).', '',
                  format_table(study, first=('reading', 'controller')), '']
    if bag_records:
        lines += ['## Recorded bags (measured from the topics)', '',
                  format_table(bag_records, first=('bag', 'leg')), '']
    lines += ['## Figures', '', '![the robot on its terrain](figures/frame.png)', '',
              'Membership functions (Fig. 5) and control surface (Fig. 6) of the fuzzy tuner:',
              '', '![membership](figures/membership.png) ![surface](figures/surface.png)', '']
    lines += sections
    path = directory / 'report.md'
    path.write_text('\n'.join(lines) + '\n', encoding='utf-8')
    return path
