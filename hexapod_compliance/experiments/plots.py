# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Pictures that mirror the rig paper's figures, as PNG files (matplotlib, headless).

Every function takes data (traces, the fuzzy tuner) and a path, draws one figure and returns
the path. Force against time for several controllers (Fig. 7-9), body height, power and
energy (Fig. 10), the membership functions (Fig. 5), the control surface (Fig. 6), the
adaptation gain and the ground estimates, and a rendered frame of the simulated robot; for the
hexapod, roll and pitch, every leg's force and every stance foot's height (its sinkage); for
the insertion, the hexapod paper's Fig. 8 (tool forces and body displacements, per law).
"""

from hexapod_compliance.analysis.metrics import foot_world_positions, joint_power_w
from hexapod_compliance.control.fuzzy import CENTRES, FuzzyTuner, gaussian, LABELS
from hexapod_compliance.control.insertion import Phase
from hexapod_compliance.locomotion.body import FOOT_RADIUS
import matplotlib
import numpy as np

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402,I100  (after choosing the headless backend)

COLOURS = {'open_loop': '#7f7f7f', 'adaptive': '#1f77b4', 'fuzzy_adaptive': '#d62728',
           'active_compliance': '#2ca02c'}


def _save(figure, path):
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def _finish_time_plot(figure, axis, path, ylabel, title, **legend):
    """Label a single-axis plot against time, add grid and legend, and save it."""
    axis.set_xlabel('time [s]')
    axis.set_ylabel(ylabel)
    axis.set_title(title)
    axis.grid(alpha=0.3)
    axis.legend(**legend)
    return _save(figure, path)


def force_plot(traces, leg, path, title='', events=()):
    """Draw the filtered normal force of ``leg`` against time and F_r (dashed), per controller."""
    figure, axis = plt.subplots(figsize=(8, 3.6))
    for controller, trace in traces.items():
        series = trace.legs[leg]
        colour = COLOURS.get(controller)
        axis.plot(series['time'], series['force'], color=colour, lw=1.1, label=controller)
        axis.plot(series['time'], series['desired_force'], color=colour, ls='--', lw=0.8,
                  alpha=0.8, label=f'F_r ({controller})')
    for moment, label in events:
        axis.axvline(moment, color='#999999', lw=0.7, ls=':')
        axis.text(moment, axis.get_ylim()[1], label, fontsize=7, va='top', ha='right')
    return _finish_time_plot(figure, axis, path, f'{leg} foot force [N]', title, fontsize=8,
                             ncol=4, loc='lower right')


def height_plot(traces, path, target=None, title=''):
    """Draw the body height against time, one line per controller."""
    figure, axis = plt.subplots(figsize=(8, 3.2))
    for controller, trace in traces.items():
        axis.plot(trace.body['time'], 1000.0 * trace.body['z'], color=COLOURS.get(controller),
                  lw=1.1, label=controller)
    if target is not None:
        axis.axhline(1000.0 * target, color='k', ls='--', lw=0.8, label='set height')
    return _finish_time_plot(figure, axis, path, 'body height [mm]', title, fontsize=8)


def attitude_plot(traces, path, title=''):
    """Draw the body's roll and pitch (deg) against time, one colour per controller."""
    figure, axis = plt.subplots(figsize=(8, 3.2))
    for controller, trace in traces.items():
        colour = COLOURS.get(controller)
        axis.plot(trace.body['time'], np.degrees(trace.body['roll']), color=colour, lw=1.1,
                  label=f'roll ({controller})')
        axis.plot(trace.body['time'], np.degrees(trace.body['pitch']), color=colour, lw=0.9,
                  ls='--', label=f'pitch ({controller})')
    return _finish_time_plot(figure, axis, path, 'attitude [deg]', title, fontsize=7, ncol=3)


