# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Gait generation without ROS: timing, support-leg motion, step adaptation, load sharing."""

import math

from hexapod_compliance.locomotion.body import hexapod_geometry, rig_geometry
from hexapod_compliance.locomotion.gait import (
    GaitGenerator, GaitInputs, GaitParameters, PHASE_OFFSETS)
from hexapod_compliance.locomotion.gait_cycle import body_velocity
import numpy as np
import pytest

DT = 0.01
HEIGHT = 0.2 + 0.015


def walk(gait, seconds, ground=-0.2, velocity=None, transfer_forces=None, height=HEIGHT,
         supports=None):
    """Step ``gait`` with contact wherever a foot reaches ``ground`` (z in base_link)."""
    log = []
    for _ in range(int(round(seconds / DT))):
        # The nominal speed, once the gait has started (as the gait_generator node does).
        v = velocity if velocity is not None else \
            [gait.parameters.nominal_speed if gait.started else 0.0, 0.0, 0.0]
        contacts = {leg: state.reference[2] <= ground + 1e-9
                    for leg, state in gait.legs.items()}
        plans = gait.update(DT, GaitInputs(v, 0.0, contacts, transfer_forces or {}, height, 0.0))
        log.append(plans)
        if supports is not None:
            supports.append(gait.support)
    return log


def test_rig_gait_timing_stride_and_single_support():
    gait = GaitGenerator(rig_geometry())
    log = walk(gait, 16.0)
    stance = np.array([[plans[leg].stance for leg in ('front', 'rear')] for plans in log])
    assert stance[:, 0].mean() == pytest.approx(0.75, abs=0.03)       # duty factor
    assert not np.any(~stance[:, 0] & ~stance[:, 1])                  # never both in the air
    front_x = np.array([plans['front'].reference[0] for plans in log])
    touchdowns = [k for k in range(1, len(log)) if stance[k, 0] and not stance[k - 1, 0]]
    travel = 0.15 * 0.75                  # the body moves a stride per cycle, the foot a stance
    assert front_x[touchdowns[0]] == pytest.approx(0.15 + travel / 2, abs=1e-3)
    # In stance the foot moves back by the stance travel over the stance time.
    assert front_x[touchdowns[0]] - front_x[touchdowns[0] + 599] == pytest.approx(travel,
                                                                                  abs=2e-3)
    forces = np.array([[plans[leg].desired_force for leg in ('front', 'rear')] for plans in log])
    assert forces.sum(axis=1) == pytest.approx(np.full(len(log), 24.0), abs=1e-6)
    # A landing foot's least force comes out of the other leg's share.
    touchdown = gait.parameters.touchdown_force_n
    assert forces[touchdowns[0], 0] == pytest.approx(touchdown, abs=1e-6)
    single = ~stance[:, 1]
    assert np.allclose(forces[single, 0], 24.0)


def test_support_legs_move_as_the_body_velocity_dictates():
    gait = GaitGenerator(hexapod_geometry(), GaitParameters(gait='stand'))
    start = gait.legs['lf'].reference.copy()
    walk(gait, 1.0, velocity=[0.02, 0.01, 0.0])
    np.testing.assert_allclose(gait.legs['lf'].reference, start - [0.02, 0.01, 0.0],
                               atol=1e-9)


@pytest.mark.parametrize('geometry, command', [
    (rig_geometry, [0.1, 0.05, 0.0]), (hexapod_geometry, [0.06, -0.08, 0.0])])
def test_the_body_is_kept_to_a_stride_per_stance(geometry, command):
    """
    A command faster than ``stride / (duty cycle)`` is walked at that speed, in its direction.

    Faster, the landing point (half a stance's travel ahead) leaves the legs' reach: a /cmd_vel
    flood at the rig's 0.1 m/s once flung its body 17 cm.
    """
    gait = GaitGenerator(geometry(), GaitParameters(gait='stand'))
    limit = gait.parameters.max_speed
    start = gait.legs[gait.geometry.leg_names[0]].reference.copy()
    walk(gait, 1.0, velocity=command)
    walkable = np.array(command)
    if gait.geometry.on_rails:
        walkable[1] = 0.0                        # the rig takes x only
    expected = walkable * limit / np.linalg.norm(walkable)
    np.testing.assert_allclose(gait.velocity, expected, atol=1e-12)
    np.testing.assert_allclose(gait.legs[gait.geometry.leg_names[0]].reference,
                               start - expected, atol=1e-9)
    walk(gait, 0.1, velocity=0.5 * expected)
    np.testing.assert_allclose(gait.velocity, 0.5 * expected, atol=1e-12)   # slower: as asked


