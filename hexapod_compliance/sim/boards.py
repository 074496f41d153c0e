# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Simulated LPC2368-style leg boards: they answer on the CAN bus as the real boards do.

A board owns one leg's three joints and its foot force sensor: it gives its servos their target
(:meth:`SimulatedBoard.servo_target`; the simulation steps the servo law,
:class:`~hexapod_compliance.hardware.motor.JointServo`, for every board's joints at once) and
keeps their currents and energy. It obeys the commands of the protocol, follows position setpoints
(on arrival, or at the board cycle a setpoint is latched to), and sends feedback, force and
heartbeat frames at their rates. Disturbances for experiments and fault tests are scheduled on
it: force spikes, sensor dropouts, a stopped heartbeat, a reset.
No I/O here: the simulation hands frames in and takes frames out.
"""

from dataclasses import dataclass, field
import math

from hexapod_compliance.hardware import protocol
from hexapod_compliance.hardware.protocol import BoardState, Command, Fault
import numpy as np

SETPOINT_TIMEOUT_S = 0.5
"""A board that hears no setpoint for this long holds its position and flags the fault."""


@dataclass
class Disturbances:
    """
    Scheduled disturbances of one board (times in s of simulated time).

    Attributes
    ----------
    force_spikes : list of (start, end, value)
        The normal force reading is replaced by ``value`` (N) while ``start <= t < end``; a
        non-finite value is an invalid reading: the board sends the protocol's reserved value
        and raises its SENSOR fault bit.
    force_freezes : list of (start, end)
        The reading stays at what it was at ``start`` (a sensor stuck on one value).
    force_dropouts : list of (start, end)
        No force frames are sent in these intervals.
    heartbeat_stops : list of (start, end)
        No heartbeat in these intervals (the board keeps working otherwise).
    resets : list of float
        The board resets (disabled, counters restart, watchdog-reset fault bit) at these times.
    noise_n : float
        Standard deviation of white noise on each force channel, N.

    """

    force_spikes: list = field(default_factory=list)
    force_freezes: list = field(default_factory=list)
    force_dropouts: list = field(default_factory=list)
    heartbeat_stops: list = field(default_factory=list)
    resets: list = field(default_factory=list)
    noise_n: float = 0.0


FAULT_KINDS = ('spike', 'invalid', 'freeze', 'dropout', 'heartbeat', 'reset')
"""What :func:`parse_fault` injects: see :class:`Disturbances`."""


def parse_fault(text, leg_names, now):
    """
    Parse a fault to inject now, ``leg:kind:duration_s[:value]``; return ``(leg, apply)``.

    ``kind`` is one of :data:`FAULT_KINDS` (``spike`` takes the force ``value`` in N, ``reset``
    ignores the duration); ``apply(disturbances)`` schedules it on a board's
    :class:`Disturbances` from ``now`` on. Raises :class:`ValueError` saying what is wrong.
    """
    parts = text.split(':')
    if len(parts) not in (3, 4) or parts[0] not in leg_names or parts[1] not in FAULT_KINDS:
        raise ValueError(f'fault {text!r} is not leg:kind:duration_s[:value] with a leg of '
                         f'{list(leg_names)} and a kind of {list(FAULT_KINDS)}')
    leg, kind = parts[0], parts[1]
    try:
        duration = float(parts[2])
        value = float(parts[3]) if len(parts) == 4 else None
    except ValueError:
        raise ValueError(f'fault {text!r}: duration and value must be numbers') from None
    if not 0.0 <= duration <= 3600.0:
        raise ValueError(f'fault {text!r}: duration must be 0..3600 s')
    if (kind == 'spike') != (value is not None):
        raise ValueError(f'fault {text!r}: a spike, and only a spike, takes a value (N)')
    end = now + duration
    actions = {
        'spike': lambda d: d.force_spikes.append((now, end, value)),
        'invalid': lambda d: d.force_spikes.append((now, end, math.nan)),
        'freeze': lambda d: d.force_freezes.append((now, end)),
        'dropout': lambda d: d.force_dropouts.append((now, end)),
        'heartbeat': lambda d: d.heartbeat_stops.append((now, end)),
        'reset': lambda d: d.resets.append(now),
    }
    return leg, actions[kind]


class SimulatedBoard:
    """
    One leg board on the bus.

    Parameters
    ----------
    node : int
        CAN node id (1..15).
    limits : ndarray, shape (3, 2)
        Joint limits (rad); setpoints are clamped into them and the fault bit set.
    feedback_rate_hz, force_rate_hz, heartbeat_rate_hz : float
        Rates of the frames the board sends.

    """

    def __init__(self, node, limits, feedback_rate_hz=100.0, force_rate_hz=100.0,
                 heartbeat_rate_hz=10.0, disturbances=None, seed=0):
        self.node = int(node)
        self.limits = np.asarray(limits, dtype=float)
        self.periods = {'feedback': 1.0 / feedback_rate_hz, 'force': 1.0 / force_rate_hz,
                        'heartbeat': 1.0 / heartbeat_rate_hz}
        self.disturbances = Disturbances() if disturbances is None else disturbances
        self.rng = np.random.default_rng(seed)
        self.energy_j = 0.0
        self.currents = [0.0] * 3
        self.rejected_frames = 0
        self._resets_done = 0
        self._frozen = None                    # (interval, reading) of a stuck sensor
        self.sensor_ok = True
        self.power_up(0.0)

    def power_up(self, now):
        """Start as a board does after power-on or reset: disabled, counters at zero."""
        self.state = BoardState.DISABLED
        self.faults = Fault.NONE
        self.target = None
        self.sequence = {}
        self.last_setpoint_seq = None
        self.last_setpoint_time = None
        self.latched = []
        """``[(board cycle, setpoint)]`` waiting for their cycle (SETPOINT's status)."""
        self.boot_time = now
        self.next_due = {name: now for name in self.periods}
        self.next_frame = now
        """The earliest of ``next_due``: before it no frame is due (most physics steps)."""

    def _next_sequence(self, name):
        value = self.sequence.get(name, -1) + 1 & 0xFF
        self.sequence[name] = value
        return value

    def receive(self, message, now, positions):
        """Act on a decoded message addressed to this board (or broadcast)."""
        if isinstance(message, protocol.CommandMessage):
            self._command(message.command, now, positions)
        elif isinstance(message, protocol.JointSetpoint):
            if not protocol.sequence_is_new(self.last_setpoint_seq, message.seq):
                self.rejected_frames += 1
                return
            self.last_setpoint_seq = message.seq
            self.last_setpoint_time = now
            cycle = message.latched_cycle
            if cycle is not None and protocol.cycles_until(cycle, self.cycle()) > 0:
                self.latched.append((cycle, message.values))
            else:
                self._take_setpoint(message.values)

    def cycle(self):
        """Return the board cycle: the counter of its last joint feedback (0 before any)."""
        return self.sequence.get('feedback', 0)

    def _take_setpoint(self, values):
        """Servo to ``values`` (rad, clamped into the limits) if the bridge is on."""
        if self.state in (BoardState.ENABLED, BoardState.HOLDING):
            wanted = np.array(values)
            clamped = np.clip(wanted, self.limits[:, 0], self.limits[:, 1])
            if np.any(clamped != wanted):
                self.faults |= Fault.JOINT_LIMIT
            self.target = clamped
            self.state = BoardState.ENABLED
            self.faults &= ~Fault.SETPOINT_TIMEOUT

    def _take_latched(self):
        """Apply the latched setpoints whose cycle has come, in the order they arrived."""
        board_cycle = self.cycle()
        while self.latched and protocol.cycles_until(self.latched[0][0], board_cycle) == 0:
            self._take_setpoint(self.latched.pop(0)[1])

    def _command(self, command, now, positions):
        self.latched.clear()            # a setpoint sent before a command must not undo it
        if command is Command.EMERGENCY_STOP:
            self.state = BoardState.EMERGENCY_STOP
            self.target = None
        elif command is Command.RESET:
            self.power_up(now)
        elif self.state is BoardState.EMERGENCY_STOP:
            return                                  # only a reset leaves the emergency stop
        elif command is Command.DISABLE:
            self.state = BoardState.DISABLED
            self.target = None
        elif command in (Command.ENABLE, Command.HOLD):
            self.target = np.clip(np.asarray(positions, dtype=float), self.limits[:, 0],
                                  self.limits[:, 1])
            self.state = BoardState.ENABLED if command is Command.ENABLE else BoardState.HOLDING
            self.last_setpoint_time = now
            if command is Command.ENABLE:   # a new stream of setpoints: a restarted driver's
                self.last_setpoint_seq = None        # counter starts from zero

    def servo_target(self, positions, now):
        """
        Apply a due reset and the setpoint timeout; return the servo's target (rad).

        None when the bridge is open (disabled, emergency stop, or no target yet).
        """
        resets = self.disturbances.resets
        due = sorted(resets)[self._resets_done:] if len(resets) > self._resets_done else ()
        if due and now >= due[0]:
            self._resets_done += 1
            self.power_up(now)
            self.faults |= Fault.WATCHDOG_RESET
        if self.state is BoardState.ENABLED and self.last_setpoint_time is not None \
                and now - self.last_setpoint_time > SETPOINT_TIMEOUT_S:
            self.state = BoardState.HOLDING
            self.target = np.asarray(positions, dtype=float).copy()
            self.faults |= Fault.SETPOINT_TIMEOUT
        powered = self.state in (BoardState.ENABLED, BoardState.HOLDING)
        return self.target if powered and self.target is not None else None

    def account(self, currents, power, dt):
        """Keep a servo step's currents (A, three joints); integrate its total power (W)."""
        self.energy_j += dt * power
        self.currents = list(currents)

    def frames_due(self, now, positions, velocities, foot_wrench):
        """Return the frames this board sends at ``now``: feedback, force, heartbeat."""
        if now < self.next_frame:
            return []
        frames = []
        if now >= self.next_due['feedback']:
            self.next_due['feedback'] += self.periods['feedback']
            seq = self._next_sequence('feedback')
            self._take_latched()
            frames += [
                protocol.JointPositions(self.node, tuple(positions), seq, int(self.state)),
                protocol.JointVelocities(self.node, tuple(np.clip(velocities, -32.0, 32.0)),
                                         seq),
                protocol.MotorCurrents(self.node, tuple(self.currents), seq)]
        encoded = [message.encode() for message in frames]
        if now >= self.next_due['force']:
            self.next_due['force'] += self.periods['force']
            if not self._in_any(now, self.disturbances.force_dropouts):
                encoded += self._force_frames(now, foot_wrench)
        if now >= self.next_due['heartbeat']:
            self.next_due['heartbeat'] += self.periods['heartbeat']
            if not self._in_any(now, self.disturbances.heartbeat_stops):
                uptime = int(1000 * (now - self.boot_time))
                encoded.append(protocol.Heartbeat(self.node, self.state, self.faults,
                                                  self._next_sequence('heartbeat'),
                                                  uptime).encode())
                if self.sensor_ok:
                    self.faults &= ~Fault.SENSOR
        self.next_frame = min(self.next_due.values())
        return encoded

    def _reading(self, now, foot_wrench):
        """Return the sensor's reading ``(Fx Fy Fz Mx My)``: true wrench, noise, disturbances."""
        reading = np.array(foot_wrench, dtype=float)
        if self.disturbances.noise_n > 0.0:
            reading[:3] += self.rng.normal(0.0, self.disturbances.noise_n, 3)
        for start, end, value in self.disturbances.force_spikes:
            if start <= now < end:
                reading[2] = value
        frozen = next(((start, end) for start, end in self.disturbances.force_freezes
                       if start <= now < end), None)
        if frozen is None:
            self._frozen = None
        elif self._frozen is None or self._frozen[0] != frozen:
            self._frozen = (frozen, reading)
        return self._frozen[1] if self._frozen else reading

    def _force_frames(self, now, foot_wrench):
        reading = self._reading(now, foot_wrench)
        seq = self._next_sequence('force')
        self.sensor_ok = bool(np.all(np.isfinite(reading)))
        if not self.sensor_ok:
            self.faults |= Fault.SENSOR         # latched until a heartbeat has reported it
            return [protocol.invalid_reading(protocol.FootForce, self.node, seq),
                    protocol.invalid_reading(protocol.FootMoment, self.node, seq)]
        reading = np.clip(reading, -300.0, 300.0)
        return [protocol.FootForce(self.node, tuple(reading[:3]), seq).encode(),
                protocol.FootMoment(self.node, (reading[3], reading[4], 0.0), seq).encode()]

    @staticmethod
    def _in_any(now, intervals):
        return any(start <= now < end for start, end in intervals)


def parse_disturbances(values, leg_names):
    """
    Parse ``sim_hardware``'s disturbance parameters into ``{leg: Disturbances}``.

    ``force_spikes`` entries are ``leg:start:end:value``, ``force_dropouts`` ``leg:start:end``,
    ``heartbeat_stops`` and ``board_resets`` ``leg:time``; ``force_noise_n`` applies to every
    leg; a missing parameter means none. Raises :class:`ValueError` naming a malformed entry.
    """
    result = {}

    def entries(name, fields):
        for text in values.get(name, ()):
            if not text:
                continue
            parts = text.split(':')
            if len(parts) != fields or parts[0] not in leg_names:
                raise ValueError(f'{name}: {text!r} is not leg:' +
                                 ':'.join(['number'] * (fields - 1)) + f' with a leg of '
                                 f'{leg_names}')
            yield parts[0], [float(p) for p in parts[1:]]
    for leg, (start, end, value) in entries('force_spikes', 4):
        result.setdefault(leg, Disturbances()).force_spikes.append((start, end, value))
    for leg, (start, end) in entries('force_dropouts', 3):
        result.setdefault(leg, Disturbances()).force_dropouts.append((start, end))
    for leg, (when,) in entries('heartbeat_stops', 2):
        result.setdefault(leg, Disturbances()).heartbeat_stops.append((when, math.inf))
    for leg, (when,) in entries('board_resets', 2):
        result.setdefault(leg, Disturbances()).resets.append(when)
    if values.get('force_noise_n', 0.0) > 0.0:
        for leg in leg_names:
            result.setdefault(leg, Disturbances()).noise_n = values['force_noise_n']
    return result


TOOL_NODE = 7
"""CAN node of the simulated tool sensor (after the hexapod's six leg boards)."""


class SimulatedToolSensor:
    """
    The tube's six-axis force/torque sensor on the bus: TOOL_FORCE and TOOL_TORQUE frames.

    Sent together with one sequence number at ``rate_hz``, with white noise of ``noise_n`` (N)
    on each force channel and a tenth of it (N m) on each torque, clipped to the sensor's
    range (300 N, 30 N m).
    """

    def __init__(self, node=TOOL_NODE, rate_hz=100.0, noise_n=0.05, seed=0):
        self.node = int(node)
        self.period = 1.0 / rate_hz
        self.noise_n = float(noise_n)
        self.rng = np.random.default_rng(seed)
        self.next_due = 0.0
        self.sequence = 0

    def frames_due(self, now, wrench):
        """Return the frames due at ``now`` for the wrench ``(Fx Fy Fz Mx My Mz)`` (tool frame)."""
        if now < self.next_due:
            return []
        self.next_due += self.period
        reading = np.array(wrench, dtype=float)
        if self.noise_n > 0.0:
            reading += self.rng.normal(0.0, self.noise_n, 6) * np.repeat([1.0, 0.1], 3)
        reading = np.clip(reading, -np.repeat([300.0, 30.0], 3), np.repeat([300.0, 30.0], 3))
        self.sequence = self.sequence + 1 & 0xFF
        return [protocol.ToolForce(self.node, tuple(reading[:3]), self.sequence).encode(),
                protocol.ToolTorque(self.node, tuple(reading[3:]), self.sequence).encode()]
