# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Per-leg force tracking on simulated ground, through the real sensing filter."""

import math

from hexapod_compliance.control.force_tracking import (
    ForceTrackingConfig, ForceTrackingController, STATE_LABELS)
from hexapod_compliance.control.leg_controller import LegController
from hexapod_compliance.locomotion.body import geometry_for
from hexapod_compliance.sim.point_foot import simulate_point_foot
from hexapod_compliance.sim.soil import ElasticSoil, PlasticSoil
import numpy as np
import pytest

SURFACE = 0.2          # ground 0.2 m below the mount (body height)
F_R = 12.0             # the rig paper's desired force, N


def steady_error_pct(run, seconds=1.0, rate_hz=100.0):
    tail = run.force[-int(seconds * rate_hz):]
    return 100.0 * np.max(np.abs(tail - F_R)) / F_R


@pytest.mark.parametrize('mode', ['adaptive', 'fuzzy_adaptive'])
@pytest.mark.parametrize('k_e', [2.0e3, 1.0e4, 5.0e4])
@pytest.mark.parametrize('x_e_error', [-0.02, 0.02])
def test_tracks_the_desired_force_on_elastic_ground(mode, k_e, x_e_error):
    controller = ForceTrackingController(ForceTrackingConfig(mode=mode))
    controller.reset(x_e_hat=SURFACE + x_e_error)
    run = simulate_point_foot(controller, ElasticSoil(k_e), SURFACE, F_R, duration=8.0,
                              start_depth=SURFACE + 5.0 / k_e)
    assert steady_error_pct(run) < 0.4
    assert run.contact[-200:].all()


@pytest.mark.parametrize('mode', ['adaptive', 'fuzzy_adaptive'])
def test_tracks_the_desired_force_on_ground_that_sinks_under_load(mode):
    sand = PlasticSoil()
    controller = ForceTrackingController(ForceTrackingConfig(mode=mode))
    run = simulate_point_foot(controller, sand, SURFACE, F_R, duration=8.0,
                              start_depth=SURFACE - 0.01)
    assert steady_error_pct(run) < 0.4
    assert sand.sinkage > 1e-3                          # the foot did sink
    touchdown = np.argmax(run.contact)
    assert run.foot_depth[-1] > run.foot_depth[touchdown] + 1e-3


def test_open_loop_follows_the_reference_and_does_not_track_force():
    controller = ForceTrackingController(ForceTrackingConfig(mode='open_loop'))
    run = simulate_point_foot(controller, ElasticSoil(1.0e4), SURFACE, F_R, duration=3.0,
                              start_depth=SURFACE + 0.005)
    # No force feedback: the foot stays at its reference 5 mm deep, whatever the force.
    assert run.force[-1] == pytest.approx(1.0e4 * 0.005, rel=1e-3)


def test_touchdown_from_the_air_then_tracking():
    controller = ForceTrackingController()
    run = simulate_point_foot(controller, PlasticSoil(), SURFACE, lambda t: min(F_R, 12.0 * t),
                              duration=6.0, start_depth=SURFACE - 0.01)
    assert not run.contact[0]
    assert steady_error_pct(run) < 0.4
    state = dict(zip(STATE_LABELS, run.state[-1]))
    assert state['f_error'] == pytest.approx(F_R - run.filtered_force[-1])
    assert state['x_r'] > state['x_e_hat']          # the reference lies below the ground


def test_the_nominal_ground_start_is_the_paper_s_fixed_x_e_hat_0():
    """
    ``ground_start: nominal`` starts a stance's x_e_hat at nominal_ground_m, not at the foot.

    A slow estimator (xi 1) shows where it started.
    """
    starts = {}
    for start in ('touchdown', 'nominal'):
        controller = ForceTrackingController(ForceTrackingConfig(
            mode='adaptive', xi0=1.0, xi_min=1.0, ground_start=start,
            nominal_ground_m=SURFACE + 0.05))
        run = simulate_point_foot(controller, ElasticSoil(1.0e4), SURFACE, F_R, duration=10.0,
                                  start_depth=SURFACE - 0.01)
        touchdown = int(np.argmax(run.contact))
        starts[start] = dict(zip(STATE_LABELS, run.state[touchdown + 1]))['x_e_hat']
        assert steady_error_pct(run) < 0.4                   # it converges from either
    assert starts['touchdown'] == pytest.approx(SURFACE, abs=0.005)
    assert starts['nominal'] > SURFACE + 0.03
    with pytest.raises(ValueError, match='ground_start'):
        ForceTrackingConfig(ground_start='somewhere').validated()