def test_swing_ends_on_early_contact_and_searches_when_the_ground_is_lower():
    gait = GaitGenerator(rig_geometry())
    high = walk(gait, 5.0, ground=-0.19)                 # ground 1 cm higher than planned
    rear = [plans['rear'] for plans in high]
    landed = next(k for k in range(1, len(rear)) if rear[k].stance and not rear[k - 1].stance)
    assert landed * DT < 4.0                             # before the planned end of swing
    assert rear[landed].reference[2] == pytest.approx(-0.19, abs=2e-3)
    gait = GaitGenerator(rig_geometry())
    walk(gait, 0.51)                                     # start, standing on both feet
    low = walk(gait, 5.5, ground=-0.215)                 # then the ground is 1.5 cm lower
    rear = [plans['rear'] for plans in low]
    assert any(p.searching for p in rear)
    landed = next(k for k in range(1, len(rear)) if rear[k].stance and not rear[k - 1].stance)
    assert rear[landed].reference[2] == pytest.approx(-0.215, abs=1e-3)


def test_search_stops_at_its_depth_limit():
    gait = GaitGenerator(rig_geometry(), GaitParameters(search_depth_m=0.01))
    log = walk(gait, 6.0, ground=-0.5)                   # no ground at all
    rear_z = min(plans['rear'].reference[2] for plans in log)
    assert rear_z >= -0.2 - 0.01 - 1e-3


def test_a_force_against_the_swing_stops_the_foot():
    gait = GaitGenerator(rig_geometry())
    walk(gait, 4.0)                                       # the front leg is in swing now
    assert not gait.legs['front'].stance
    x_before = gait.legs['front'].reference[0]
    z_before = gait.legs['front'].reference[2]
    progress = gait.legs['front'].swing_progress
    log = walk(gait, 0.3, transfer_forces={'front': -20.0})
    assert all(plans['front'].blocked for plans in log)
    assert gait.legs['front'].swing_progress == progress            # stopped ...
    speed = gait.parameters.obstacle_lift_speed_mps
    assert gait.legs['front'].reference[0] == pytest.approx(x_before - 0.25 * speed * 0.3)
    assert gait.legs['front'].reference[2] == pytest.approx(z_before + speed * 0.3)  # ... rises
    # Free again: the swing goes on and keeps the detour (it does not drop onto the obstacle).
    lift = gait.legs['front'].detour[2]
    plans = walk(gait, 0.01)[-1]['front']
    assert not plans.blocked and gait.legs['front'].swing_progress > progress
    assert gait.legs['front'].detour[2] == lift and lift == pytest.approx(speed * 0.3)


@pytest.mark.parametrize('measured', [True, False])
def test_a_stance_begins_where_the_foot_touched_down(measured):
    """
    Rig: the front foot lands early, 4 cm behind its swing reference.

    A leg that did not keep up with a landing point a velocity step moved on lands so. Given
    the measured foot, its stance begins where it stands (the height stays the reference's)
    and moves back as the body velocity dictates: a stance reference left 4 cm ahead drags the
    foot over the ground to it, and the body back. Without a measured foot, at the swing's
    reference.
    """
    gait = GaitGenerator(rig_geometry())
    walk(gait, 4.0)                                       # the front leg is in swing now
    front = gait.legs['front']
    while front.swing_progress <= 0.6:
        walk(gait, DT)
    assert not front.stance
    swing_reference = front.reference.copy()
    foot = swing_reference - [0.04, 0.0, 0.01]
    feet = {'front': foot, 'rear': gait.legs['rear'].reference.copy()} if measured else None
    velocity = np.array([gait.parameters.nominal_speed, 0.0, 0.0])
    contacts = {'front': True, 'rear': True}
    gait.update(DT, GaitInputs(velocity, 0.0, contacts, {}, HEIGHT, 0.0, feet=feet))
    assert front.stance
    landed = np.r_[(foot if measured else swing_reference)[:2], swing_reference[2]]
    np.testing.assert_allclose(front.reference, landed, atol=1e-12)
    gait.update(DT, GaitInputs(velocity, 0.0, contacts, {}, HEIGHT, 0.0, feet=feet))
    np.testing.assert_allclose(front.reference, landed - velocity * DT, atol=1e-12)


