# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Experiments: the lockstep runner, the measures, the report and the command line.

Short runs with margins: the ordering of the controllers the rig paper reports, not its
numbers (those are in the report).
"""

from dataclasses import replace
import json
import math

from hexapod_compliance import cli
from hexapod_compliance.analysis import metrics
from hexapod_compliance.analysis.timeseries import Trace
from hexapod_compliance.control.force_distribution import inside_cone
from hexapod_compliance.experiments import bench, plots
from hexapod_compliance.experiments.lockstep import LockstepExperiment
from hexapod_compliance.experiments.report import (
    obstacle_study, obstacle_summary, run_experiment, run_many, write_report)
from hexapod_compliance.experiments.scenarios import scenario, SCENARIOS
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest


def test_rise_time_overshoot_and_steady_error_of_a_step():
    time = np.arange(0.0, 2.0, 0.01)
    force = 12.0 + 6.0 * (1.0 - np.exp(-time / 0.1))          # 12 N -> 18 N, tau 0.1 s
    assert metrics.rise_time_s(time, force, 18.0, initial_force=12.0) == \
        pytest.approx(0.1 * math.log(9.0), abs=0.011)          # 10 % to 90 %: tau ln 9
    assert metrics.overshoot_pct(force, 18.0, 12.0) == 0.0
    assert metrics.steady_state_error_pct(force, 18.0) < 0.01
    assert math.isnan(metrics.rise_time_s(time, np.zeros_like(time), 18.0))


def test_touchdowns_are_judged_against_the_first_plateau():
    time = np.arange(0.0, 3.0, 0.01)
    desired = np.clip((time - 1.0) / 0.5, 0.0, 1.0) * 12.0
    desired[time >= 1.0] = np.maximum(desired[time >= 1.0], 2.0)   # least touchdown force
    stance = time >= 1.0
    force = np.interp(time - 0.05, time, desired)               # 50 ms behind
    touchdown, = metrics.touchdown_rises(time, force, desired, stance)
    assert touchdown.time == pytest.approx(1.0) and touchdown.plateau_n == pytest.approx(12.0)
    # From the least force right after touchdown (above 10 %) to 90 % of the ramp, 50 ms late.
    assert touchdown.rise_s == pytest.approx(0.45, abs=0.011)
    assert touchdown.overshoot_pct == 0.0
    assert touchdown.reference_rise_s == pytest.approx(0.45, abs=0.011)   # the ramp's own
    steady = metrics.steady_mask(time, desired)
    assert steady[time > 2.1].all() and not steady[(time > 1.0) & (time < 1.9)].any()


def test_the_lag_of_a_first_order_loop_answering_a_step_at_touchdown():
    """F_r steps to P at touchdown, F = P (1 - exp(-t / tau)): lag tau ln 9, IAE P tau."""
    time = np.arange(0.0, 3.0, 0.001)
    stance = time >= 1.0 - 1e-9
    desired = np.where(stance, 12.0, 0.0)
    tau = 0.05
    force = np.where(stance, 12.0 * (1.0 - np.exp(-(time - 1.0) / tau)), 0.0)
    touchdown, = metrics.touchdown_rises(time, force, desired, stance)
    assert touchdown.reference_rise_s == 0.0
    assert touchdown.lag_s == pytest.approx(tau * math.log(9.0), abs=0.002)
    assert touchdown.early_iae_ns == pytest.approx(12.0 * tau * (1.0 - math.exp(-1.0 / tau)),
                                                   rel=0.01)


@settings(max_examples=40, deadline=None)
@given(delay=st.floats(0.01, 0.2), ramp=st.floats(0.1, 0.6), plateau=st.floats(5.0, 50.0))
def test_a_pure_delay_adds_no_lag_and_plateau_times_delay_of_iae(delay, ramp, plateau):
    """A force that follows a load ramp ``delay`` late rises as the ramp does: lag 0, IAE P d."""
    time = np.arange(0.0, 3.0, 0.001)
    stance = time >= 1.0 - 1e-9
    desired = np.clip((time - 1.0) / ramp, 0.0, 1.0) * plateau
    force = np.clip((time - 1.0 - delay) / ramp, 0.0, 1.0) * plateau
    touchdown, = metrics.touchdown_rises(time, force, desired, stance)
    # Each crossing is found to a sample (1 ms): a rise to two, a difference of rises to four.
    assert touchdown.reference_rise_s == pytest.approx(0.8 * ramp, abs=0.0021)
    assert touchdown.lag_s == pytest.approx(0.0, abs=0.0041)
    assert touchdown.early_iae_ns == pytest.approx(plateau * delay, rel=0.02)


def test_energy_of_the_joints_is_the_motor_model_integrated():
    trace = Trace('rig', ('front_root',))
    for t in np.arange(0.0, 1.0001, 0.01):
        trace.joints.append(t, (0.0, 0.0, 2.38))               # 1 A, joint at rest
    time, power = metrics.joint_power_w(trace)
    assert power == pytest.approx(np.full(len(time), 9.72), rel=1e-3)   # R i^2
    assert metrics.energy_j(time, power) == pytest.approx(9.72, rel=1e-3)


@pytest.fixture(scope='module')
def short_runs():
    """rig_sand (two gait cycles) under every controller, and the static load step."""
    names = ('open_loop', 'adaptive', 'fuzzy_adaptive', 'static')
    results = run_many([{'name': 'rig_sand', 'controller': c, 'duration_s': 12.0}
                        for c in names[:3]] +
                       [{'name': 'rig_static_sand', 'controller': 'fuzzy_adaptive',
                         'duration_s': 6.0}])
    return {name: record for name, (record, _) in zip(names, results)}


def test_compliance_holds_the_force_and_the_body_far_better_than_open_loop(short_runs):
    open_loop = short_runs['open_loop']
    for controller in ('adaptive', 'fuzzy_adaptive'):
        run = short_runs[controller]
        assert run['steady_state_error_pct'] < 5.0 < open_loop['steady_state_error_pct']
        assert run['body_height_fluctuation_mm'] < open_loop['body_height_fluctuation_mm'] / 3
        assert run['force_rms_error_n'] < open_loop['force_rms_error_n'] / 2
        assert run['energy_j'] < open_loop['energy_j']
        assert run['slip_m'] < 2e-3
        assert run['rise_time_s'] < 0.6
        # The rise is mostly the load ramp's own: the loop adds little to it, and less
        # error in the first second after touchdown than the open loop leaves.
        assert run['reference_rise_s'] > 0.3 and abs(run['lag_s']) < 0.1
        assert run['early_iae_ns'] < open_loop['early_iae_ns']


def test_static_support_tracks_a_load_step_within_the_papers_error(short_runs):
    static = short_runs['static']
    assert static['steady_state_error_pct'] < 0.4               # the rig paper's bar
    assert static['rise_time_s'] < 0.3


def test_lockstep_is_deterministic_for_a_seed():
    def forces(seed):
        with LockstepExperiment(scenario('rig_static_sand'), 'adaptive', seed) as experiment:
            return experiment.run(1.0).leg('front')['raw_force']
    np.testing.assert_array_equal(forces(1), forces(1))
    assert not np.array_equal(forces(1), forces(2))


def test_sensor_spikes_reach_the_filter_and_command_spikes_the_controller():
    record, trace, _ = run_experiment('rig_sand_sensor_disturbance', 'fuzzy_adaptive', 7.6)
    rear = trace.leg('rear')
    raw = rear['raw_force'][(rear['time'] >= 5.8) & (rear['time'] < 5.85)]
    assert np.all(np.abs(raw - 35.0) < 0.1)
    _, trace, _ = run_experiment('rig_sand_command_disturbance', 'fuzzy_adaptive', 5.4)
    rear = trace.leg('rear')
    assert np.all(rear['desired_force'][(rear['time'] >= 5.21) & (rear['time'] < 5.25)] == 35.0)
    assert record['scenario'] == 'rig_sand_sensor_disturbance'


def test_every_scenario_names_a_parameter_file_and_a_measured_leg():
    from hexapod_compliance.locomotion.body import geometry_for
    for name, item in SCENARIOS.items():
        assert item.parameters('sim_hardware')['terrain'], name
        assert item.measured_leg in geometry_for(item.robot).leg_names, name


def test_the_force_error_row_puts_the_graph_beside_lockstep_with_their_ratio():
    common = {'scenario': 'rig_sand', 'controller': 'fuzzy_adaptive', 'measured_leg': 'rear'}
    text = bench.format_graph_force_error({
        'lockstep': {**common, 'steady_state_error_pct': 1.2, 'force_rms_error_n': 1.4},
        'graph': {**common, 'steady_state_error_pct': 3.0, 'force_rms_error_n': 1.75}})
    assert 'rig_sand (fuzzy_adaptive, the rear leg)' in text
    assert 'graph   3.00 %, lockstep   1.20 %: 2.50 times (goal 1.5)' in text
    assert 'graph   1.75 N, lockstep   1.40 N: 1.25 times' in text


def test_the_command_line_writes_the_measures_and_the_report(tmp_path, capsys):
    output = tmp_path / 'run.json'
    assert cli.main(['experiment', '--scenario', 'rig_static_sand', '--controller', 'adaptive',
                     '--duration', '4', '--json', str(output), '--plots',
                     str(tmp_path / 'plots')]) == 0
    record = json.loads(output.read_text())
    for name in ('scenario', 'controller', 'rise_time_s', 'overshoot_pct',
                 'steady_state_error_pct', 'force_rms_error_n', 'body_height_fluctuation_mm',
                 'attitude_fluctuation_deg', 'energy_j', 'slip_m'):
        assert name in record
    assert (tmp_path / 'plots' / 'rig_static_sand_force.png').stat().st_size > 1000
    assert 'rig_static_sand' in capsys.readouterr().out
    report = write_report(tmp_path / 'report', ['rig_static_sand'], duration_scale=0.5,
                          readings=False)
    text = report.read_text()
    assert 'steady-state error under 0.4 % in static support' in text
    for figure in ('frame.png', 'membership.png', 'surface.png', 'rig_static_sand_force.png'):
        assert (tmp_path / 'report' / 'figures' / figure).exists()


@pytest.mark.slow
@pytest.mark.parametrize('controller', ['fuzzy_adaptive', 'active_compliance'])
def test_the_hexapod_walks_level_on_distributed_forces_inside_the_friction_cones(controller,
                                                                                 tmp_path):
    """Tripod on hard ground: attitude held by the distribution's moments, forces in cones."""
    hexapod = scenario('hexapod_flat')
    supports = []
    with LockstepExperiment(hexapod, controller) as experiment:
        experiment.start()
        for _ in range(int(round(8.0 / experiment.dt))):
            experiment.cycle()
            supports.append(experiment.gait.support)
        trace = experiment.trace
    mu = experiment.gait.parameters.friction_coefficient
    assert experiment.gait.started
    assert all(inside_cone(f, mu, slack=1e-6) for s in supports for f in s.forces.values())
    # A foot that lands a few cycles late leaves two legs on the ground: then (only then) the
    # wrench cannot be balanced, which the distribution reports, and the gait waits.
    assert np.mean([s.balanced for s in supports]) > 0.98
    assert all(s.margin_m < 0.0 for s in supports if not s.balanced)
    record = metrics.evaluate(trace, hexapod.measured_leg, hexapod.settle_s)
    limit = 0.5 if controller == 'fuzzy_adaptive' else 2.0      # measured 0.2 and 1.3 deg
    assert record['attitude_fluctuation_deg'] < limit
    assert record['body_height_fluctuation_mm'] < (5.0 if controller == 'fuzzy_adaptive' else 15.0)
    # The hexapod's figures: roll and pitch, every leg's force, the stance feet's sinkage.
    for figure in (plots.attitude_plot({controller: trace}, tmp_path / 'attitude.png'),
                   plots.leg_forces_plot(trace, tmp_path / 'legs.png'),
                   plots.sinkage_plot(trace, tmp_path / 'sinkage.png')):
        assert figure.stat().st_size > 10_000


