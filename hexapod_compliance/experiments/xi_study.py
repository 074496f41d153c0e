# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
The xi study: where the fuzzy tuner of the adaptation gain helps, measured over seeds.

Every terrain of :data:`TERRAINS` x every xi0 of :data:`XI0` x every mode of :data:`MODES`
x the planner's load ramp and F_r stepped at touchdown (:data:`REFERENCES`) x the seeds, in
lockstep; then the paper's literal readings (:data:`READINGS`) at Table 3's xi0 and above.
``xi_min`` is :data:`XI_MIN` in every run, so that xi0 = 1 is allowed, and fuzzy absolute
(``xi0 + delta_xi``) is measured beside the default incremental form.

Judged on the seeds' spread: a mode is faster than another in a cell only when its largest
lag is below the other's smallest (:func:`beats`).
"""

import math

from hexapod_compliance.experiments import plots
from hexapod_compliance.experiments.report import aggregate_seeds, format_table, run_many
from hexapod_compliance.experiments.scenarios import scenario as find_scenario

TERRAINS = (('sand', 'rig_sand', {}), ('soft', 'rig_soft', {}), ('hard', 'rig_hard', {}),
            ('foam', 'rig_soft', {'sim_hardware': {'terrain': 'foam'}}))
"""The rig's terrains: label, scenario, and what changes in its file (foam: 400 N/m)."""
XI0 = (1.0, 3.0, 10.0, 30.0, 80.0, 300.0)
TABLE_3_XI0 = 80.0
XI_MIN = 1.0
MODES = (('adaptive', 'adaptive', {}), ('fuzzy incremental', 'fuzzy_adaptive', {}),
         ('fuzzy absolute', 'fuzzy_adaptive', {'xi_update': 'absolute'}))
"""Label, controller mode, and its force-tracking settings."""
REFERENCES = (('ramp', {}), ('step', {'load_ramp_s': 0.05}))
"""F_r as the planner ramps it (0.5 s), or stepped at touchdown (a 50 ms ramp)."""
READINGS = (('forward-Euler estimator step', {'estimator_step': 'euler'}, (TABLE_3_XI0, 300.0)),
            ('x_e_hat(0) at a nominal ground', {'ground_start': 'nominal'}, (TABLE_3_XI0,)))
"""The paper's literal readings, each against the defaults (exact step, x_e_hat(0) at touchdown):
label, force-tracking settings, the xi0 it is run at (Euler diverges for Ts xi (x^2 + beta) > 2,
xi above about 190 here)."""
KEYS = ('terrain', 'reference', 'reading', 'mode', 'xi0')
MEASURES = (('rise_time_s', 'rise [s]', '{:.3f}'), ('lag_s', 'lag [s]', '{:.3f}'),
            ('early_iae_ns', 'IAE 1 s [N s]', '{:.2f}'),
            ('steady_state_error_pct', 'steady err [%]', '{:.2f}'),
            ('overshoot_pct', 'overshoot [%]', '{:.1f}'))
TRACE_XI0 = (1.0, TABLE_3_XI0)
TRACE_TERRAIN = 'foam'


def study_jobs(seeds, duration_scale=1.0):
    """Return ``[(labels, run_experiment arguments)]`` of the whole study."""
    cells = [(terrain, reference, 'as built', mode, xi0)
             for terrain in TERRAINS for reference in REFERENCES
             for mode in MODES for xi0 in XI0]
    cells += [(terrain, REFERENCES[0], (label, settings), mode, xi0)
              for terrain in TERRAINS for label, settings, xi0s in READINGS
              for mode in MODES for xi0 in xi0s]
    jobs = []
    for (terrain, scenario, nodes), (reference, gait), reading, (mode, controller, settings), \
            xi0 in cells:
        reading_label, reading_settings = (reading, {}) if isinstance(reading, str) else reading
        changes = {**nodes, 'impedance_controller': {
            **settings, **reading_settings, 'xi0': xi0, 'xi_min': XI_MIN},
            **({'gait_generator': gait} if gait else {})}
        labels = {'terrain': terrain, 'reference': reference, 'reading': reading_label,
                  'mode': mode, 'xi0': xi0}
        for seed in seeds:
            jobs.append((labels, {'name': scenario, 'controller': controller, 'seed': seed,
                                  'duration_s': _duration(scenario, duration_scale),
                                  'nodes': changes}))
    return jobs


def _duration(name, scale):
    return find_scenario(name).duration_s * scale