def test_body_height_term_and_limits_of_the_desired_force():
    gait = GaitGenerator(rig_geometry(), GaitParameters(gait='stand'))
    low = walk(gait, 0.6, height=HEIGHT - 0.01)[-1]
    gain = gait.parameters.height_gain_n_per_m
    assert sum(p.desired_force for p in low.values()) == pytest.approx(24.0 + gain * 0.01)
    high = walk(gait, 0.1, height=5.0)[-1]
    assert sum(p.desired_force for p in high.values()) == 0.0


@pytest.mark.parametrize('name', ['tripod', 'wave', 'ripple'])
def test_hexapod_gaits_keep_enough_legs_on_the_ground(name):
    parameters = GaitParameters(gait=name, cycle_s=4.0, duty_factor=0.55 if name == 'tripod'
                                else 5 / 6 if name == 'wave' else 2 / 3, stride_m=0.08,
                                load_ramp_s=0.2, body_weight_n=48.3)
    gait = GaitGenerator(hexapod_geometry(), parameters)
    supports = []
    log = walk(gait, 8.0, supports=supports)
    in_stance = np.array([[plans[leg].stance for leg in PHASE_OFFSETS[name]] for plans in log])
    assert in_stance.sum(axis=1).min() >= 3
    forces = np.array([[plans[leg].desired_force for leg in PHASE_OFFSETS[name]]
                       for plans in log])
    assert forces.sum(axis=1) == pytest.approx(np.full(len(log), 48.3), abs=1e-6)
    # The level body needs no moment: the weight is balanced about the centre every cycle;
    # once the legs are in their gait (a cycle after the start at mid-stance) the support
    # polygon keeps the centre well inside, but for the single cycles in which one foot
    # lifts off before the one ahead of it has reported its touchdown (the gait slows then).
    assert all(support.balanced for support in supports)
    assert max(np.abs(support.residual).max() for support in supports) < 1e-3
    margins = np.array([support.margin_m for support in supports[-int(4.0 / DT):]])
    assert margins.min() > 0.0 and np.mean(margins > 0.02) >= 0.98
    assert gait.speed_scale == 1.0
    assert np.all(forces >= -1e-9)


def test_parameter_changes_keep_phase_and_references_continuous_and_bad_ones_are_refused():
    gait = GaitGenerator(rig_geometry())
    walk(gait, 3.0)
    phase, reference = gait.phase, gait.legs['front'].reference.copy()
    gait.configure(cycle_s=6.0, stride_m=0.1)
    assert gait.phase == phase
    np.testing.assert_array_equal(gait.legs['front'].reference, reference)
    for change, reason in (({'duty_factor': 0.3}, 'duty_factor'), ({'gait': 'gallop'}, 'gait'),
                           ({'gait': 'tripod'}, 'legs'), ({'load_ramp_s': 4.0}, 'load_ramp_s')):
        with pytest.raises(ValueError, match=reason):
            gait.configure(**change)
    assert gait.parameters.cycle_s == 6.0


def test_body_velocity_sums_the_commands_within_the_limits():
    linear, yaw = body_velocity([(0.02, 0.0, 0.0, 0.1), (0.0, 0.01, 0.0, 0.5)], max_speed=0.1,
                                max_yaw_rate=0.3, forward_speed=0.025)
    np.testing.assert_allclose(linear, [0.045, 0.01, 0.0])
    assert yaw == 0.3
    fast, _ = body_velocity([(3.0, 4.0, 0.0, 0.0)], max_speed=0.1, max_yaw_rate=0.3)
    np.testing.assert_allclose(fast, [0.06, 0.08, 0.0])


def test_walking_starts_at_mid_stance_so_no_stance_overreaches():
    gait = GaitGenerator(rig_geometry())
    log = walk(gait, 16.0)
    half_travel = 0.15 * 0.75 / 2
    for leg in ('front', 'rear'):
        neutral = gait.legs[leg].neutral[0]
        offsets = [plans[leg].reference[0] - neutral for plans in log if plans[leg].stance]
        assert max(abs(x) for x in offsets) <= half_travel + 2e-3, leg
    start = next(k for k, plans in enumerate(log) if not plans['rear'].stance)
    # After standing for a load ramp the rear unloads over another, then lifts off and
    # finishes a swing first.
    assert start * DT == pytest.approx(1.0, abs=0.02)
    assert log[start]['front'].stance
    unloading = [log[k]['rear'].desired_force for k in range(start - 50, start)]
    assert unloading[0] > 10.0 and unloading[-1] < 0.5
    assert np.all(np.diff(unloading) <= 1e-9)


