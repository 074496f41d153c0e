# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""The leg driver's logic: decoding, clamping, refusing, watchdogs (no ROS, no bus)."""

import math

from hexapod_compliance.freshness import is_fresh
from hexapod_compliance.hardware import protocol
from hexapod_compliance.hardware.driver import LegDriver
from hexapod_compliance.hardware.protocol import BoardState, Command, Frame
from hexapod_compliance.locomotion.kinematics import JOINT_LIMITS
from hypothesis import given, strategies as st
import numpy as np
import pytest


def driver(**kwargs):
    return LegDriver({'front': (1, JOINT_LIMITS), 'rear': (2, JOINT_LIMITS)}, **kwargs)


def heartbeat(node, seq, uptime_ms, state=BoardState.ENABLED):
    return protocol.Heartbeat(node, state, protocol.Fault.NONE, seq, uptime_ms).encode()


def alive(d, now=0.0):
    for node in (1, 2):
        d.handle_frame(heartbeat(node, 0, 0), now)
    return d


@given(st.tuples(*[st.floats(-10.0, 10.0)] * 3), st.sampled_from([0.0, 0.05, 0.5]))
def test_a_setpoint_is_clamped_to_the_joint_limits_or_refused_when_far_outside(
        command, tolerance):
    d = alive(driver(clamp_tolerance_rad=tolerance))
    q = np.array(command)
    outside = np.max(np.maximum(JOINT_LIMITS[:, 0] - q, q - JOINT_LIMITS[:, 1]))
    board = d.boards['front']
    if outside > tolerance:
        with pytest.raises(ValueError, match='outside the joint limits'):
            d.setpoint('front', command, 0.1)
        assert (board.refused_commands, board.frames_sent, board.last_command) == (1, 0, None)
        return
    frame = d.setpoint('front', command, 0.1)
    sent = np.array(protocol.decode(frame).values)
    assert np.all(sent >= JOINT_LIMITS[:, 0]) and np.all(sent <= JOINT_LIMITS[:, 1])
    assert board.clamped_setpoints == (0 if outside <= 0.0 else 1)


@pytest.mark.parametrize('bad', [[math.nan, 2.0, 1.5], [0.0, math.inf, 1.5], [0.0, 2.0]])
def test_non_finite_or_short_commands_are_refused_and_nothing_is_sent(bad):
    d = alive(driver())
    with pytest.raises(ValueError, match='3 finite angles'):
        d.setpoint('front', bad, 0.1)
    assert d.boards['front'].refused_commands == 1
    assert d.boards['front'].frames_sent == 0


def test_no_setpoint_to_a_board_without_heartbeat():
    d = driver(heartbeat_timeout_s=0.5)
    assert d.setpoint('front', [0.0, 2.0, 1.5], 0.0) is None          # never heard
    alive(d, now=1.0)
    assert d.setpoint('front', [0.0, 2.0, 1.5], 1.1) is not None
    d.watchdog(1.6)                                                     # 0.6 s silent
    assert not d.boards['front'].alive
    assert d.board_level(d.boards['front'], 1.6)[0] == 2
    assert d.setpoint('front', [0.0, 2.0, 1.5], 1.6) is None
    d.handle_frame(heartbeat(1, 1, 700), 1.7)                          # it returns
    assert d.setpoint('front', [0.0, 2.0, 1.5], 1.7) is not None


@pytest.mark.parametrize('action, command', [('hold', Command.HOLD),
                                             ('disable', Command.DISABLE)])
def test_command_timeout_holds_or_disables_once(action, command):
    d = alive(driver(command_timeout_s=0.2, timeout_action=action))
    d.setpoint('front', [0.0, 2.0, 1.5], 0.0)
    assert d.watchdog(0.1) == []
    frames = d.watchdog(0.25)
    assert [protocol.decode(f).command for f in frames] == [command]
    assert protocol.decode(frames[0]).node == protocol.BROADCAST
    assert d.watchdog(0.3) == []                                        # only once
    assert d.board_level(d.boards['front'], 0.3)[0] == 1
    d.setpoint('front', [0.0, 2.0, 1.5], 0.35)                          # commands resume
    assert not d.timed_out


