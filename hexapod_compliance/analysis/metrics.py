# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
The measures of DESIGN section 6, computed from time series (numpy only).

The same functions judge a lockstep run and a recorded bag (both give a
:class:`~hexapod_compliance.analysis.timeseries.Trace`), so the names are the contract:
``rise_time_s``, ``overshoot_pct``, ``steady_state_error_pct``, ``force_rms_error_n``,
``body_height_fluctuation_mm``, ``attitude_fluctuation_deg``, ``energy_j``, ``slip_m``.

How a walking run is judged (one leg, after ``settle_s``):

* each touchdown's force rise: from 10 % to 90 % of the load the planner asks at the end of
  its touchdown ramp (the first plateau of F_r); the median over touchdowns. Beside it the
  ramp's own rise (``reference_rise_s``), the ``lag_s`` the loop adds to it (the force's rise
  minus the ramp's), and ``early_iae_ns``, the integral of ``|F - F_r|`` over the first
  :data:`EARLY_S` after touchdown (a delay shows there, not in the lag);
* overshoot: the largest excess of F over F_r in the second after touchdown, per cent of that
  plateau, median over touchdowns;
* steady-state error: mean ``|F - F_r| / F_r`` over the samples where F_r has been steady for
  :data:`STEADY_S` (plateaus, ramps excluded), per cent;
* RMS force error over every stance sample in contact;
* body height and attitude: peak-to-peak; energy: the electrical energy drawn by every joint
  (from ``/joint_states`` current = effort / (eta N_G k_M) and velocity through the motor
  model); slip: the largest horizontal travel of a loaded stance foot in the world (forward
  kinematics on the joint angles, placed by the body pose);
* ``swing_force_peak_n`` (beyond DESIGN section 6): the largest force along the body's x on a
  swinging foot, the hit an obstacle gives before the foot is stopped.