@pytest.mark.parametrize('stopped_after_s', [0.4, 1.7, 3.1, 4.6, 6.2, 7.5])
def test_a_restarted_gait_goes_on_from_where_the_feet_stand(stopped_after_s):
    """A new gait under feet an earlier one left mid-cycle: no slide back, the same phase."""
    earlier = GaitGenerator(rig_geometry())
    walk(earlier, 2.0)                                   # started (stand, unload, step)
    walk(earlier, stopped_after_s)
    feet = {leg: state.reference.copy() for leg, state in earlier.legs.items()}
    restarted = GaitGenerator(rig_geometry())
    contacts = dict.fromkeys(feet, True)
    log = [restarted.update(DT, GaitInputs([0.0, 0.0, 0.0], 0.0, contacts, {}, HEIGHT, 0.0,
                                           feet=feet))]
    for leg in feet:
        np.testing.assert_allclose(log[0][leg].reference[:2], feet[leg][:2], atol=1e-12)
    while not restarted.started:                          # stands for a load ramp, then goes
        log += walk(restarted, DT)
    gap = (restarted.phase - DT / 8.0 - earlier.phase) % 1.0
    assert min(gap, 1.0 - gap) < 0.01                    # where the earlier gait stopped
    log += walk(restarted, 16.0)
    # A foot the earlier gait was lifting is unloaded first: it goes on back for a load ramp.
    p = restarted.parameters
    reach = 0.15 * 0.75 / 2 + p.nominal_speed * p.load_ramp_s
    for leg in feet:
        stance = np.array([plans[leg].reference[:2] for plans in log if plans[leg].stance])
        steps = np.linalg.norm(np.diff(stance, axis=0), axis=1)
        assert np.sum(steps > 1e-3) <= 4, leg            # moves smoothly: touchdowns only
        assert np.max(np.abs(stance[:, 0] - restarted.legs[leg].neutral[0])) \
            <= reach + 2e-3, leg


def test_the_swing_lands_softly_on_the_ground_the_body_height_shows():
    gait = GaitGenerator(rig_geometry())
    low_body = HEIGHT - 0.005                          # the ground is 5 mm higher in base_link
    log = walk(gait, 6.0, ground=-0.195, height=low_body)
    front = [plans['front'] for plans in log]
    landed = next(k for k in range(1, len(front)) if front[k].stance and not front[k - 1].stance)
    z = np.array([p.reference[2] for p in front[landed - 5:landed + 1]])
    assert z[-1] == pytest.approx(-0.195, abs=1e-3)
    assert np.max(np.abs(np.diff(z))) / DT < 0.005     # under 5 mm/s at touchdown


def test_walking_waits_until_every_foot_stands():
    gait = GaitGenerator(rig_geometry())
    phase = gait.phase
    in_the_air = walk(gait, 1.0, ground=-0.5)            # on the stand: no contact
    assert gait.phase == phase and all(p.stance for plans in in_the_air
                                       for p in plans.values())
    assert gait.standing_s() == 0.0 and gait.stand_interruptions == 0
    walk(gait, 0.3)                                      # standing, not yet for a load ramp
    assert not gait.started and gait.standing_s() == pytest.approx(0.3, abs=2 * DT)
    walk(gait, 0.3, ground=-0.5)                         # lifted again: the wait starts over
    assert gait.standing_s() == 0.0 and gait.stand_interruptions == 1
    walk(gait, 0.6)                                      # standing for a load ramp: go
    assert gait.started and gait.phase != phase


def test_a_foot_that_bounces_while_the_gait_waits_does_not_hold_the_start_for_ever():
    """
    Contact lost now and then for a few cycles (a landing foot bouncing) is standing.

    Seen in the fault campaign: a restarted gait whose landing foot bounced restarted its wait
    14 times in 3 s and never walked.
    """
    gait = GaitGenerator(rig_geometry())
    for k in range(int(round(0.6 / DT))):
        bouncing = k % 15 >= 7                           # 80 ms off in every 150 ms
        gait.update(DT, GaitInputs(np.zeros(3), 0.0, {'front': not bouncing, 'rear': True}, {},
                                   HEIGHT, 0.0))
    assert gait.started and gait.stand_interruptions == 0
    gait = GaitGenerator(rig_geometry())
    for k in range(int(round(1.0 / DT))):
        lifted = k % 50 >= 20                            # 300 ms off: off the ground
        gait.update(DT, GaitInputs(np.zeros(3), 0.0, {'front': not lifted, 'rear': True}, {},
                                   HEIGHT, 0.0))
    assert not gait.started and gait.stand_interruptions == 2