def test_the_timeout_action_acts_once_per_stop_whichever_watchdog_calls_it():
    """``time_out``: the second watchdog's way in (leg_driver's on wall time)."""
    d = alive(driver(command_timeout_s=0.2))
    assert d.time_out(0.0) == []                                        # never commanded
    d.setpoint('front', [0.0, 2.0, 1.5], 0.0)
    assert [protocol.decode(f).command for f in d.time_out(0.05)] == [Command.HOLD]
    assert d.watchdog(0.3) == [] and d.time_out(0.3) == [] and d.timeouts == 1
    d.setpoint('front', [0.0, 2.0, 1.5], 0.35)                          # commands resume
    d.command(Command.EMERGENCY_STOP, 0.4)
    assert d.time_out(0.6) == [] and d.watchdog(0.6) == []


def test_a_hold_that_could_not_be_sent_is_sent_at_the_next_check():
    """The bus was closed when the commands stopped: the hold is not claimed, and retried."""
    d = alive(driver(command_timeout_s=0.2))
    d.setpoint('front', [0.0, 2.0, 1.5], 0.0)
    assert len(d.watchdog(0.25)) == 1
    d.watchdog_not_sent()
    assert not d.timed_out and d.timeouts == 0
    assert d.board_level(d.boards['front'], 0.25)[0] == 0
    frames = d.watchdog(0.3)
    assert [protocol.decode(f).command for f in frames] == [Command.HOLD]
    assert d.timed_out and d.timeouts == 1


def test_a_clock_that_jumps_back_makes_the_boards_hold_until_commands_come_again():
    """A command from the 'future' (the clock jumped back 10 s) is stale, not fresh for 10 s."""
    d = alive(driver(command_timeout_s=0.2), now=100.0)
    d.setpoint('front', [0.0, 2.0, 1.5], 100.0)
    frames = d.watchdog(90.0)
    assert [protocol.decode(f).command for f in frames] == [Command.HOLD]
    assert not d.boards['front'].alive                  # its heartbeat is not trusted either
    assert d.frames_per_second(90.0) <= 1                # the traffic count starts again
    d.handle_frame(heartbeat(1, 1, 100), 90.05)
    assert d.setpoint('front', [0.0, 2.0, 1.5], 90.05) is not None
    assert not d.timed_out


def test_a_clock_jump_back_that_the_driver_is_told_of_keeps_every_age():
    """Shifted by the jump, a fresh command stays fresh (no hold), a stopped one stopped."""
    d = alive(driver(command_timeout_s=0.2), now=100.0)
    d.setpoint('front', [0.0, 2.0, 1.5], 100.0)
    d.setpoint('rear', [0.0, 2.0, 1.5], 100.0)
    d.shift_times(-10.0)                                 # 0.0 s old at 90.0, as it was at 100
    assert d.watchdog(90.1) == [] and d.boards['front'].alive
    assert d.frames_per_second(90.1) == 4                # two heartbeats, two setpoints
    frames = d.watchdog(90.25)                           # then no command for 0.25 s: hold
    assert [protocol.decode(f).command for f in frames] == [Command.HOLD]
    stopped = alive(driver(command_timeout_s=0.2), now=100.0)
    stopped.setpoint('front', [0.0, 2.0, 1.5], 99.0)     # stopped 1 s before the jump
    stopped.shift_times(-10.0)
    assert [protocol.decode(f).command for f in stopped.watchdog(90.0)] == [Command.HOLD]


FRESHNESS = [(0.0, 0.0, True), (0.0, 0.2, True), (0.0, 0.2001, False), (100.0, 90.0, False),
             (0.1, 0.0999, False), (None, 0.0, False)]