@pytest.mark.slow
def test_the_hexapod_detects_a_block_and_steps_onto_and_over_it():
    """
    hexapod_obstacle with a 3.5 cm block at x 0.30-0.40 m across the path of every foot.

    The scenario's 2 cm block is cleared untouched by a swing that rises before it moves on
    (5 cm clearance) in most runs: a taller one is met by some feet in every run.
    """
    base = scenario('hexapod_obstacle')
    obstacle = replace(base, overrides={**base.overrides,
                                        'sim_hardware': {'obstacles': '0.30:0.40:0.035'}})
    blocked = set()
    with LockstepExperiment(obstacle, 'fuzzy_adaptive') as experiment:
        experiment.start()
        for _ in range(int(round(obstacle.duration_s / experiment.dt))):
            experiment.cycle()
            blocked |= {leg for leg, state in experiment.gait.legs.items() if state.blocked}
        feet = {leg: experiment.simulation.foot_positions[leg] for leg in experiment.legs}
        trace = experiment.trace
    assert blocked, 'no foot detected the block'
    # Every foot has reached the block: the front and middle ones are past it, the rear ones
    # stand on it or beyond.
    assert all(position[0] > 0.30 for position in feet.values()), feet
    assert all(feet[leg][0] > 0.40 for leg in ('lf', 'rf', 'lm', 'rm')), feet
    record = metrics.evaluate(trace, obstacle.measured_leg, obstacle.settle_s)
    assert record['swing_force_peak_n'] < 60.0                     # measured 34.1 N
    # Measured 3.66 deg (3.2 before the descent came straight down, 1.06 before the edges).
    assert record['attitude_fluctuation_deg'] < 4.5