def run_study(seeds=(0, 1, 2), duration_scale=1.0):
    """Run the study; return every run's record (its labels, seed and measures)."""
    jobs = study_jobs(seeds, duration_scale)
    results = run_many([arguments for _, arguments in jobs], record_only=True)
    return [{**labels, **record} for (labels, _), record in zip(jobs, results)]


def beats(faster, slower, name='lag_s'):
    """Tell whether ``faster``'s whole range of ``name`` over the seeds lies below ``slower``'s."""
    low, high = (faster.get(f'{name}_range') or (math.nan, math.nan)), \
        (slower.get(f'{name}_range') or (math.nan, math.nan))
    return bool(low[1] < high[0])


def sensitivity(cells, name, at=TABLE_3_XI0, around=(30.0, 300.0)):
    """Return ``d ln(measure) / d ln(xi0)`` at ``at`` from the cells' medians at ``around``."""
    values = {cell['xi0']: cell.get(name, math.nan) for cell in cells}
    low, high = (values.get(x, math.nan) for x in around)
    if not (low > 0.0 and high > 0.0) or at not in values:
        return math.nan
    return (math.log(high) - math.log(low)) / (math.log(around[1]) - math.log(around[0]))


def findings(aggregated):
    """
    Return the study's findings as Markdown lines, judged on the seeds' spread.

    Per terrain and reference: the xi0 where fuzzy incremental's lag beats adaptive's at every
    seed and by how much, the same for the IAE, and the sensitivity of rise and IAE to xi0 at
    Table 3's value.
    """
    lines = []
    built = [a for a in aggregated if a['reading'] == 'as built']
    for terrain, *_ in TERRAINS:
        for reference, _ in REFERENCES:
            cells = [a for a in built if a['terrain'] == terrain and a['reference'] == reference]
            by = {(a['mode'], a['xi0']): a for a in cells}
            helped, iae_helped = [], []
            for xi0 in XI0:
                fuzzy, adaptive = by.get(('fuzzy incremental', xi0)), by.get(('adaptive', xi0))
                if fuzzy is None or adaptive is None:
                    continue
                if beats(fuzzy, adaptive):
                    helped.append(f'{xi0:g} ({adaptive["lag_s"]:.3f} -> {fuzzy["lag_s"]:.3f} s)')
                if beats(fuzzy, adaptive, 'early_iae_ns'):
                    iae_helped.append(f'{xi0:g} ({adaptive["early_iae_ns"]:.2f} -> '
                                      f'{fuzzy["early_iae_ns"]:.2f} N s)')
            adaptive_cells = [a for a in cells if a['mode'] == 'adaptive']
            lines.append(
                f'- **{terrain}, F_r {reference}**: fuzzy incremental lags less than adaptive '
                f'at every seed for xi0 = {", ".join(helped) or "none"}; its IAE is lower at '
                f'every seed for xi0 = {", ".join(iae_helped) or "none"}. Adaptive alone: '
                f'd ln(rise)/d ln(xi0) at {TABLE_3_XI0:g} is '
                f'{sensitivity(adaptive_cells, "rise_time_s"):+.3f}, d ln(IAE)/d ln(xi0) '
                f'{sensitivity(adaptive_cells, "early_iae_ns"):+.3f}.')
    return lines


def _number(cell, name, form):
    value = cell.get(name, math.nan)
    return form.format(value) if isinstance(value, float) and math.isfinite(value) else '-'


def reading_findings(aggregated):
    """Return Markdown lines: each reading's lag, overshoot and steady error, and the defaults."""
    lines = []
    for terrain, *_ in TERRAINS:
        for label, _, xi0s in READINGS:
            cells = []
            for xi0 in xi0s:
                for mode in ('adaptive', 'fuzzy incremental'):
                    read, built = (next((a for a in aggregated if a['terrain'] == terrain and
                                         a['reference'] == REFERENCES[0][0] and
                                         a['reading'] == reading and a['mode'] == mode and
                                         a['xi0'] == xi0), {})
                                   for reading in (label, 'as built'))
                    cells.append(f'{mode} at {xi0:g}: ' + ', '.join(
                        f'{title} {_number(read, name, form)} ({_number(built, name, form)})'
                        for name, title, form in (('lag_s', 'lag', '{:.3f} s'),
                                                  ('overshoot_pct', 'overshoot', '{:.1f} %'),
                                                  ('steady_state_error_pct', 'steady error',
                                                   '{:.2f} %'))))
            lines.append(f'- **{terrain}, {label}** (as built in brackets): ' + '; '.join(cells)
                         + '.')
    return lines