An insertion (the trace's ``tool`` series) is judged on its phases
(:class:`~hexapod_compliance.control.insertion.Phase`): ``contact_lost_s``, the time out of
contact between the first contact and the entry into the bore (following the funnel);
``normal_force_rms_error_n``, the RMS of ``F_n - F_p`` over the same samples (F_p the
programmed normal force, ``normal_force_n`` in the trace's metadata); ``inserted``, whether
the insertion reached ``done``; ``insertion_time_s`` from its start to ``done``.

A static run with a load step at ``step_time`` is judged on that step instead (rise time
10 % to 90 % of the change, overshoot per cent of the change, steady-state error over the last
20 % of the run).
"""

import math
from typing import NamedTuple

from hexapod_compliance.control.insertion import Phase
from hexapod_compliance.frames import rotation_matrix
from hexapod_compliance.hardware.motor import MotorParameters
from hexapod_compliance.locomotion.body import geometry_for, joint_names
import numpy as np

STEADY_S = 0.5
"""F_r counts as steady when it has changed less than 1 % over this long."""
TOUCHDOWN_MEASURES = {'rise_s': 'rise_time_s'}
"""A :class:`Touchdown` field whose median has the contract's name (the others keep theirs)."""
STEP_MEASURES = ('rise_time_s', 'overshoot_pct', 'steady_state_error_pct', 'reference_rise_s',
                 'lag_s', 'early_iae_ns')
"""The measures of a load step (``step_time``): of the step, not of touchdowns."""
LOADED_FRACTION = 0.5
"""A stance foot counts as loaded above this fraction of its F_r (slip is measured then)."""


def rise_time_s(time, force, desired_force, start=0.1, end=0.9, initial_force=0.0):
    """
    Return the time (s) the force takes from ``start`` to ``end`` of its way to the target.

    The way runs from ``initial_force`` to ``desired_force``; NaN if it never gets to ``end``.
    """
    force = np.asarray(force, dtype=float)
    time = np.asarray(time, dtype=float)
    change = desired_force - initial_force
    progress = (force - initial_force) / change if change else np.zeros_like(force)
    low = np.flatnonzero(progress >= start)
    high = np.flatnonzero(progress >= end)
    if len(low) == 0 or len(high) == 0:
        return math.nan
    return float(time[high[0]] - time[low[0]])


def overshoot_pct(force, desired_force, initial_force=0.0):
    """Return the largest excess of the force over its target, per cent of the change (>= 0)."""
    peak = float(np.max(force))
    change = abs(desired_force - initial_force)
    return max(0.0, 100.0 * (peak - desired_force) / change) if change else math.nan


def steady_state_error_pct(force, desired_force, window=None):
    """
    Return the mean absolute force error over the last ``window`` samples, percent.

    The window defaults to the last 20 % of the run.
    """
    force = np.asarray(force, dtype=float)
    count = max(1, len(force) // 5) if window is None else int(window)
    return float(100.0 * np.mean(np.abs(force[-count:] - desired_force)) / abs(desired_force))


def force_rms_error_n(force, desired_force):
    """Return the root-mean-square force error (N) against a desired force (scalar or series)."""
    error = np.asarray(force, dtype=float) - np.asarray(desired_force, dtype=float)
    return float(np.sqrt(np.mean(error ** 2))) if error.size else math.nan


def stance_intervals(stance):
    """Return ``[(first, last + 1), ...]``: the index ranges where ``stance`` is true."""
    flags = np.concatenate([[False], np.asarray(stance, dtype=bool), [False]])
    edges = np.flatnonzero(np.diff(flags.astype(int)))
    return list(zip(edges[::2], edges[1::2]))


def steady_mask(time, desired_force, steady_s=STEADY_S):
    """Tell, per sample, whether F_r (> 0) has stayed within 1 % over the last ``steady_s``."""
    time = np.asarray(time, dtype=float)
    desired = np.asarray(desired_force, dtype=float)
    starts = np.searchsorted(time, time - steady_s)
    mask = np.zeros(len(time), dtype=bool)
    for index, start in enumerate(starts):
        window = desired[start:index + 1]
        mask[index] = time[index] - time[0] >= steady_s and desired[index] > 0.0 and \
            float(window.max() - window.min()) <= 0.01 * desired[index]
    return mask


class Touchdown(NamedTuple):
    """One touchdown's measures (:func:`touchdown_rises`)."""

    time: float
    """When the stance began, s."""
    rise_s: float
    """The force's 10-90 % rise to the plateau, s (NaN if it never gets to 90 %)."""
    overshoot_pct: float
    """The largest excess of F over F_r in the second after touchdown, % of the plateau."""
    plateau_n: float
    """F_r where it first stops rising after touchdown, N."""
    reference_rise_s: float
    """F_r's own 10-90 % rise to the plateau, s: what the planner's load ramp takes."""
    lag_s: float
    """``rise_s - reference_rise_s``: what the loop adds to the rise it is asked for, s."""
    early_iae_ns: float
    """``integral of |F - F_r| dt`` over the first :data:`EARLY_S` of the stance, N s."""


EARLY_S = 1.0
"""The span after touchdown over which the force error is integrated (``early_iae_ns``)."""


def touchdown_rises(time, force, desired_force, stance):
    """
    Judge every touchdown: a :class:`Touchdown` each.

    The plateau is F_r where it first stops rising after touchdown (past a third of the
    stance's largest F_r); a stance whose force never reaches 90 % of it has a NaN rise and lag.
    A stance that the record's end cuts within :data:`EARLY_S` of its touchdown is left out.
    A pure delay of F behind F_r adds nothing to the lag (both rise alike) but to the IAE.
    """
    time, force = np.asarray(time, dtype=float), np.asarray(force, dtype=float)
    desired_force = np.asarray(desired_force, dtype=float)
    results = []
    for first, last in stance_intervals(np.asarray(stance) > 0.5):
        if first == 0:
            continue                                    # began before the record
        if last == len(time) and time[-1] < time[first] + EARLY_S:
            continue                                    # cut by the record's end in its ramp
        desired = desired_force[first:last]
        if len(desired) < 3 or float(np.max(desired)) <= 0.0:
            continue
        # The first plateau: F_r stops rising, once past a third of the stance's largest F_r
        # (a small least force held right after touchdown is not the plateau).
        loaded = desired >= float(np.max(desired)) / 3.0
        rising = np.flatnonzero(loaded[:-1] & (np.diff(desired) <= 1e-9 * float(
            np.max(desired))))
        if len(rising) == 0:
            continue
        plateau = float(desired[rising[0]])
        if plateau <= 0.0:
            continue
        window = slice(first, last)
        rise = rise_time_s(time[window], force[window], plateau)
        reference_rise = rise_time_s(time[window], desired, plateau)
        early = time[window] <= time[first] + EARLY_S
        excess = np.max(force[window][early] - desired[early])
        error = np.abs(force[window][early] - desired[early])
        results.append(Touchdown(
            float(time[first]), rise, max(0.0, 100.0 * float(excess) / plateau), plateau,
            reference_rise, rise - reference_rise,
            float(np.trapezoid(error, time[window][early]))))
    return results


def joint_power_w(trace, motor=None):
    """Return ``(time, power)``: the electrical power (W) of all joints of ``trace``."""
    motor = MotorParameters() if motor is None else motor
    time, effort = trace.joint_array('effort')
    _, velocity = trace.joint_array('velocity')
    power = motor.electrical_power(effort / motor.joint_torque_per_amp, velocity)
    return time, np.nansum(power, axis=1) if power.size else np.zeros(len(time))


def energy_j(time, power, start_s=-math.inf):
    """Integrate ``power`` (W) over ``time`` (s) from ``start_s`` on (trapezoid); J."""
    keep = np.asarray(time) >= start_s
    time, power = np.asarray(time)[keep], np.asarray(power)[keep]
    return float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(time))) if len(time) > 1 \
        else 0.0


def foot_world_positions(trace, leg):
    """Return ``(time, positions (n, 3))`` of ``leg``'s foot in the world, from joints + body."""
    geometry = geometry_for(trace.robot)
    mount = geometry.leg(leg)
    time, positions = trace.joint_array('position')
    columns = [trace.joint_names.index(name) for name in joint_names(leg)]
    body_time = trace.body['time']
    pose = np.column_stack([np.interp(time, body_time, trace.body[name]) for name in
                            ('x', 'y', 'z', 'roll', 'pitch', 'yaw')])
    world = np.empty((len(time), 3))
    for index, joints in enumerate(positions[:, columns]):
        if not np.all(np.isfinite(joints)):
            world[index] = math.nan
            continue
        rotation = rotation_matrix(*pose[index, 3:])
        world[index] = pose[index, :3] + rotation @ mount.foot_in_body(joints)
    return time, world


def slip_m(trace, leg, start_s):
    """Largest horizontal travel (m) of ``leg``'s foot while loaded in one stance."""
    series = trace.legs[leg]
    time = series['time']
    loaded = (series['stance'] > 0.5) & (series['contact'] > 0.5) & \
        (series['force'] > LOADED_FRACTION * np.maximum(series['desired_force'], 1e-9)) & \
        (time >= start_s)
    joint_time, world = foot_world_positions(trace, leg)
    if len(joint_time) == 0:
        return math.nan
    worst = 0.0
    for first, last in stance_intervals(loaded):
        moments = time[first:last]
        x = np.interp(moments, joint_time, world[:, 0])
        y = np.interp(moments, joint_time, world[:, 1])
        travel = np.hypot(x - x[0], y - y[0])
        worst = max(worst, float(np.nanmax(travel)) if len(travel) else 0.0)
    return worst


def swing_force_peak_n(trace, settle_s=0.0):
    """Return the largest force (N) along the body's x on a swinging foot: an obstacle's hit."""
    peaks = []
    for series in trace.legs.values():
        swinging = (series['stance'] < 0.5) & (series['time'] >= settle_s)
        values = np.abs(series['transfer_force'][swinging])
        values = values[np.isfinite(values)]
        if len(values):
            peaks.append(float(values.max()))
    return max(peaks) if peaks else math.nan


def insertion_measures(tool, programmed_force):
    """Return the insertion's measures (see module docstring) from its ``tool`` series."""
    phase = np.rint(tool['phase']).astype(int) if len(tool) else np.zeros(0, dtype=int)
    time = tool['time']
    following = phase == Phase.FOLLOWING.index
    steps = np.diff(time, append=time[-1] if len(time) else 0.0)
    lost = following & (tool['contact'] < 0.5)
    started = np.flatnonzero(phase == Phase.APPROACH.index)
    done = np.flatnonzero(phase == Phase.DONE.index)
    error = tool['normal_force'][following] - programmed_force
    return {
        'contact_lost_s': float(np.sum(steps[lost])) if np.any(following) else math.nan,
        'normal_force_rms_error_n': float(np.sqrt(np.mean(error ** 2))) if len(error)
        else math.nan,
        'inserted': bool(len(done)),
        'insertion_time_s': float(time[done[0]] - time[started[0]])
        if len(done) and len(started) else math.nan,
    }


def evaluate(trace, measured_leg, settle_s=0.0, step_time=None):
    """
    Compute every measure of DESIGN section 6 for ``trace`` (see module docstring).

    Returns a dict with the contract names; NaN where a measure does not apply.
    """
    series = trace.legs[measured_leg]
    time = series['time']
    force, desired = series['force'], series['desired_force']
    stance, contact = series['stance'], series['contact']
    after = time >= settle_s
    results = {}
    if step_time is not None and not np.any(time >= step_time):
        results.update(dict.fromkeys(STEP_MEASURES, math.nan))   # ended before the step
    elif step_time is not None:
        before = (time < step_time) & (time >= step_time - 0.5)
        step = time >= step_time
        initial = float(np.mean(force[before])) if np.any(before) else 0.0
        target = float(desired[step][-1])
        results['rise_time_s'] = rise_time_s(time[step], force[step], target,
                                             initial_force=initial)
        results['overshoot_pct'] = overshoot_pct(force[step], target, initial)
        results['steady_state_error_pct'] = steady_state_error_pct(force[step], target)
        results['reference_rise_s'] = 0.0                     # F_r steps
        results['lag_s'] = results['rise_time_s']
        early = step & (time <= step_time + EARLY_S)
        results['early_iae_ns'] = float(np.trapezoid(np.abs(force[early] - desired[early]),
                                                     time[early]))
    else:
        touchdowns = [t for t in touchdown_rises(time, force, desired, stance)
                      if t.time >= settle_s]
        for name in ('rise_s', 'reference_rise_s', 'lag_s', 'overshoot_pct', 'early_iae_ns'):
            values = [getattr(t, name) for t in touchdowns if math.isfinite(getattr(t, name))]
            results[TOUCHDOWN_MEASURES.get(name, name)] = float(np.median(values)) \
                if values else math.nan
        steady = steady_mask(time, desired) & (stance > 0.5) & (contact > 0.5) & after
        results['steady_state_error_pct'] = float(
            100.0 * np.mean(np.abs(force[steady] - desired[steady]) / desired[steady])) \
            if np.any(steady) else math.nan
    in_stance = (stance > 0.5) & (contact > 0.5) & after
    results['force_rms_error_n'] = force_rms_error_n(force[in_stance], desired[in_stance])
    body_after = trace.body.window(settle_s)
    results['body_height_fluctuation_mm'] = 1000.0 * float(np.ptp(trace.body['z'][body_after])) \
        if np.any(body_after) else math.nan
    attitude = [np.ptp(trace.body[name][body_after]) for name in ('roll', 'pitch')] \
        if np.any(body_after) else [math.nan]
    results['attitude_fluctuation_deg'] = math.degrees(float(max(attitude)))
    results['energy_j'] = energy_j(*joint_power_w(trace), start_s=settle_s)
    results['slip_m'] = max(slip_m(trace, leg, settle_s) for leg in trace.legs)
    results['swing_force_peak_n'] = swing_force_peak_n(trace)
    if len(trace.tool):
        programmed = trace.metadata.get('normal_force_n', math.nan)
        results.update(insertion_measures(trace.tool, programmed))
    return results