@pytest.mark.parametrize('stamp, now, fresh', FRESHNESS)
def test_a_value_is_fresh_only_when_neither_too_old_nor_from_the_future(stamp, now, fresh):
    assert is_fresh(stamp, now, 0.2) == fresh


def test_malformed_unknown_and_stale_frames_are_counted_not_used():
    d = alive(driver())
    good = protocol.JointPositions(1, (0.1, 2.0, 1.5), 5, 1).encode()
    assert d.handle_frame(good, 0.0) is not None
    assert d.handle_frame(good, 0.0) is None                            # repeated
    older = protocol.JointPositions(1, (0.9, 0.9, 0.9), 4, 1).encode()
    assert d.handle_frame(older, 0.0) is None                           # stale
    d.handle_frame(Frame(good.arbitration_id, good.data[:5]), 0.0)      # truncated
    d.handle_frame(protocol.FootForce(9, (0.0, 0.0, 1.0), 0).encode(), 0.0)   # unknown board
    assert d.rejected == {'stale': 2, 'malformed': 1, 'unknown node': 1}
    np.testing.assert_allclose(d.boards['front'].positions, [0.1, 2.0, 1.5], atol=1e-4)


def test_a_board_that_restarts_is_followed_from_its_new_counters():
    d = alive(driver())
    for seq in range(1, 50):
        d.handle_frame(protocol.JointPositions(1, (0.0, 2.0, 1.5), seq, 1).encode(), 0.0)
        d.handle_frame(heartbeat(1, seq, 100 * seq), 0.0)
    d.handle_frame(heartbeat(1, 0, 0, BoardState.DISABLED), 1.0)        # rebooted
    assert d.handle_frame(protocol.JointPositions(1, (0.0, 2.1, 1.5), 0, 0).encode(), 1.0)
    assert d.boards['front'].state is BoardState.DISABLED


def test_emergency_stop_blocks_setpoints_until_reset():
    """As on the boards, only a reset leaves the stop (``/leg_driver/enable`` sends one)."""
    d = alive(driver())
    stop = d.command(Command.EMERGENCY_STOP, 0.0)
    assert protocol.decode(stop).command is Command.EMERGENCY_STOP
    assert d.setpoint('front', [0.0, 2.0, 1.5], 0.1) is None
    d.command(Command.ENABLE, 0.2)
    assert d.emergency_stopped and d.setpoint('front', [0.0, 2.0, 1.5], 0.25) is None
    d.command(Command.RESET, 0.3)                    # a reset that could not be sent
    assert d.emergency_stopped
    d.reset_sent(0.3)
    d.command(Command.ENABLE, 0.3)
    assert d.setpoint('front', [0.0, 2.0, 1.5], 0.35) is not None


def test_a_driver_that_hears_a_board_in_its_emergency_stop_is_stopped_until_reset():
    """A driver restarted during a stop: its boards' heartbeats tell it, it sends nothing."""
    d = driver(heartbeat_timeout_s=0.5)
    d.handle_frame(heartbeat(1, 0, 1000, BoardState.EMERGENCY_STOP), 0.0)
    d.handle_frame(heartbeat(2, 0, 1000, BoardState.EMERGENCY_STOP), 0.0)
    assert d.emergency_stopped
    d.command(Command.ENABLE, 0.05)                  # enable_on_start: the boards ignore it
    assert d.setpoint('front', [0.0, 2.0, 1.5], 0.1) is None
    d.reset_sent(0.2)
    assert not d.emergency_stopped
    # A heartbeat the board sent before it took the reset is not a new stop ...
    d.handle_frame(heartbeat(1, 1, 1100, BoardState.EMERGENCY_STOP), 0.3)
    assert not d.emergency_stopped
    d.handle_frame(heartbeat(1, 2, 1200, BoardState.DISABLED), 0.4)
    # ... but one heard after the heartbeat timeout is: someone stopped the board again.
    d.handle_frame(heartbeat(1, 3, 1800, BoardState.EMERGENCY_STOP), 0.8)
    assert d.emergency_stopped
    d.reset_sent(0.9)
    d.shift_times(-10.0)                             # the clock jumped back: the ages kept
    d.handle_frame(heartbeat(1, 4, 1900, BoardState.EMERGENCY_STOP), -9.0)
    assert not d.emergency_stopped                   # 0.1 s after the reset, as before


