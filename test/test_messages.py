# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Conversions between seconds and ROS time stamps; the whole-robot messages, both ways."""

from hexapod_compliance.nodes.messages import (
    ChangeOrRepeat, feet_reference_message, feet_wrench_message, impedance_state_message,
    time_message)
from hexapod_compliance.robot_messages import feet_references, feet_wrenches, impedance_rows
from hypothesis import given, strategies as st
import numpy as np
import pytest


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


LEGS = ('lf', 'lm', 'lr', 'rf', 'rm', 'rr')
finite = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False)
vectors = st.lists(finite, min_size=3, max_size=3)


@given(st.dictionaries(st.sampled_from(LEGS), st.tuples(vectors, vectors), min_size=1))
def test_foot_wrenches_read_back_per_leg_as_they_were_built(wrenches):
    message = feet_wrench_message(time_message(1.0), wrenches)
    assert message.joint_names == [f'{leg}_foot' for leg in wrenches]
    read = feet_wrenches(message)
    assert list(read) == list(wrenches)
    for leg, (force, torque) in wrenches.items():
        np.testing.assert_array_equal(read[leg], [*force, *torque])


@given(st.dictionaries(st.sampled_from(LEGS), st.tuples(vectors, vectors), min_size=1))
def test_foot_references_read_back_per_leg_as_they_were_built(references):
    message = feet_reference_message(time_message(1.0), references)
    assert message.header.frame_id == 'base_link'
    for leg, (position, force) in feet_references(message).items():
        np.testing.assert_array_equal(position, references[leg][0])
        np.testing.assert_array_equal(force, references[leg][1])


@given(st.dictionaries(st.sampled_from(LEGS), st.lists(finite, min_size=5, max_size=5),
                       min_size=1))
def test_impedance_rows_read_back_per_leg_as_they_were_built(rows):
    message = impedance_state_message(rows)
    assert message.layout.dim[1].label == 'k_e_hat x_e_hat xi x_r f_error'
    read = impedance_rows(message)
    assert {leg: list(row) for leg, row in read.items()} == rows


def test_whole_robot_messages_whose_names_and_values_do_not_pair_up_are_refused():
    wrenches = feet_wrench_message(time_message(1.0), {'lf': ((0, 0, 1), (0, 0, 0))})
    wrenches.joint_names = ['lf_foot', 'lm_foot']
    with pytest.raises(ValueError, match='2 feet named but 1 wrenches'):
        feet_wrenches(wrenches)
    wrenches.joint_names = ['lf']
    with pytest.raises(ValueError, match="must end in '_foot'"):
        feet_wrenches(wrenches)
    references = feet_reference_message(time_message(1.0), {'lf': ((0, 0, -0.2), (0, 0, 8))})
    references.transforms = []
    with pytest.raises(ValueError, match='0 positions'):
        feet_references(references)
    state = impedance_state_message({'lf': [1.0] * 5, 'rr': [2.0] * 5})
    state.data = state.data[:7]
    with pytest.raises(ValueError, match='does not fit 7 values'):
        impedance_rows(state)
