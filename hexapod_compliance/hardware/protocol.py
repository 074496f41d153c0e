# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
CAN protocol of the LPC2368-style leg boards (docs/can_protocol.md), without any I/O.

Classic CAN, standard 11-bit identifiers: ``id = function << 4 | node``, node 1..15 (0 is
broadcast, for commands only). Little-endian fixed point. Every message type encodes to a
:class:`Frame` and :func:`decode` turns a received frame back into a message or raises
:class:`FrameError` with the reason (wrong length, unknown id, field out of range).
"""

from dataclasses import dataclass
import enum
import math
import struct

POSITION_LSB = 1.0e-4
"""Joint position resolution, rad (int16: +-3.2767 rad)."""
VELOCITY_LSB = 1.0e-3
"""Joint velocity resolution, rad/s (int16: +-32.767 rad/s)."""
CURRENT_LSB = 1.0e-3
"""Motor current resolution, A (int16: +-32.767 A)."""
FORCE_LSB = 1.0e-2
"""Force resolution, N (int16: +-327.67 N)."""
MOMENT_LSB = 1.0e-3
"""Moment resolution, N m (int16: +-32.767 N m)."""
INT16_MAX = 32767
MAX_NODE = 15
BROADCAST = 0
LATCHED = 0x80
"""SETPOINT status bit: apply at the board cycle in bits 0..6 (mod 128), not on arrival."""
CYCLE_MASK = 0x7F
LATCH_HORIZON = 16
"""A latched cycle 1..15 ahead of the board's is waited for; any other is due at once (a
counter that restarted or a setpoint that came late must not hold the leg)."""


class FrameError(ValueError):
    """A frame that cannot be encoded or decoded; the message says why."""


class Function(enum.IntEnum):
    """Function codes (bits 10..4 of the id); a lower id wins arbitration."""

    COMMAND = 0x01
    SETPOINT = 0x02
    FEEDBACK_POSITION = 0x10
    FEEDBACK_VELOCITY = 0x11
    FEEDBACK_CURRENT = 0x12
    FOOT_FORCE = 0x20
    FOOT_MOMENT = 0x21
    TOOL_FORCE = 0x28
    TOOL_TORQUE = 0x29
    HEARTBEAT = 0x70


class Command(enum.IntEnum):
    """Board commands."""

    ENABLE = 1
    DISABLE = 2
    EMERGENCY_STOP = 3
    RESET = 4
    HOLD = 5


class BoardState(enum.IntEnum):
    """Board state reported in the heartbeat."""

    DISABLED = 0
    ENABLED = 1
    HOLDING = 2
    EMERGENCY_STOP = 3
    FAULT = 4


class Fault(enum.IntFlag):
    """Fault bits of the heartbeat."""

    NONE = 0
    OVERCURRENT = 1 << 0
    JOINT_LIMIT = 1 << 1
    SETPOINT_TIMEOUT = 1 << 2
    SENSOR = 1 << 3
    BUS_ERROR = 1 << 4
    UNDERVOLTAGE = 1 << 5
    WATCHDOG_RESET = 1 << 6

    def names(self):
        """Return the set bits' names, ``'SENSOR|JOINT_LIMIT'``, or ``'none'``."""
        return '|'.join(bit.name for bit in Fault if bit and bit in self) or 'none'


@dataclass(frozen=True)
class Frame:
    """A classic CAN frame: 11-bit ``arbitration_id`` and up to 8 data bytes."""

    arbitration_id: int
    data: bytes


def frame_id(function, node):
    """Return ``function << 4 | node`` after checking both fit."""
    if not 0 <= node <= MAX_NODE:
        raise FrameError(f'node id {node} outside 0..{MAX_NODE}')
    return (int(function) << 4) | node


def split_id(arbitration_id):
    """Return ``(Function, node)`` of an id; :class:`FrameError` for an unknown function."""
    if not 0 <= arbitration_id <= 0x7FF:
        raise FrameError(f'id 0x{arbitration_id:X} is not a standard 11-bit id')
    code, node = arbitration_id >> 4, arbitration_id & 0xF
    try:
        return Function(code), node
    except ValueError:
        raise FrameError(f'unknown function 0x{code:02X} in id 0x{arbitration_id:03X}') from None