def test_invalid_watchdog_and_clamp_settings_are_refused_and_the_old_ones_kept():
    d = driver()
    for args, reason in (((0.0, 0.5, 'hold', 0.05), 'command_timeout_s'),
                         ((0.2, math.nan, 'hold', 0.05), 'heartbeat_timeout_s'),
                         ((0.2, 0.5, 'panic', 0.05), 'timeout_action'),
                         ((0.1, 0.5, 'hold', -0.01), 'clamp_tolerance_rad'),
                         ((0.1, 0.5, 'hold', math.inf), 'clamp_tolerance_rad'),
                         ((0.1, 0.5, 'hold', 0.05, -1), 'setpoint_latch_cycles'),
                         ((0.1, 0.5, 'hold', 0.05, protocol.LATCH_HORIZON),
                          'setpoint_latch_cycles'),
                         ((0.1, 0.5, 'hold', 0.05, 2.5), 'setpoint_latch_cycles')):
        with pytest.raises(ValueError, match=reason):
            d.configure(*args)
    assert (d.command_timeout_s, d.timeout_action, d.clamp_tolerance_rad,
            d.setpoint_latch_cycles) == (0.2, 'hold', 0.05, 0)


def test_tool_sensor_frames_fill_the_tool_wrench():
    d = LegDriver({'lf': (1, JOINT_LIMITS)}, tool_node=7)
    d.handle_frame(protocol.ToolForce(7, (1.0, -2.0, 30.0), 0).encode(), 0.0)
    d.handle_frame(protocol.ToolTorque(7, (0.1, 0.2, -0.3), 0).encode(), 0.0)
    np.testing.assert_allclose(d.tool_wrench, [1.0, -2.0, 30.0, 0.1, 0.2, -0.3], atol=1e-3)
    assert d.new_tool_wrench and not d.rejected


def feedback(d, node, seq, now):
    """One board's feedback of a cycle: positions, velocities, then currents (the last)."""
    for message_class in (protocol.JointPositions, protocol.JointVelocities,
                          protocol.MotorCurrents):
        d.handle_frame(message_class(node, (0.1, 2.0, 1.5), seq, 1).encode(), now)


def test_the_joint_states_go_out_once_per_cycle_when_every_board_has_reported():
    d = alive(driver())
    feedback(d, 1, 0, 0.000)
    assert not d.take_joint_cycle(0.000, 0.01)          # the rear board has never reported
    feedback(d, 2, 0, 0.001)
    assert d.take_joint_cycle(0.001, 0.01)
    assert not d.take_joint_cycle(0.002, 0.01)          # nothing new since
    feedback(d, 2, 1, 0.010)
    assert not d.take_joint_cycle(0.011, 0.01)          # the front board's is still to come
    feedback(d, 1, 1, 0.012)
    assert d.take_joint_cycle(0.012, 0.01)


def test_a_silent_board_delays_the_other_legs_joint_states_by_the_wait_only():
    d = alive(driver())
    feedback(d, 1, 0, 0.0)
    feedback(d, 2, 0, 0.0)
    assert d.take_joint_cycle(0.0, 0.01)
    feedback(d, 1, 1, 0.010)                            # the rear board fell silent
    assert not d.take_joint_cycle(0.015, 0.01)
    assert d.take_joint_cycle(0.020, 0.01)
    assert not d.take_joint_cycle(0.030, 0.01)          # and nothing more until new feedback


def foot_sample(d, node, seq, now, fz):
    """One board's foot sensor sample: force, then moment."""
    d.handle_frame(protocol.FootForce(node, (0.5, -0.5, fz), seq).encode(), now)
    d.handle_frame(protocol.FootMoment(node, (0.1, -0.1, 0.0), seq).encode(), now)