def test_the_obstacle_summary_gives_each_controllers_median_range_and_peaks_above_40_n():
    records = [{'controller': controller, 'swing_force_peak_n': peak, 'slip_m': 0.004,
                'attitude_fluctuation_deg': 1.5, 'body_height_fluctuation_mm': height,
                'travelled_m': 0.5} for controller, peak, height in
               (('fuzzy_adaptive', 10.0, 4.0), ('fuzzy_adaptive', 50.0, 6.0),
                ('fuzzy_adaptive', 30.0, 9.0), ('active_compliance', 40.0, 5.0))]
    lines = obstacle_summary(records).splitlines()
    assert lines[0].endswith('| peaks above 40 N |') and len(lines) == 4
    assert lines[2] == ('| fuzzy_adaptive | 3 | 30.00 (10.00-50.00) | 1.50 (1.50-1.50) | '
                        '6.00 (4.00-9.00) | 4.00 (4.00-4.00) | 0.50 (0.50-0.50) | 1 |')
    assert lines[3].startswith('| active_compliance | 1 | 40.00 (40.00-40.00) |')
    assert lines[3].endswith('| 0 |')                         # the limit itself is not above


def test_the_obstacle_study_refuses_a_block_height_the_simulator_does_not_take_before_any_run():
    with pytest.raises(ValueError, match=r'height must lie in \(0, 0.2\] m'):
        obstacle_study(block_height_m=0.5)


