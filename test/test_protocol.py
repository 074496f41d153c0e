# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""CAN protocol: every frame type round-trips; malformed frames are refused with a reason."""

import math
import struct

from hexapod_compliance.hardware import protocol
from hexapod_compliance.hardware.protocol import (
    BoardState, Command, CommandMessage, Fault, Frame, FrameError, Heartbeat)
from hypothesis import given, strategies as st
import pytest

TRIPLES = list(protocol.TRIPLES.values())
nodes = st.integers(1, protocol.MAX_NODE)
sequence = st.integers(0, 255)


def in_range(cls):
    limit = protocol.INT16_MAX * cls.LSB
    return st.tuples(*[st.floats(-limit, limit, allow_nan=False)] * 3)


def statuses(cls):
    """Draw the status bytes ``cls`` carries: a setpoint's is 0 (on arrival) or latched."""
    if cls is protocol.JointSetpoint:
        return st.one_of(st.just(0), st.integers(protocol.LATCHED, 255))
    return st.integers(0, 255)


@pytest.mark.parametrize('cls', TRIPLES, ids=lambda c: c.__name__)
@given(data=st.data(), node=nodes, seq=sequence)
def test_triple_frames_round_trip_within_one_lsb(cls, data, node, seq):
    values, status = data.draw(in_range(cls)), data.draw(statuses(cls))
    frame = cls(node, values, seq, status).encode()
    assert frame.arbitration_id <= 0x7FF and len(frame.data) == 8
    decoded = protocol.decode(frame)
    assert type(decoded) is cls
    assert (decoded.node, decoded.seq, decoded.status) == (node, seq, status)
    for sent, received in zip(values, decoded.values):
        assert abs(sent - received) <= cls.LSB / 2 + 1e-12


@given(node=st.integers(0, protocol.MAX_NODE), command=st.sampled_from(list(Command)),
       seq=sequence)
def test_command_frames_round_trip(node, command, seq):
    assert protocol.decode(CommandMessage(node, command, seq).encode()) == \
        CommandMessage(node, command, seq)


@given(node=nodes, state=st.sampled_from(list(BoardState)), faults=st.integers(0, 0x7F),
       seq=sequence, uptime=st.integers(0, 2 ** 32 - 1))
def test_heartbeat_round_trips(node, state, faults, seq, uptime):
    message = Heartbeat(node, state, Fault(faults), seq, uptime)
    assert protocol.decode(message.encode()) == message


def test_ids_are_standard_and_commands_win_arbitration():
    ids = {f: protocol.frame_id(f, 6) for f in protocol.Function}
    assert max(ids.values()) <= 0x7FF
    assert ids[protocol.Function.COMMAND] < ids[protocol.Function.SETPOINT] < \
        ids[protocol.Function.FEEDBACK_POSITION] < ids[protocol.Function.HEARTBEAT]


@pytest.mark.parametrize('build, reason', [
    (lambda: protocol.JointSetpoint(1, (0.0, 4.0, 0.0)), 'outside'),
    (lambda: protocol.JointSetpoint(1, (0.0, math.nan, 0.0)), 'not finite'),
    (lambda: protocol.JointSetpoint(1, (0.0, 1.0)), '3 values'),
    (lambda: protocol.JointSetpoint(0, (0.0, 1.0, 1.0)), 'broadcast'),
    (lambda: protocol.FootForce(16, (0.0, 0.0, 1.0)), 'node id'),
    (lambda: protocol.FootForce(2, (0.0, 0.0, 400.0)), 'outside'),
    (lambda: protocol.JointSetpoint(1, (0.0, 1.0, 1.0), seq=256), 'sequence'),
    (lambda: Heartbeat(1, BoardState.ENABLED, Fault(0x1FFFF)), 'fault bits'),
])
def test_encoding_refuses_values_outside_range(build, reason):
    with pytest.raises(FrameError, match=reason):
        build().encode()


SETPOINT = protocol.JointSetpoint(3, (0.1, 2.0, 1.5), 7).encode()