WHY = (
    "Why: the estimator's fit error decays as exp(-xi Ts (x^2 + beta)) per control period, "
    'x^2 + beta about 1.04 m^2 here, so from xi0 of about 30 on the estimate has converged '
    'within a few periods of touchdown and adaptive alone no longer changes with xi0 (the '
    'sensitivities above). The force then rises at the pace of the impedance and the ground: '
    'x_r = x_e_hat + F_r / k_eq_hat is a setpoint of the impedance (k_d = 200 N/m, b_d = 150 '
    'N s/m), whose slow pole no estimator moves by more than about k_d / k_e: a few per cent '
    'on sand and hard ground, but on foam (400 N/m, the order of k_d) that pole alone is the '
    'lag, whatever xi0. Below xi0 of about 30 the estimate trails the touchdown, and the '
    'incremental tuner, which raises xi on the force error within the stance, recovers what a '
    'larger xi0 gives; the absolute form (xi0 + delta_xi) cannot accumulate and recovers less. '
    'The forward-Euler step of the paper diverges above Ts xi (x^2 + beta) = 2 (xi about '
    '190): the "xi too large will not converge" of the paper; the incremental tuner can carry xi '
    'there from a lower xi0. The exact step removes that limit.')


def format_study(records, seeds):
    """Return the study's Markdown: the table of medians [min, max] and the findings."""
    aggregated = aggregate_seeds(records, KEYS)
    table = format_table(aggregated, first=KEYS, columns=MEASURES)
    return '\n'.join([
        f'Medians [min, max] over seeds {", ".join(str(s) for s in seeds)}; `xi_min` = '
        f"{XI_MIN:g} in every run; the readings at the planner's ramp.", '', table, '',
        "**Findings** (a mode is faster only when its whole range beats the other's):", '',
        *findings(aggregated), '', "**The paper's literal readings**, at the planner's ramp:",
        '', *reading_findings(aggregated), '', WHY])


def trace_runs(seed=0):
    """Run :data:`TRACE_TERRAIN` under adaptive and fuzzy incremental at each TRACE_XI0."""
    _, scenario, nodes = next(t for t in TERRAINS if t[0] == TRACE_TERRAIN)
    runs = [(xi0, mode, controller, settings) for xi0 in TRACE_XI0
            for mode, controller, settings in MODES[:2]]
    jobs = [{'name': scenario, 'controller': controller, 'seed': seed, 'nodes': {
        **nodes, 'impedance_controller': {**settings, 'xi0': xi0, 'xi_min': XI_MIN}}}
        for xi0, _, controller, settings in runs]
    return {(xi0, mode): trace for (xi0, mode, *_), (_, trace) in zip(runs, run_many(jobs))}


def write_study(directory, seeds=(0, 1, 2), duration_scale=1.0, records=None, made_by=''):
    """
    Run the study, draw its figures; write ``directory/xi_study.md``; return its path, records.

    ``records`` of an earlier :func:`run_study` (with these seeds) are written instead of
    running the study again; the touchdown figure's four runs are made anew. ``made_by`` is a
    line on how and when the study was run.
    """
    from pathlib import Path
    directory = Path(directory)
    figures = directory / 'figures'
    figures.mkdir(parents=True, exist_ok=True)
    records = run_study(seeds, duration_scale) if records is None else records
    aggregated = aggregate_seeds(records, KEYS)
    plots.xi_study_plot(aggregated, TERRAINS, MODES, REFERENCES, TABLE_3_XI0,
                        figures / 'xi_study.png')
    traces = trace_runs(seeds[0])
    plots.xi_touchdown_plot(traces, figures / 'xi_touchdown.png', TRACE_TERRAIN)
    path = directory / 'xi_study.md'
    path.write_text('\n'.join([
        '# The xi study', '', *([made_by, ''] if made_by else []),
        "Lag (the force's 10-90 % rise minus F_r's own) and IAE (|F - F_r| over the first "
        "second after touchdown) against xi0, per terrain, per mode, with the planner's ramp "
        "(solid) and F_r stepped at touchdown (dashed); Table 3's xi0 marked:", '',
        '![xi study](figures/xi_study.png)', '',
        f'F, F_r and xi through a touchdown on {TRACE_TERRAIN}, xi0 = '
        f'{" and ".join(f"{x:g}" for x in TRACE_XI0)}:', '',
        '![a touchdown](figures/xi_touchdown.png)', '',
        format_study(records, seeds), '']), encoding='utf-8')
    return path, records