def test_the_foot_forces_go_out_once_per_cycle_with_every_board_that_sent_one():
    d = alive(driver())
    foot_sample(d, 1, 0, 0.000, 10.0)
    assert d.take_force_cycle(0.000, 0.01) == {}        # the rear board's is still to come
    foot_sample(d, 2, 0, 0.001, 14.0)
    cycle = d.take_force_cycle(0.001, 0.01)
    assert sorted(cycle) == ['front', 'rear']
    force, moment = cycle['rear']
    np.testing.assert_allclose(force, [0.5, -0.5, 14.0], atol=0.01)
    np.testing.assert_allclose(moment, [0.1, -0.1, 0.0], atol=0.001)
    assert d.take_force_cycle(0.002, 0.01) == {}        # nothing new since
    foot_sample(d, 1, 1, 0.010, 11.0)                   # the rear sensor fell silent
    assert d.take_force_cycle(0.015, 0.01) == {}
    assert sorted(d.take_force_cycle(0.020, 0.01)) == ['front']


def setpoint_status(frame):
    return protocol.decode(frame).status


@given(latch=st.integers(1, protocol.LATCH_HORIZON - 1), seq=st.integers(0, 255))
def test_a_command_is_latched_to_its_samples_board_cycle_plus_the_latch(latch, seq):
    d = alive(driver(setpoint_latch_cycles=latch))
    feedback(d, 1, seq, 0.0)
    feedback(d, 2, (seq + 7) % 256, 0.0)
    d.note_sample(10_000_000)
    feedback(d, 1, (seq + 1) % 256, 0.01)             # the boards go on before it answers
    q = (0.0, 2.0, 1.5)
    assert protocol.decode(d.setpoint('front', q, 0.02, 10_000_000)).latched_cycle == \
        (seq + latch) % 128
    assert protocol.decode(d.setpoint('rear', q, 0.02, 10_000_000)).latched_cycle == \
        (seq + 7 + latch) % 128


def test_a_command_of_no_known_sample_or_without_a_latch_goes_on_arrival():
    d = alive(driver(setpoint_latch_cycles=3))
    q = (0.0, 2.0, 1.5)
    d.note_sample(1)                                  # before any feedback: no board cycle
    feedback(d, 1, 5, 0.0)
    assert setpoint_status(d.setpoint('front', q, 0.0, 1)) == 0
    for key in range(2, 2 + 64):
        d.note_sample(key)
    assert setpoint_status(d.setpoint('front', q, 0.0, 2)) != 0     # the oldest one kept
    d.note_sample(66)
    assert setpoint_status(d.setpoint('front', q, 0.0, 2)) == 0     # forgotten
    assert setpoint_status(d.setpoint('front', q, 0.0, None)) == 0  # unstamped
    assert setpoint_status(d.setpoint('front', q, 0.0, 999)) == 0   # never a sample
    d.configure(0.2, 0.5, 'hold', 0.05, 0)
    assert setpoint_status(d.setpoint('front', q, 0.0, 66)) == 0


@given(st.lists(st.integers(0, 50), min_size=1, max_size=40))
def test_measurements_get_distinct_increasing_stamps_even_when_the_clock_stalls(advances_ms):
    d = driver()
    now, stamps = 10**9, []
    for advance in advances_ms:
        now += advance * 1_000_000
        stamps.append(d.sample_stamp(now))
        assert now <= stamps[-1] < now + len(stamps) * 1000      # the clock's, or just after
    assert all(later > earlier for earlier, later in zip(stamps, stamps[1:]))


def test_a_clock_jump_back_moves_the_last_stamp_with_it():
    d = driver()
    assert d.sample_stamp(5 * 10**9) == 5 * 10**9
    d.shift_times(-4.0)
    assert d.sample_stamp(10**9) == 10**9 + 1000            # one stalled tick after the jump
    assert d.sample_stamp(2 * 10**9) == 2 * 10**9