def step_sizes(commands):
    return np.abs(np.diff(commands))


@pytest.mark.parametrize('change', [
    {'mode': 'adaptive'}, {'mode': 'open_loop'}, {'k_d': 400.0}, {'xi_update': 'absolute'},
    {'b_d': 80.0}])
def test_mode_and_gain_changes_are_bumpless(change):
    controller = ForceTrackingController()
    soil = ElasticSoil(1.0e4)
    dt, depth, commands = 0.01, SURFACE + 0.0005, []
    for k in range(600):
        if k == 300:
            controller.configure(**change)
        force = soil.reaction(depth - SURFACE)
        command = controller.update(dt, [0.0, 0.0, force], force > 0.5, [0.0, 0.0, -depth],
                                    [0.0, 0.0, -SURFACE], F_R)
        depth = -command[2]
        commands.append(depth)
    steps = step_sizes(commands)
    settled = steps[250:299].max()
    assert steps[299] <= max(5 * settled, 1e-5), 'the change made the command jump'


def test_non_finite_input_is_refused_and_leaves_the_state_alone():
    controller = ForceTrackingController()
    args = (0.01, [0.0, 0.0, 10.0], True, [0.0, 0.0, -0.2], [0.0, 0.0, -0.2], F_R)
    controller.update(*args)
    before = controller.state().copy()
    for bad in (0.01, [0.0, 0.0, math.nan], True, [0.0, 0.0, -0.2], [0.0, 0.0, -0.2], F_R), \
            (0.01, [0.0, 0.0, 10.0], True, [0.0, 0.0, math.inf], [0.0, 0.0, -0.2], F_R), \
            (0.01, [0.0, 0.0, 10.0], True, [0.0, 0.0, -0.2], [0.0, 0.0, -0.2], math.nan), \
            (0.0, [0.0, 0.0, 10.0], True, [0.0, 0.0, -0.2], [0.0, 0.0, -0.2], F_R):
        with pytest.raises(ValueError, match='finite'):
            controller.update(*bad)
    np.testing.assert_array_equal(controller.state(), before)


@pytest.mark.parametrize('change, message', [
    ({'mode': 'stiff'}, 'mode'), ({'xi0': 1000.0}, 'xi0'), ({'k_d': -5.0}, 'k_d'),
    ({'xi_min': 500.0}, 'xi0'), ({'m_d': math.inf}, 'finite'), ({'k_e_min': 0.0}, 'k_e_min')])
def test_invalid_configuration_is_refused_and_the_old_one_kept(change, message):
    controller = ForceTrackingController()
    before = controller.config
    with pytest.raises(ValueError, match=message):
        controller.configure(**change)
    assert controller.config == before


def test_tangential_command_follows_the_reference_and_normal_can_be_tilted():
    normal = np.array([0.0, math.sin(0.2), -math.cos(0.2)])
    controller = ForceTrackingController(normal=normal)
    reference = np.array([0.05, -0.01, -0.2])
    command = controller.update(0.01, [0.0, 0.0, 0.0], False, reference, reference, F_R)
    np.testing.assert_allclose(command, reference, atol=1e-12)
    with pytest.raises(ValueError, match='normal'):
        ForceTrackingController(normal=[0.0, 0.0, 0.0])


def test_config_from_a_parameter_mapping():
    config = ForceTrackingConfig.from_mapping({'mode': 'adaptive', 'k_d': 250, 'legs': ['front']})
    assert config.mode == 'adaptive' and config.k_d == 250.0


def press_on_spring(controller, stiffness, desired, cycles, start_force=1.0, soil=None):
    """Press the foot on an ideal spring (servo exact); return the commanded depths."""
    soil, commands = ElasticSoil(stiffness) if soil is None else soil, []
    depth = SURFACE + start_force / stiffness
    for k in range(cycles):
        force = soil.reaction(depth - SURFACE)
        command = controller.update(0.01, [0.0, 0.0, force], force > 0.5, [0.0, 0.0, -depth],
                                    [0.0, 0.0, -SURFACE], desired(k))
        depth = -command[2]
        commands.append(depth)
    return np.array(commands)