@pytest.mark.parametrize('frame, reason', [
    (Frame(SETPOINT.arbitration_id, SETPOINT.data[:7]), 'needs 8 data bytes'),
    (Frame(SETPOINT.arbitration_id, SETPOINT.data + b'\x00'), 'needs 8 data bytes'),
    (Frame(0x7F3, bytes(8)), 'unknown function'),
    (Frame(0x1FFFF, bytes(8)), 'not a standard 11-bit id'),
    (Frame(protocol.frame_id(protocol.Function.COMMAND, 1), b'\x09\x00'), 'unknown command'),
    (Frame(protocol.frame_id(protocol.Function.HEARTBEAT, 1), struct.pack('<BHBI', 9, 0, 0, 0)),
     'unknown board state'),
    (Frame(protocol.frame_id(protocol.Function.HEARTBEAT, 1),
           struct.pack('<BHBI', 1, 0x8000, 0, 0)), 'undefined fault'),
    (Frame(protocol.frame_id(protocol.Function.FOOT_FORCE, 0), bytes(8)), 'broadcast'),
    (Frame(protocol.frame_id(protocol.Function.FOOT_FORCE, 2), struct.pack('<3hBB', -32768, 0,
                                                                           0, 0, 0)),
     'reserved'),
])
def test_malformed_frames_are_rejected_with_a_reason(frame, reason):
    with pytest.raises(FrameError, match=reason):
        protocol.decode(frame)


@given(st.binary(max_size=8), st.integers(0, 0x7FF))
def test_random_frames_decode_or_fail_cleanly_and_what_decodes_encodes_back(data, identifier):
    frame = Frame(identifier, data)
    try:
        message = protocol.decode(frame)
    except FrameError:
        return
    assert message.encode() == frame          # nothing in a frame is ignored or reinterpreted


@given(st.sampled_from(list(protocol.Function)), st.integers(0, protocol.MAX_NODE),
       st.binary(min_size=0, max_size=8))
def test_any_payload_of_a_known_function_decodes_to_what_encodes_it_or_is_refused(
        function, node, data):
    frame = Frame(protocol.frame_id(function, node), data)
    try:
        message = protocol.decode(frame)
    except FrameError:
        return
    assert message.encode() == frame


def test_sequence_counter_flags_repeats_and_stale_frames():
    assert protocol.sequence_is_new(None, 0)
    assert protocol.sequence_is_new(10, 11)
    assert protocol.sequence_is_new(255, 0)               # wraps
    assert not protocol.sequence_is_new(10, 10)           # repeated
    assert not protocol.sequence_is_new(10, 9)            # older
    assert not protocol.sequence_is_new(10, 200)          # far behind (stale)


def test_the_documented_bus_budget_is_what_the_protocol_gives():
    from pathlib import Path

    from hexapod_compliance.hardware.bus import FRAME_BITS, max_control_rate
    document = (Path(__file__).resolve().parent.parent / 'docs' / 'can_protocol.md').read_text()
    for boards in (2, 6, 3):
        for bits in (135, FRAME_BITS):
            assert f'{max_control_rate(boards, bits_per_frame=bits):.0f} Hz' in document
    assert max_control_rate(2) > 100.0 and max_control_rate(6) > 100.0


@given(status=st.integers(1, protocol.LATCHED - 1))
def test_a_setpoint_neither_on_arrival_nor_latched_is_refused(status):
    frame = protocol.JointSetpoint(1, (0.0, 2.0, 1.5), 3, status).encode()
    with pytest.raises(FrameError, match='neither 0'):
        protocol.decode(frame)


@given(board_cycle=st.integers(0, 255), ahead=st.integers(0, 127))
def test_a_latched_cycle_is_waited_for_only_within_the_horizon(board_cycle, ahead):
    status = protocol.latch_status(board_cycle + ahead)
    message = protocol.decode(protocol.JointSetpoint(1, (0.0, 2.0, 1.5), 0, status).encode())
    assert message.latched_cycle == (board_cycle + ahead) % 128
    waits = protocol.cycles_until(message.latched_cycle, board_cycle)
    assert waits == (ahead if ahead < protocol.LATCH_HORIZON else 0)
    assert protocol.decode(protocol.JointSetpoint(1, (0.0, 2.0, 1.5)).encode()).latched_cycle \
        is None