def test_a_steady_tilt_is_levelled_by_the_attitude_integral_within_its_limit():
    """Rolled 1 deg (left side up), the right legs are asked for more, more with time."""
    def gait_with(integral_gain):
        parameters = GaitParameters(gait='stand', body_weight_n=48.3,
                                    attitude_gain_nm_per_rad=0.0,
                                    attitude_damping_nm_s_per_rad=0.0,
                                    attitude_integral_nm_per_rad_s=integral_gain,
                                    attitude_integral_limit_nm=0.5)
        return GaitGenerator(hexapod_geometry(), parameters)

    def right_minus_left(gait, seconds):
        contacts = dict.fromkeys(gait.legs, True)
        for _ in range(int(round(seconds / DT))):
            plans = gait.update(DT, GaitInputs(np.zeros(3), 0.0, contacts, {}, HEIGHT, 0.0,
                                walking=False, attitude=(math.radians(1.0), 0.0, 0.0, 0.0)))
        return sum(plans[leg].desired_force for leg in ('rf', 'rm', 'rr')) - \
            sum(plans[leg].desired_force for leg in ('lf', 'lm', 'lr'))
    # Without the integral the tilted feet alone shift some load to the right (the centre of
    # mass moves over them); the integral adds to that.
    geometric = right_minus_left(gait_with(0.0), 1.0)
    gait = gait_with(10.0)
    early, later, saturated = (right_minus_left(gait, t) - geometric for t in (0.5, 1.0, 10.0))
    assert 0.0 < early < later < saturated
    # At the limit the moment is 0.5 N m: the extra force difference times the feet's lever.
    lever = abs(gait.legs['lf'].reference[1])
    assert saturated * lever == pytest.approx(0.5, rel=0.05)


def test_a_swing_can_rise_before_it_moves_on_and_come_down_from_above():
    gait = GaitGenerator(rig_geometry(), GaitParameters(swing_lift_fraction=0.3))
    log = walk(gait, 16.0)
    front = [plans['front'] for plans in log]
    lift_off = next(k for k in range(1, len(front)) if front[k - 1].stance and not front[k].stance)
    landing = next(k for k in range(lift_off, len(front)) if front[k].stance)
    swing = np.array([p.reference for p in front[lift_off:landing]])
    steps = len(swing) - 1
    rising, falling = swing[:int(0.3 * steps)], swing[-int(0.3 * steps):]
    assert np.ptp(rising[:, 0]) < 1e-9 and rising[-1, 2] > rising[0, 2] + 0.01   # only up
    assert np.ptp(falling[:, 0]) < 1e-9 and falling[0, 2] > falling[-1, 2] + 0.01  # only down
    assert swing[-1, 0] - swing[0, 0] > 0.1                                     # and on
    with pytest.raises(ValueError, match='swing_lift_fraction'):
        GaitParameters(swing_lift_fraction=0.5).validated(('front', 'rear'))


def test_a_swing_that_comes_down_from_above_comes_straight_down_whatever_the_velocity_does():
    """
    Once its transfer is over the foot comes straight down, onto the landing point of then.

    The landing point is planned with the walked velocity, which a gait slowing at its support
    margin changes every cycle: a foot that followed it came down 3.5 cm back and forth a
    cycle, and met the obstacle's face moving at 0.3 m/s (46.8 N).
    """
    gait = GaitGenerator(rig_geometry(), GaitParameters(swing_lift_fraction=0.3))
    walk(gait, 4.0)
    front = gait.legs['front']
    assert not front.stance
    speed, rng = gait.parameters.max_speed, np.random.default_rng(3)
    references = []
    while not front.stance:
        progress = front.swing_progress
        walk(gait, DT, velocity=[rng.choice([-speed, speed]), 0.0, 0.0])
        references.append((progress, front.reference.copy()))
    transfer = np.array([r for s, r in references if 0.3 < s < 0.7])
    descent = np.array([r for s, r in references if s >= 0.7])
    assert np.max(np.abs(np.diff(transfer[:, 0]))) > 0.01    # the landing point moved before
    assert len(descent) > 10 and np.ptp(descent[:, :2], axis=0).max() < 1e-12
    assert descent[0, 2] > descent[-1, 2] + 0.01                          # on the way down