@pytest.mark.parametrize('form', ['setpoint', 'trajectory'])
def test_a_step_of_the_desired_force_moves_the_foot_smoothly_only_as_a_setpoint(form):
    """The reference x_r jumps by dF_r / k_eq_hat; as a setpoint the command stays continuous."""
    controller = ForceTrackingController(ForceTrackingConfig(mode='adaptive',
                                                             reference_form=form))
    commands = press_on_spring(controller, 1.0e4, lambda k: F_R if k < 200 else 18.0, 400,
                               start_force=F_R)
    first_step = abs(commands[200] - commands[199])
    if form == 'setpoint':
        assert first_step < 1e-3                          # under 1 mm (10 N on this ground)
        assert 1.0e4 * (commands[-1] - SURFACE) == pytest.approx(18.0, rel=0.01)
    else:
        assert first_step > 2e-3                          # the jump of x_r passes through


def test_the_foot_stops_where_it_touches_down():
    """A swing foot still moving down when contact comes is held there, not driven on."""
    controller = ForceTrackingController(ForceTrackingConfig(mode='adaptive'))
    reference = [0.0, 0.0, -SURFACE + 0.01]
    for depth in np.linspace(SURFACE - 0.01, SURFACE - 0.0002, 10):      # moving down
        controller.update(0.01, [0.0, 0.0, 0.0], False, [0.0, 0.0, -depth], reference, 0.0,
                          stance=False)
    command = controller.update(0.01, [0.0, 0.0, 1.0], True, [0.0, 0.0, -SURFACE], reference,
                                0.0, stance=True)
    assert -command[2] == pytest.approx(SURFACE, abs=1e-4)


@pytest.mark.parametrize('stance_late_s, searches', [(0.05, True), (0.5, False)])
def test_a_touch_just_before_the_stance_flag_is_the_touchdown(stance_late_s, searches):
    """
    The gait lands a foot on a contact and says so a message later, maybe after a light touch.

    The stance then searches down for the ground; a stance long after any contact follows its
    reference (a robot on its stand keeps its legs where they are).
    """
    controller = ForceTrackingController(ForceTrackingConfig(mode='fuzzy_adaptive'))
    reference = [0.0, 0.0, -SURFACE]
    controller.update(0.01, [0.0, 0.0, 0.7], True, reference, reference, 0.0, stance=False)
    for _ in range(round(stance_late_s / 0.01)):        # the touch is over, still in swing
        controller.update(0.01, [0.0, 0.0, 0.0], False, reference, reference, 0.0, stance=False)
    depths = [-controller.update(0.01, [0.0, 0.0, 0.0], False, reference, reference, 2.0)[2]
              for _ in range(50)]
    config = controller.config
    if searches:
        assert depths[-1] - SURFACE == pytest.approx(50 * 0.01 * config.search_speed_mps,
                                                     rel=0.05)
    else:
        assert depths == pytest.approx([SURFACE] * 50, abs=1e-4)


def test_soft_ground_is_pressed_at_its_own_pace():
    """Observing the pressing stiffness makes the loop faster on soft ground, same on stiff."""
    def rise_cycles(pressing, stiffness):
        controller = ForceTrackingController(ForceTrackingConfig(
            mode='adaptive', pressing_stiffness=pressing))
        commands = press_on_spring(controller, stiffness, lambda k: F_R, 300)
        force = stiffness * (commands - SURFACE)
        return int(np.argmax(force >= 0.9 * F_R))
    assert rise_cycles('observed', 2.0e3) < 0.5 * rise_cycles('fixed', 2.0e3)
    stiff = rise_cycles('observed', 1.0e5), rise_cycles('fixed', 1.0e5)
    assert stiff[0] == pytest.approx(stiff[1], abs=3) and stiff[1] > 0


def unloading_cycles(soil, sinkage, stiff_retreat=False, high=25.0, low=8.0,
                     mode='active_compliance'):
    """
    Count the cycles after F_p falls from ``high`` to ``low`` until the force is 90 % down.

    On ``soil`` (servo exact), the foot planned ``sinkage(F_p)`` into it (eq. 4's s_p, as the
    gait plans it for active compliance).
    """
    controller = ForceTrackingController(ForceTrackingConfig(mode=mode))
    if stiff_retreat:             # as before the unloading was observed: every retreat stiff
        k_max = controller.unloading.k_max
        controller.unloading.configure(k_max, k_max, controller.unloading.window,
                                       controller.unloading.min_travel)
    depth, forces = SURFACE + 1e-3, []
    for k in range(900):
        force = soil.reaction(depth - SURFACE)
        desired = high if k < 300 else low
        command = controller.update(0.01, [0.0, 0.0, force], force > 0.5, [0.0, 0.0, -depth],
                                    [0.0, 0.0, -SURFACE - sinkage(desired)], desired)
        depth = -command[2]
        forces.append(force)
    forces = np.array(forces)
    assert forces[299] == pytest.approx(high, rel=0.05)
    settled = forces[-1]                 # on sand's stiff branch a little above F_p (eq. 3)
    return int(np.argmax(np.abs(forces[300:] - settled) <= 0.1 * (high - settled)))