BLOCKS = ('0.3039:0.4039:0.02', '0.2408:0.3408:0.02', '0.27237:0.37237:0.02')


@pytest.fixture(scope='module')
def hexapod_runs():
    """
    ``{block: (record, trace)}`` of hexapod_obstacle, and ``'foam'``: hexapod_soft's.

    Under active compliance, run side by side.
    """
    jobs = [{'name': 'hexapod_obstacle', 'controller': 'active_compliance',
             'nodes': {'sim_hardware': {'obstacles': block}}} for block in BLOCKS]
    return dict(zip(BLOCKS + ('foam',), run_many(
        jobs + [{'name': 'hexapod_soft', 'controller': 'active_compliance'}])))


@pytest.mark.slow
@pytest.mark.parametrize('block', BLOCKS)
def test_the_hexapod_passes_the_block_without_a_swing_spike_above_the_stated_40_n(block,
                                                                                  hexapod_runs):
    """
    hexapod_obstacle under active compliance, the 2 cm block 3.9 mm further, 5.9 and 2.8 cm nearer.

    Further, a middle foot coming down 5 mm past the block's rear edge read 147 N: the
    simulated face pushed at full overlap at once (the sensor clipped at 300 N). The block's
    edges now push as the overlap grows. Nearer, a front foot then landed on the edge, slid off
    it and hung 2 mm above the ground at its leg's reach, and the gait waited for it for ever;
    now the body comes down to it. At 2.8 cm nearer a front foot came down at 0.3 m/s after a
    landing point that the gait, slowing at its support margin, moved by 3.5 cm a cycle, and
    met the face at 46.8 N; now it comes straight down once its transfer is over.
    """
    record, trace = hexapod_runs[block]
    assert record['swing_force_peak_n'] < 40.0              # measured 21.5 N, 27.5 N, 8.7 N
    assert trace.body['x'][-1] > 0.5                        # measured 0.59 m, 0.60 m, 0.55 m