def test_a_lift_off_waits_while_the_feet_to_carry_the_body_are_not_down():
    """Tripod: the second tripod never reports contact, so the first never lifts off."""
    parameters = GaitParameters(gait='tripod', cycle_s=4.0, duty_factor=0.55, stride_m=0.08,
                                load_ramp_s=0.2, body_weight_n=48.3)
    gait = GaitGenerator(hexapod_geometry(), parameters)
    first, second = ('lf', 'rm', 'lr'), ('rf', 'lm', 'rr')
    lifted = set()
    for _ in range(int(round(8.0 / DT))):
        lifted |= {leg for leg, state in gait.legs.items() if not state.stance}
        contacts = {leg: leg in first or (leg not in lifted) for leg in gait.legs}
        v = [gait.parameters.nominal_speed if gait.started else 0.0, 0.0, 0.0]
        plans = gait.update(DT, GaitInputs(v, 0.0, contacts, {}, HEIGHT, 0.0))
    assert gait.started and set(second) <= lifted       # the second tripod stepped ...
    assert not lifted & set(first)                       # ... the first never left the ground
    assert gait.waiting and gait.support.balanced        # it waits, carrying the body ...
    # ... lowered as far as it may go to the feet that found no ground within their reach
    # (the body height measured here stays, so the height term asks for less than the weight).
    assert gait.height_offset == pytest.approx(-parameters.max_height_offset_m)
    assert sum(plans[leg].desired_force for leg in first) == pytest.approx(
        48.3 - parameters.height_gain_n_per_m * parameters.max_height_offset_m, abs=1e-4)


def test_a_waiting_gait_comes_down_to_a_foot_that_cannot_reach_the_ground_and_walks_on():
    """
    Tripod: once walking, the right front foot's ground is 3.5 cm lower.

    That is beyond its 3 cm search, which at 0.2 m is beyond the leg's reach as well: it stops
    there without contact and the next lift-off waits for it. The ground is where the body's
    height puts it: a body come down by ``-height_offset`` has it that much nearer. (In the
    obstacle scenario a foot on the block held the body high and a foot beside it stopped
    2 mm above the ground at its reach: the gait waited for ever.)
    """
    parameters = GaitParameters(gait='tripod', cycle_s=4.0, duty_factor=0.55, stride_m=0.08,
                                load_ramp_s=0.2, body_weight_n=48.3)
    gait = GaitGenerator(hexapod_geometry(), parameters)
    lowered, waited, offsets, swings, out_of_reach = False, 0, [], 0, set()
    for _ in range(int(round(12.0 / DT))):
        in_stance = gait.legs['rf'].stance
        lowered |= not in_stance
        contacts = {leg: state.reference[2] <= -0.2 - (0.035 if leg == 'rf' and lowered
                                                       else 0.0) - gait.height_offset + 1e-9
                    for leg, state in gait.legs.items()}
        v = [parameters.nominal_speed if gait.started else 0.0, 0.0, 0.0]
        phase = gait.phase
        gait.update(DT, GaitInputs(v, 0.0, contacts, {}, HEIGHT, 0.0))
        waited += gait.waiting
        offsets.append(gait.height_offset)
        swings += in_stance and not gait.legs['rf'].stance
        out_of_reach |= set(gait.out_of_reach)
    assert waited > 0 and lowered and out_of_reach == {'rf'}
    # Down by the 5 mm the foot lacked (the search's last step and the body's may overlap
    # by one cycle), no further, and no faster than the search; then the gait walks on.
    assert offsets[-1] == pytest.approx(-0.005, abs=5e-4)
    assert min(np.diff(offsets)) >= -parameters.search_speed_mps * DT - 1e-12
    assert not gait.waiting and gait.phase != phase and swings >= 3   # it steps on and on


def stand_still(gait, seconds, **kwargs):
    """Update a standing hexapod gait with every foot in contact; return the last plans."""
    contacts = dict.fromkeys(gait.legs, True)
    plans = None
    for _ in range(int(round(seconds / DT))):
        plans = gait.update(DT, GaitInputs(kwargs.pop('velocity', [0.0, 0.0, 0.0]), 0.0,
                                           contacts, {}, HEIGHT, 0.0, **kwargs))
    return plans