def insertion_plot(traces, path, title=''):
    """
    Draw Fig. 8: tool forces Fx, Fy, Fz and F_n (top) and body displacements (bottom), per law.

    The insertion's phases shade the background (following: grey, entry: green).
    """
    laws = list(traces)
    figure, axes = plt.subplots(2, len(laws), figsize=(5.5 * len(laws), 6.0), sharex=True,
                                squeeze=False)
    for column, law in enumerate(laws):
        trace = traces[law]
        tool, body = trace.tool, trace.body
        top, bottom = axes[0][column], axes[1][column]
        for name, colour in (('fx', '#1f77b4'), ('fy', '#d62728'), ('fz', '#2ca02c')):
            top.plot(tool['time'], tool[name], lw=0.9, color=colour, label=name.upper())
        top.plot(tool['time'], tool['normal_force'], lw=0.8, color='k', label='F_n')
        programmed = trace.metadata.get('normal_force_n')
        if programmed is not None:
            top.axhline(programmed, color='k', ls='--', lw=0.7, label='F_p')
        phase = np.rint(tool['phase']).astype(int)
        for shaded, colour in ((Phase.FOLLOWING, '#dddddd'), (Phase.ENTRY, '#cdeccd')):
            inside = phase == shaded.index
            if np.any(inside):
                for axis in (top, bottom):
                    axis.fill_between(tool['time'], 0, 1, where=inside, color=colour, alpha=0.6,
                                      transform=axis.get_xaxis_transform(), lw=0)
        for name, colour in (('x', '#1f77b4'), ('y', '#d62728'), ('z', '#2ca02c')):
            values = body[name]
            bottom.plot(body['time'], 1000.0 * (values - values[0]), lw=1.0, color=colour,
                        label=name)
        top.set_title(f'{title} ({law})')
        top.set_ylabel('tool force [N]')
        bottom.set_ylabel('body displacement [mm]')
        bottom.set_xlabel('time [s]')
        for axis in (top, bottom):
            axis.grid(alpha=0.3)
            axis.legend(fontsize=7, ncol=5)
    return _save(figure, path)


def leg_forces_plot(trace, path, title=''):
    """Draw every leg's filtered normal force and its F_r (dashed), one panel per leg."""
    legs = list(trace.legs)
    figure, axes = plt.subplots(len(legs), 1, figsize=(8, 1.3 * len(legs) + 0.6), sharex=True)
    for axis, leg in zip(np.atleast_1d(axes), legs):
        series = trace.legs[leg]
        axis.plot(series['time'], series['force'], lw=0.9, color='#1f77b4')
        axis.plot(series['time'], series['desired_force'], lw=0.8, ls='--', color='k')
        axis.set_ylabel(f'{leg} [N]', fontsize=8)
        axis.grid(alpha=0.3)
    np.atleast_1d(axes)[0].set_title(title)
    np.atleast_1d(axes)[-1].set_xlabel('time [s]')
    return _save(figure, path)


def sinkage_plot(trace, path, title=''):
    """Draw each foot's height in the world while it stands (below 0: sunk into the soil)."""
    figure, axis = plt.subplots(figsize=(8, 3.2))
    for leg, series in trace.legs.items():
        time, world = foot_world_positions(trace, leg)
        standing = np.interp(time, series['time'], series['stance']) > 0.5
        height = np.where(standing, world[:, 2] - FOOT_RADIUS, np.nan)
        axis.plot(time, 1000.0 * height, lw=1.0, label=leg)
    return _finish_time_plot(figure, axis, path, 'stance foot bottom [mm]', title, fontsize=7,
                             ncol=6)


def power_energy_plot(traces, path, title=''):
    """Draw the electrical power of all joints and its integral, the energy (Fig. 10)."""
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for controller, trace in traces.items():
        time, power = joint_power_w(trace)
        energy = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) *
                                                  np.diff(time))])
        top.plot(time, power, color=COLOURS.get(controller), lw=0.8, label=controller)
        bottom.plot(time, energy, color=COLOURS.get(controller), lw=1.2, label=controller)
    top.set_ylabel('power [W]')
    bottom.set_ylabel('energy [J]')
    bottom.set_xlabel('time [s]')
    top.set_title(title)
    for axis in (top, bottom):
        axis.grid(alpha=0.3)
    top.legend(fontsize=8)
    return _save(figure, path)


def estimates_plot(trace, leg, path, title=''):
    """Draw xi, k_e_hat and x_e_hat of ``leg`` against time."""
    series = trace.legs[leg]
    figure, axes = plt.subplots(3, 1, figsize=(8, 6), sharex=True)
    for axis, (name, label, scale) in zip(axes, (('xi', 'xi', 1.0),
                                                 ('k_e_hat', 'k_e_hat [kN/m]', 1e-3),
                                                 ('x_e_hat', 'x_e_hat [mm]', 1e3))):
        axis.plot(series['time'], scale * series[name], lw=1.0)
        axis.set_ylabel(label)
        axis.grid(alpha=0.3)
    axes[0].set_title(title)
    axes[-1].set_xlabel('time [s]')
    return _save(figure, path)


def membership_plot(path):
    """Draw the seven Gaussian sets NB..PB on the normalised universe (Fig. 5)."""
    universe = np.linspace(-1.0, 1.0, 401)
    figure, axis = plt.subplots(figsize=(6, 2.8))
    for centre, label in zip(CENTRES, LABELS):
        axis.plot(universe, gaussian(universe, centre), lw=1.2)
        axis.text(centre, 1.03, label, ha='center', fontsize=8)
    axis.set_ylim(0.0, 1.12)
    axis.set_xlabel('normalised devF, incF and delta xi')
    axis.set_ylabel('membership')
    axis.grid(alpha=0.3)
    return _save(figure, path)