@pytest.mark.slow
def test_a_hexapod_held_high_by_a_foot_on_the_block_comes_down_to_the_foot_that_cannot_reach():
    """
    hexapod_obstacle under active compliance with the block 7.5 cm nearer (x 0.225-0.325 m).

    A front foot steps onto the block at once and carries the body high; the other front
    foot searches to its depth and stops at its reach 2 mm above the ground, and the gait
    waited for it for ever (the body stood at x 0.145 m for the last 12 s). Now the body
    comes down to it and walks on.
    """
    base = scenario('hexapod_obstacle')
    near = replace(base, overrides={**base.overrides,
                                    'sim_hardware': {'obstacles': '0.225:0.325:0.02'}})
    out_of_reach, lowest = set(), 0.0
    with LockstepExperiment(near, 'active_compliance') as experiment:
        experiment.start()
        for _ in range(int(round(near.duration_s / experiment.dt))):
            experiment.cycle()
            out_of_reach |= set(experiment.gait.out_of_reach)
            lowest = min(lowest, experiment.gait.height_offset)
        travelled = experiment.trace.body['x'][-1]
        parameters = experiment.gait.parameters
    assert out_of_reach, 'no foot was ever out of reach: the case is not tried'
    assert -parameters.max_height_offset_m - 1e-9 <= lowest < -1e-3
    assert travelled > 0.4                                   # measured 0.46 m


@pytest.mark.slow
@pytest.mark.parametrize('swing_done', [0.9, 0.95])
def test_a_velocity_step_as_a_swing_ends_does_not_drag_the_rig_back(swing_done):
    """
    rig_sand: walking backwards, the command dropped when the rear swing is this far done.

    The landing point jumps 13 cm forward at once (``dV duty cycle / 2``), the foot cannot
    follow it and lands short of it. A stance reference left at the landing point would drag
    the foot over the sand to it and the body back by as much: the stance begins where the
    foot landed.
    """
    rig = scenario('rig_sand')
    with LockstepExperiment(rig, 'fuzzy_adaptive') as experiment:
        experiment.start()
        rear = experiment.gait.legs['rear']
        while experiment.time < 8.0:                     # the rear leg swings from 7.2 s
            experiment.cycle()
        backwards_from = experiment.time
        experiment.command[0] = -2.0 * experiment.gait.parameters.max_speed
        while rear.stance or rear.swing_progress < swing_done:
            experiment.cycle()
        dropped_at = experiment.time
        experiment.command[:] = 0.0
        while experiment.time < dropped_at + 3.0:
            experiment.cycle()
        limit = experiment.gait.parameters.max_speed
        quarter = int(round(0.25 / experiment.dt))
        time, x = experiment.trace.body['time'], experiment.trace.body['x']
    assert dropped_at - backwards_from < 2.0, 'the rear leg was not in its swing'
    since = x[time >= backwards_from]
    worst = float(np.min(since[quarter:] - since[:-quarter]))           # measured -7.5 mm
    assert worst > -(0.25 * limit + 0.003), f'slid {worst * 1000:.1f} mm in 0.25 s'
    walked = x[-1] - x[np.searchsorted(time, dropped_at)]
    assert walked > 0.05, walked     # 3 s at the nominal 0.019 m/s: 56 mm; measured 58 mm


@pytest.mark.slow
def test_the_hexapod_on_foam_keeps_its_clearance_within_the_papers_centimetre(hexapod_runs):
    """
    hexapod_soft (400 N/m foam, 4-6 cm sinkage) under active compliance with sinkage learnt.

    The bar is the paper's (ground clearance within 1 cm, attitude within 1 deg), met on a slow
    ripple gait: 7.4 mm, 0.81 deg. The tripod it walked before rolled 1.28 deg (the middle leg
    alone on its side sank to its reach); before the unloading stiffness was observed the body
    rose 7 mm at every change of tripod (11.6 mm, 1.8 deg).
    """
    record, _ = hexapod_runs['foam']
    assert record['body_height_fluctuation_mm'] < 10.0
    assert record['attitude_fluctuation_deg'] < 1.0