@pytest.mark.parametrize('stiffness', [400.0, 2.0e3, 1.0e4])
def test_soft_ground_is_unloaded_at_its_own_pace(stiffness):
    """
    Foam gives back what it was pressed: under active compliance the foot follows it.

    Predicting each retreat with the stiff ground's 2e5 N/m held a foot on 400 N/m foam to a
    few cm/s, so that the leg being unloaded still carried the body while the others took it
    over (the hexapod rose 7 mm at every change of tripod).
    """
    def elastic(force):
        return force / stiffness
    observed = unloading_cycles(ElasticSoil(stiffness), elastic)
    assert observed < 0.5 * unloading_cycles(ElasticSoil(stiffness), elastic, stiff_retreat=True)


@pytest.mark.parametrize('soil', [ElasticSoil(1.0e5), PlasticSoil()], ids=['hard', 'sand'])
def test_stiff_ground_and_sand_are_unloaded_as_stiff_ground(soil):
    """Hard ground, and sand along its elastic branch, show their stiffness: nothing changes."""
    def sinkage(force):              # sand: what the load of 25 N left (a permanent sinkage)
        return soil.sinkage_at_load(25.0) if isinstance(soil, PlasticSoil) else force / 1.0e5
    observed = unloading_cycles(soil, sinkage)
    soil.reset()
    assert observed == unloading_cycles(soil, sinkage, stiff_retreat=True)


@pytest.mark.parametrize('mode', ['adaptive', 'fuzzy_adaptive'])
def test_the_force_tracking_modes_unload_as_stiff_ground(mode):
    """Measured on the rig's sand (steady error 1.5 -> 2.3 % with it): every retreat stiff."""
    def elastic(force):
        return force / 2.0e3
    cycles = [unloading_cycles(ElasticSoil(2.0e3), elastic, stiff, mode=mode)
              for stiff in (False, True)]
    assert cycles[0] == cycles[1]


def stance_on_foam_beyond_reach(wind_up_guard=True):
    """
    Plan a hexapod middle leg 8 cm into 400 N/m foam (out of its reach) under 25 N.

    After 1 s the plan comes back within reach under 8 N. Returns the commanded feet (m,
    base_link, the servo exact) and whether each command was reachable, one row per cycle.
    """
    geometry = geometry_for('hexapod')
    mount = geometry.leg('lm')
    leg = LegController(mount, ForceTrackingConfig(mode='active_compliance'))
    if not wind_up_guard:
        leg.tracking.limit = lambda achieved: None
    surface = geometry.nominal_foot('lm', 0.16)
    joints = mount.kinematics.inverse(mount.body_to_leg(surface)).joints
    feet, reachable = [], []
    for k in range(200):
        foot = mount.foot_in_body(joints)
        force = 400.0 * max(0.0, surface[2] - foot[2])
        deep, desired = (0.08, 25.0) if k < 100 else (0.02, 8.0)
        command = leg.update(0.01, joints, [0.0, 0.0, force], force > 0.5, True,
                             surface - [0.0, 0.0, deep], desired)
        joints = command.joints
        feet.append(mount.foot_in_body(joints) - surface)
        reachable.append(command.reachable)
    return np.array(feet), np.array(reachable)


def test_a_leg_held_at_its_reach_stays_where_planned_and_comes_back_at_once():
    """
    The joint limits stop the command, not the impedance: nothing winds up beyond reach.

    Wound up, the command went on 3 cm beyond the reach, which dragged the stretched foot 1 cm
    inwards (the closest pose to a target further down) and kept it at the reach for 0.1 s
    after the plan had come back.
    """
    for guarded in (True, False):
        feet, reachable = stance_on_foam_beyond_reach(guarded)
        assert not reachable[99]                                # stretched to its reach
        back = int(np.argmax(reachable[100:]))
        drag = float(np.max(np.abs(feet[50:100, :2])))
        if guarded:
            assert back == 0 and drag < 1e-3
        else:
            assert back >= 5 and drag > 5e-3
