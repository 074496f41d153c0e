# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Conversions between seconds and ROS time stamps."""

from hexapod_compliance.nodes.messages import time_message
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
