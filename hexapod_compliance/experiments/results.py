# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
The measured tables of docs/results.md, written by ``hexapod-compliance report --results``.

docs/results.md is prose around tables; each table sits between ``<!-- report: NAME -->`` and
``<!-- /report: NAME -->`` and is produced here from lockstep runs (:data:`TABLES`): the rig
paper's findings judged on the runs they need (three seeds), the hexapod's controllers on every
hexapod scenario, the obstacle study (twenty block positions)
and the insertion study (six hole offsets, three laws). Everything outside the markers is
left as it is.
"""

import re
import time

from hexapod_compliance.experiments import report
from hexapod_compliance.experiments.scenarios import SCENARIOS

HEXAPOD_COLUMNS = (
    ('body_height_fluctuation_mm', 'height p-p [mm]', '{:.1f}'),
    ('attitude_fluctuation_deg', 'attitude p-p [deg]', '{:.2f}'),
    ('force_rms_error_n', 'rms force err [N]', '{:.1f}'),
    ('slip_m', 'slip [mm]', '{:.1f}'),
    ('swing_force_peak_n', 'swing F_x peak [N]', '{:.1f}'))
"""The hexapod table's measures: what its bar is about (height, attitude) and what it costs."""
BAR_RUNS = (('rig_sand', ('open_loop', 'adaptive', 'fuzzy_adaptive')),
            ('rig_static_sand', ('fuzzy_adaptive',)),
            ('rig_sand_sensor_disturbance', ('fuzzy_adaptive',)),
            ('rig_sand_command_disturbance', ('fuzzy_adaptive',)))
"""The runs the rig paper's findings are judged on (:func:`report.the_bar`)."""
BAR_SEEDS = 3
"""Seeds of each of those runs: a finding that compares two controllers holds at every seed."""
HEXAPOD_SCENARIOS = tuple(name for name in SCENARIOS if name.startswith('hexapod_'))


def rig_table(seed=0, progress=False):
    """Return the rig paper's findings, judged on :data:`BAR_RUNS` over :data:`BAR_SEEDS`."""
    jobs = [{'name': name, 'controller': controller, 'seed': seed + offset,
             'progress': progress}
            for name, controllers in BAR_RUNS for controller in controllers
            for offset in range(BAR_SEEDS)]
    records = report.aggregate_seeds(report.run_many(jobs, record_only=True))
    return report.findings_table(records)


def hexapod_table(seed=0, progress=False):
    """Return the table of every hexapod scenario under each of its controllers."""
    jobs = [{'name': name, 'controller': controller, 'seed': seed, 'progress': progress}
            for name in HEXAPOD_SCENARIOS for controller in SCENARIOS[name].controllers]
    records = report.run_many(jobs, record_only=True)
    return report.format_table(records, columns=HEXAPOD_COLUMNS)


def obstacle_table(seed=0, progress=False):
    """Return the obstacle study's medians (min-max) per controller, the 2 cm block."""
    return report.obstacle_summary(report.obstacle_study(seed=seed, progress=progress))


def insertion_table(seed=0, progress=False):
    """Return the insertion study's table: every hole offset, both laws and eq. 6 as written."""
    return report.format_table(report.insertion_study(seed=seed, progress=progress),
                               first=('offset_y_m', 'offset_z_m', 'law'))


TABLES = {'rig': rig_table, 'hexapod': hexapod_table, 'obstacle': obstacle_table,
          'insertion': insertion_table}
"""Each table of docs/results.md: its marker's name and what writes it."""


def block(name):
    """Return the pattern of table ``name``'s block: its markers and what is between them."""
    return re.compile(rf'(<!-- report: {name} -->\n)(.*?)(<!-- /report: {name} -->)', re.S)


def replace_tables(text, tables):
    """Return ``text`` with each ``{name: table}`` between its markers; ValueError if missing."""
    for name, table in tables.items():
        pattern = block(name)
        if not pattern.search(text):
            raise ValueError(f'no "<!-- report: {name} -->" ... "<!-- /report: {name} -->" '
                             'block to write the table into')
        text = pattern.sub(lambda found: found.group(1) + table.rstrip('\n') + '\n' +
                           found.group(3), text, count=1)
    return text


def write_results(path, names=tuple(TABLES), seed=0, progress=False, command=''):
    """Run and write the tables ``names`` into the file at ``path``; return their names."""
    with open(path, encoding='utf-8') as stream:
        text = stream.read()
    replace_tables(text, dict.fromkeys(names, ''))         # every block is there: before runs
    made = f'Written by `{command or "hexapod-compliance report --results"}` on ' \
        f'{time.strftime("%Y-%m-%d")}'
    seeds = {'rig': f'seeds {seed}..{seed + BAR_SEEDS - 1}'}
    tables = {name: f'{made} (lockstep, {seeds.get(name, f"seed {seed}")}).\n\n' +
              TABLES[name](seed=seed, progress=progress) for name in names}
    with open(path, 'w', encoding='utf-8') as stream:
        stream.write(replace_tables(text, tables))
    return list(tables)