def test_a_vertical_velocity_raises_the_height_target_within_its_bound():
    gait = GaitGenerator(hexapod_geometry(), GaitParameters(gait='stand', body_weight_n=48.0,
                                                            max_height_offset_m=0.03))
    contacts = dict.fromkeys(gait.legs, True)
    for _ in range(100):                                   # 1 s up at 2 cm/s
        plans = gait.update(DT, GaitInputs([0.0, 0.0, 0.02], 0.0, contacts, {}, HEIGHT, 0.0))
    assert gait.height_offset == pytest.approx(0.02)
    total = sum(plan.desired_force for plan in plans.values())
    assert total == pytest.approx(48.0 + gait.parameters.height_gain_n_per_m * 0.02, abs=0.2)
    for _ in range(100):                                   # 1 s more: stops at 3 cm
        gait.update(DT, GaitInputs([0.0, 0.0, 0.02], 0.0, contacts, {}, HEIGHT, 0.0))
    assert gait.height_offset == pytest.approx(0.03)
    with pytest.raises(ValueError, match='max_height_offset_m'):
        gait.configure(max_height_offset_m=0.5)


def test_the_heading_is_held_against_a_measured_turn():
    gait = GaitGenerator(hexapod_geometry(), GaitParameters(gait='stand', body_weight_n=48.0,
                                                            heading_gain_per_s=2.0))
    start = {leg: state.reference.copy() for leg, state in gait.legs.items()}
    stand_still(gait, 0.01, yaw=0.0)                       # the heading to keep: 0
    stand_still(gait, 0.5, yaw=math.radians(1.0))          # something turned the body by 1 deg
    # The stance feet turn the body back: in base_link they move as omega = -2 x 1 deg/s.
    turned = gait.legs['lf'].reference - start['lf']
    expected = -np.cross([0.0, 0.0, 2.0 * math.radians(-1.0) * 0.5], start['lf'])
    np.testing.assert_allclose(turned, expected, atol=2e-4)


def test_a_measured_load_on_the_body_is_taken_over_by_the_feet():
    """A 10 N push up on the tube (0.45 m ahead) unloads the front legs and loads the rear."""
    def plans_with(wrench):
        gait = GaitGenerator(hexapod_geometry(), GaitParameters(gait='stand',
                                                                body_weight_n=48.0))
        return stand_still(gait, 1.0, external_wrench=wrench)
    free = plans_with(None)
    pushed = plans_with((np.array([0.0, 0.0, 10.0]), np.array([0.0, -4.5, 0.0])))
    total = sum(plan.desired_force for plan in pushed.values())
    assert total == pytest.approx(sum(p.desired_force for p in free.values()) - 10.0, abs=0.1)
    for leg in ('lf', 'rf'):
        assert pushed[leg].desired_force < free[leg].desired_force - 2.0
    for leg in ('lr', 'rr'):
        assert pushed[leg].desired_force > free[leg].desired_force - 0.5


@pytest.mark.parametrize('above_ground_m', [0.04, 0.006])
def test_a_gait_started_with_a_foot_in_the_air_lowers_it_to_the_ground_then_walks(
        above_ground_m):
    """
    A foot held up (a gait restarted mid-swing) over ground 1 cm below the nominal stance.

    Before, the foot took its nominal height, still above the ground, and the gait waited for
    its contact for ever (seen in CI after a restarted gait_generator). The rear foot stands.
    A foot held 3 cm above the nominal stance goes down to it at once; one held 4 mm below
    it (not raised, yet in the air: seen in CI too) searches on from where it is.
    """
    gait = GaitGenerator(rig_geometry())
    front = gait.legs['front']
    ground = front.neutral[2] - 0.01
    feet = {name: leg.neutral.copy() for name, leg in gait.legs.items()}
    feet['front'][2] = ground + above_ground_m
    log = []
    for _ in range(int(10.0 / DT)):
        contacts = {'front': front.reference[2] <= ground + 1e-9, 'rear': True}
        log.append(gait.update(DT, GaitInputs([0.0, 0.0, 0.0], 0.0, contacts, {}, HEIGHT, 0.0,
                               feet=feet)))
        if gait.started:
            break
    assert not log[0]['front'].stance and log[0]['front'].searching
    assert gait.started, 'the gait never started'
    heights = [plans['front'].reference[2] for plans in log if not plans['front'].stance]
    assert heights[0] == pytest.approx(min(front.neutral[2], feet['front'][2]), abs=1e-3)
    assert np.all(np.diff(heights) <= 1e-12) and heights[-1] <= ground + 1e-9
    # A robot on its stand holds the nominal stance, feet in the air but not raised: unchanged.
    on_stand = GaitGenerator(rig_geometry())
    plans = on_stand.update(DT, GaitInputs(
        [0.0, 0.0, 0.0], 0.0, dict.fromkeys(feet, False), {}, HEIGHT, 0.0,
        feet={name: leg.neutral.copy() for name, leg in on_stand.legs.items()}))
    assert all(plan.stance and not plan.searching for plan in plans.values())