def _to_counts(value, lsb, name, index):
    """Return ``value`` in counts of ``lsb``; the error names field ``name[index]``."""
    if not math.isfinite(value):
        raise FrameError(f'{name}[{index}] = {value} is not finite')
    counts = round(value / lsb)
    if abs(counts) > INT16_MAX:
        raise FrameError(f'{name}[{index}] = {value} outside +-{INT16_MAX * lsb:g}')
    return counts


def _sequence(seq):
    if not 0 <= seq <= 255:
        raise FrameError(f'sequence counter {seq} outside 0..255')
    return seq


@dataclass(frozen=True)
class CommandMessage:
    """``COMMAND``: enable, disable, emergency stop, reset or hold (node 0: every board)."""

    node: int
    command: Command
    seq: int = 0

    def encode(self):
        """Encode as a 2-byte frame ``[command, seq]``."""
        return Frame(frame_id(Function.COMMAND, self.node),
                     bytes([int(Command(self.command)), _sequence(self.seq)]))


@dataclass(frozen=True)
class TripleMessage:
    """Three joint values of one board (setpoint or feedback), with a sequence counter."""

    node: int
    values: tuple
    seq: int = 0
    status: int = 0

    FUNCTION = None
    LSB = None
    NAME = None

    def encode(self):
        """Encode as ``int16 x3, uint8 seq, uint8 status`` (8 bytes)."""
        if len(self.values) != 3:
            raise FrameError(f'{self.NAME} needs 3 values, got {len(self.values)}')
        if not self.node:
            raise FrameError(f'{self.NAME} needs a board node id, not broadcast')
        counts = [_to_counts(v, self.LSB, self.NAME, i) for i, v in enumerate(self.values)]
        if not 0 <= self.status <= 255:
            raise FrameError(f'status {self.status} outside 0..255')
        return Frame(frame_id(self.FUNCTION, self.node),
                     struct.pack('<3hBB', *counts, _sequence(self.seq), self.status))


def invalid_reading(message_class, node, seq, status=0):
    """
    Return the frame of a sensor that has no valid reading: every field the reserved -32768.

    What a board sends when its sensor fails (it also raises the SENSOR fault bit); receivers
    reject the frame (:func:`decode` raises :class:`FrameError`), so it can never be taken
    for a value.
    """
    return Frame(frame_id(message_class.FUNCTION, node),
                 struct.pack('<3hBB', *[-INT16_MAX - 1] * 3, _sequence(seq), status))


class JointSetpoint(TripleMessage):
    """
    ``SETPOINT``: joint position setpoints (rad) root, hip, knee.

    ``status`` 0: apply on arrival; ``LATCHED | cycle``: apply when the board's feedback
    counter reaches ``cycle`` (mod 128, :func:`cycles_until`).
    """

    FUNCTION, LSB, NAME = Function.SETPOINT, POSITION_LSB, 'setpoint'

    @property
    def latched_cycle(self):
        """Return the board cycle (0..127) to apply at, or None: on arrival."""
        return self.status & CYCLE_MASK if self.status & LATCHED else None


def latch_status(cycle):
    """Return the SETPOINT status that latches it to board cycle ``cycle`` (mod 128)."""
    return LATCHED | (cycle & CYCLE_MASK)


def cycles_until(cycle, board_cycle):
    """
    Return how many board cycles ``cycle`` is ahead of ``board_cycle`` (mod 128).

    0 when it is due: reached, passed, or beyond :data:`LATCH_HORIZON`.
    """
    ahead = (cycle - board_cycle) & CYCLE_MASK
    return ahead if ahead < LATCH_HORIZON else 0


class JointPositions(TripleMessage):
    """``FEEDBACK_POSITION``: measured joint positions (rad); status = board state."""

    FUNCTION, LSB, NAME = Function.FEEDBACK_POSITION, POSITION_LSB, 'position'


class JointVelocities(TripleMessage):
    """``FEEDBACK_VELOCITY``: measured joint velocities (rad/s)."""

    FUNCTION, LSB, NAME = Function.FEEDBACK_VELOCITY, VELOCITY_LSB, 'velocity'


class MotorCurrents(TripleMessage):
    """``FEEDBACK_CURRENT``: motor currents (A)."""

    FUNCTION, LSB, NAME = Function.FEEDBACK_CURRENT, CURRENT_LSB, 'current'


