# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Conversions between seconds and ROS time stamps."""

from hexapod_compliance.nodes.messages import ChangeOrRepeat, time_message
from hypothesis import given, strategies as st


def stamp_ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


@given(st.floats(min_value=0.0, max_value=1e6, allow_nan=False))
def test_a_stamp_is_the_time_to_the_nanosecond(seconds):
    stamp = time_message(seconds)
    assert 0 <= stamp.nanosec < 1_000_000_000
    assert abs(stamp_ns(stamp) - seconds * 1e9) <= 1.0 + 1e-6 * seconds


@given(st.floats(min_value=0.0, max_value=1e4, allow_nan=False),
       st.floats(min_value=0.0, max_value=1.0, allow_nan=False))
def test_stamps_never_run_backwards(seconds, later_by):
    assert stamp_ns(time_message(seconds + later_by)) >= stamp_ns(time_message(seconds))


def test_a_time_just_below_a_whole_second_is_not_a_second_early():
    """The simulator's 2000th step of 1 ms sums to 1.9999999999999 s."""
    seconds = sum([0.001] * 2000)
    assert seconds < 2.0
    stamp = time_message(seconds)
    assert (stamp.sec, stamp.nanosec) == (2, 0)


def test_a_state_flag_goes_out_on_change_and_else_every_repeat_period():
    due = ChangeOrRepeat(repeat_s=0.1)
    sent = [t for t, value in [(0.00, True), (0.01, True), (0.05, True), (0.06, False),
                               (0.07, False), (0.15, False), (0.16, False), (0.17, True)]
            if due.due(value, t)]
    assert sent == [0.00, 0.06, 0.16, 0.17]


def test_a_state_flag_is_sent_again_when_the_clock_jumps_back():
    due = ChangeOrRepeat(repeat_s=0.1)
    assert due.due(True, 5.0) and not due.due(True, 5.05)
    assert due.due(True, 1.0)                     # a looping bag took the clock back