def test_the_rig_on_its_rails_takes_no_sideways_motion_and_no_turn():
    """A /cmd_vel flood once drove the rig's feet 5 cm out of reach, sideways and turned."""
    gait = GaitGenerator(rig_geometry(), GaitParameters(gait='stand', heading_gain_per_s=1.0))
    start = {leg: state.reference.copy() for leg, state in gait.legs.items()}
    contacts = dict.fromkeys(gait.legs, True)
    for _ in range(100):
        gait.update(DT, GaitInputs([0.02, 0.1, 0.01], 0.5, contacts, {}, HEIGHT, 0.0, yaw=0.3))
    for leg, state in gait.legs.items():
        np.testing.assert_allclose(state.reference, start[leg] - [0.02, 0.0, 0.01], atol=1e-9)


def _reach_below(gait, leg, point):
    """Return the lowest point straight below ``point`` (base_link) that ``leg`` reaches."""
    reachable, unreachable = point[2], point[2] - 0.2
    while reachable - unreachable > 1e-5:
        middle = 0.5 * (reachable + unreachable)
        if gait._reachable(leg, np.r_[point[:2], middle]):
            reachable = middle
        else:
            unreachable = middle
    return np.r_[point[:2], reachable]


@pytest.mark.parametrize('above_reach_m', [0.0, 0.01])
def test_a_waiting_gait_comes_down_to_a_stance_foot_hanging_at_its_reach(above_reach_m):
    """
    Tripod: after its first swing the right front foot hangs in stance at its leg's reach.

    It loses contact, the ground 2 mm below the lowest point its leg reaches (a foot that
    landed on a block's edge and slid off it hung so, and the gait waited for ever: its
    reference never searched, the controller did, to the leg's reach). Measured there, the
    body comes down the 2 mm on the other feet and the gait walks on; measured 1 cm above
    its reach, the foot is waited for (its controller searches on), and the body stays.
    """
    parameters = GaitParameters(gait='tripod', cycle_s=4.0, duty_factor=0.55, stride_m=0.08,
                                load_ramp_s=0.2, body_weight_n=48.3)
    gait = GaitGenerator(hexapod_geometry(), parameters)
    swung, hanging_since, out_of_reach, waited = False, None, set(), 0
    for _ in range(int(round(12.0 / DT))):
        rf = gait.legs['rf']
        swung |= not rf.stance
        if hanging_since is None and swung and rf.stance:
            hanging_since = gait.height_offset          # landed, and slides off at once
        contacts = {leg: state.reference[2] <= -0.2 - gait.height_offset + 1e-9
                    for leg, state in gait.legs.items()}
        feet = {leg: state.reference.copy() for leg, state in gait.legs.items()}
        if hanging_since is not None:
            contacts['rf'] = hanging_since - gait.height_offset >= 0.002 - 1e-9
            feet['rf'] = _reach_below(gait, 'rf', rf.reference) + [0.0, 0.0, above_reach_m]
        v = [parameters.nominal_speed if gait.started else 0.0, 0.0, 0.0]
        gait.update(DT, GaitInputs(v, 0.0, contacts, {}, HEIGHT, 0.0, feet=feet))
        out_of_reach |= set(gait.out_of_reach)
        waited += gait.waiting
    assert hanging_since is not None and waited > 0
    if above_reach_m == 0.0:
        assert out_of_reach == {'rf'}
        assert gait.height_offset - hanging_since == pytest.approx(
            -0.002, abs=parameters.search_speed_mps * DT + 1e-9)
        assert not gait.waiting and contacts['rf']               # it walks on
    else:
        assert not out_of_reach and gait.height_offset == hanging_since
        assert gait.waiting                                      # waited for