def surface_plot(path, tuner=None):
    """Draw the fuzzy control surface u(devF, incF) on the normalised inputs (Fig. 6)."""
    tuner = FuzzyTuner() if tuner is None else tuner
    grid = tuner.grid
    dev, inc = np.meshgrid(grid, grid)
    figure = plt.figure(figsize=(6, 4.6))
    axis = figure.add_subplot(projection='3d')
    axis.plot_surface(dev, inc, tuner.surface_table, cmap='viridis', linewidth=0)
    axis.set_xlabel('devF (normalised)')
    axis.set_ylabel('incF (normalised)')
    axis.set_zlabel('u')
    return _save(figure, path)


def save_image(pixels, path):
    """Write an RGB array (height, width, 3) as PNG."""
    plt.imsave(path, np.asarray(pixels, dtype=np.uint8))
    return path


MODE_COLOURS = {'adaptive': COLOURS['adaptive'], 'fuzzy incremental': COLOURS['fuzzy_adaptive'],
                'fuzzy absolute': '#ff7f0e'}


def xi_study_plot(cells, terrains, modes, references, marked_xi0, path):
    """
    Draw lag and IAE against xi0 (log axis): a column per terrain, a line per mode.

    ``cells`` are the study's medians with ``<measure>_range`` (drawn as error bars); the
    first reference solid, the second dashed; ``marked_xi0`` (Table 3's) a vertical line.
    """
    figure, axes = plt.subplots(2, len(terrains), figsize=(3.2 * len(terrains), 5.6),
                                sharex=True, squeeze=False)
    for column, (terrain, *_) in enumerate(terrains):
        for row, (measure, label) in enumerate((('lag_s', 'lag [s]'),
                                                ('early_iae_ns', 'IAE 1 s [N s]'))):
            axis = axes[row][column]
            for style, (reference, _) in zip(('-', '--'), references):
                for mode, *_ in modes:
                    points = sorted((c['xi0'], c.get(measure, np.nan),
                                     c.get(f'{measure}_range') or (np.nan, np.nan))
                                    for c in cells if c['terrain'] == terrain and
                                    c['reference'] == reference and c['mode'] == mode and
                                    c['reading'] == 'as built')
                    if not points:
                        continue
                    xi0, median, spread = zip(*points)
                    median, spread = np.array(median), np.array(spread)
                    axis.errorbar(xi0, median, yerr=[median - spread[:, 0],
                                                     spread[:, 1] - median],
                                  color=MODE_COLOURS.get(mode), ls=style, lw=1.1, capsize=2,
                                  label=f'{mode}, F_r {reference}')
            axis.axvline(marked_xi0, color='#999999', lw=0.8, ls=':')
            axis.set_xscale('log')
            axis.grid(alpha=0.3)
            if row == 0:
                axis.set_title(terrain)
            if column == 0:
                axis.set_ylabel(label)
            if row == 1:
                axis.set_xlabel('xi0')
    axes[0][0].legend(fontsize=6)
    return _save(figure, path)


def xi_touchdown_plot(traces, path, terrain, leg='rear', span_s=1.5):
    """
    Draw F, F_r and xi through the first touchdown after 4 s: a panel per xi0.

    ``traces`` ``{(xi0, mode): trace}``; F per mode, F_r once, xi (right axis) per mode.
    """
    xi0s = sorted({xi0 for xi0, _ in traces})
    figure, axes = plt.subplots(1, len(xi0s), figsize=(5.2 * len(xi0s), 3.6), squeeze=False)
    for axis, xi0 in zip(axes[0], xi0s):
        gain = axis.twinx()
        for (run_xi0, mode), trace in traces.items():
            if run_xi0 != xi0:
                continue
            series = trace.legs[leg]
            time, stance = series['time'], series['stance'] > 0.5
            starts = np.flatnonzero(stance[1:] & ~stance[:-1] & (time[1:] >= 4.0)) + 1
            if not len(starts):
                continue
            start = time[starts[0]]
            window = (time >= start - 0.1) & (time <= start + span_s)
            colour = MODE_COLOURS.get(mode)
            axis.plot(time[window] - start, series['force'][window], color=colour, lw=1.1,
                      label=f'F ({mode})')
            axis.plot(time[window] - start, series['desired_force'][window], color='#444444',
                      ls='--', lw=0.8)
            gain.plot(time[window] - start, series['xi'][window], color=colour, ls=':', lw=1.0,
                      label=f'xi ({mode})')
        axis.set_title(f'{terrain}, xi0 = {xi0:g}: F (solid), F_r (dashed), xi (dotted)',
                       fontsize=9)
        axis.set_xlabel('time after touchdown [s]')
        axis.set_ylabel(f'{leg} foot force [N]')
        gain.set_ylabel('xi')
        axis.grid(alpha=0.3)
        axis.legend(fontsize=7, loc='lower right')
    return _save(figure, path)