class FootForce(TripleMessage):
    """``FOOT_FORCE``: foot sensor force Fx, Fy, Fz (N, +z: ground pushes up)."""

    FUNCTION, LSB, NAME = Function.FOOT_FORCE, FORCE_LSB, 'foot force'


class FootMoment(TripleMessage):
    """``FOOT_MOMENT``: foot sensor moments Mx, My (N m); the third value is unused (0)."""

    FUNCTION, LSB, NAME = Function.FOOT_MOMENT, MOMENT_LSB, 'foot moment'


class ToolForce(TripleMessage):
    """``TOOL_FORCE``: the tube's six-axis sensor, force Fx, Fy, Fz (N)."""

    FUNCTION, LSB, NAME = Function.TOOL_FORCE, FORCE_LSB, 'tool force'


class ToolTorque(TripleMessage):
    """``TOOL_TORQUE``: the tube's six-axis sensor, torque Mx, My, Mz (N m)."""

    FUNCTION, LSB, NAME = Function.TOOL_TORQUE, MOMENT_LSB, 'tool torque'


@dataclass(frozen=True)
class Heartbeat:
    """``HEARTBEAT``: board state, fault bits, sequence counter and uptime (ms, wraps)."""

    node: int
    state: BoardState
    faults: Fault = Fault.NONE
    seq: int = 0
    uptime_ms: int = 0

    def encode(self):
        """Encode as ``uint8 state, uint16 faults, uint8 seq, uint32 uptime`` (8 bytes)."""
        if not self.node:
            raise FrameError('heartbeat needs a board node id, not broadcast')
        if not 0 <= int(self.faults) <= 0xFFFF:
            raise FrameError(f'fault bits 0x{int(self.faults):X} do not fit 16 bits')
        return Frame(frame_id(Function.HEARTBEAT, self.node),
                     struct.pack('<BHBI', int(BoardState(self.state)), int(self.faults),
                                 _sequence(self.seq), self.uptime_ms & 0xFFFFFFFF))


TRIPLES = {cls.FUNCTION: cls for cls in (JointSetpoint, JointPositions, JointVelocities,
                                         MotorCurrents, FootForce, FootMoment, ToolForce,
                                         ToolTorque)}


def decode(frame):
    """Turn a received frame into its message; raise :class:`FrameError` saying why not."""
    function, node = split_id(frame.arbitration_id)
    data = bytes(frame.data)
    if function is Function.COMMAND:
        _expect_length(data, 2, function)
        try:
            command = Command(data[0])
        except ValueError:
            raise FrameError(f'unknown command code {data[0]}') from None
        return CommandMessage(node, command, data[1])
    if node == BROADCAST:
        raise FrameError(f'{function.name} frame from broadcast node 0')
    if function is Function.HEARTBEAT:
        _expect_length(data, 8, function)
        state, faults, seq, uptime = struct.unpack('<BHBI', data)
        try:
            state = BoardState(state)
        except ValueError:
            raise FrameError(f'unknown board state {state}') from None
        if faults & ~int(Fault(0x7F)):
            raise FrameError(f'undefined fault bits 0x{faults:04X}')
        return Heartbeat(node, state, Fault(faults), seq, uptime)
    cls = TRIPLES[function]
    _expect_length(data, 8, function)
    *counts, seq, status = struct.unpack('<3hBB', data)
    if any(c == -INT16_MAX - 1 for c in counts):
        raise FrameError(f'{cls.NAME} field holds the reserved value -32768')
    if function is Function.SETPOINT and status and not status & LATCHED:
        raise FrameError(f'setpoint status 0x{status:02X} is neither 0 (on arrival) nor latched '
                         f'(0x{LATCHED:02X} | cycle)')
    return cls(node, tuple(c * cls.LSB for c in counts), seq, status)


def _expect_length(data, length, function):
    if len(data) != length:
        raise FrameError(f'{function.name} frame needs {length} data bytes, got {len(data)}')


def sequence_is_new(previous, current, window=128):
    """
    Tell whether ``current`` follows ``previous`` on the 8-bit counter (not repeated/stale).

    A counter that advances by 1..``window - 1`` (mod 256) is new; equal is a repeat, anything
    else is stale (older than the last accepted frame).
    """
    if previous is None:
        return True
    return 0 < (current - previous) % 256 < window
