# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
The leg driver's logic without ROS or I/O: what the bus says, what to send, and when to stop.

:class:`LegDriver` keeps one :class:`BoardView` per board from the frames it is handed
(rejecting malformed, unknown and stale frames with a counted reason), turns joint commands into
setpoint frames (NaN and commands far outside the joint limits refused, the rest clamped to the
limits, nothing sent to a board that is not alive), and runs the watchdogs: no command for
``command_timeout_s`` -> hold (or disable) the boards; no heartbeat for ``heartbeat_timeout_s``
-> the board is reported ERROR and not commanded until its heartbeat returns. Times are seconds
on any monotonic clock.
"""

from collections import Counter, deque, OrderedDict
from dataclasses import dataclass, field
import math

from hexapod_compliance.freshness import is_fresh
from hexapod_compliance.hardware import protocol
from hexapod_compliance.hardware.protocol import BoardState, Command, Function
import numpy as np

TIMEOUT_ACTIONS = ('hold', 'disable')
SAMPLE_STAMP_STEP_NS = 1000
"""The least step (ns) between two measurements' stamps: none shares another's."""
SAMPLES_KEPT = 64
"""Samples whose board cycles are kept: a command answering an older one goes on arrival."""


@dataclass
class BoardView:
    """What the driver knows of one board."""

    leg: str
    node: int
    limits: np.ndarray
    positions: np.ndarray = field(default_factory=lambda: np.full(3, math.nan))
    velocities: np.ndarray = field(default_factory=lambda: np.zeros(3))
    currents: np.ndarray = field(default_factory=lambda: np.zeros(3))
    foot_force: np.ndarray = field(default_factory=lambda: np.zeros(3))
    foot_moment: np.ndarray = field(default_factory=lambda: np.zeros(2))
    state: BoardState = None
    faults: protocol.Fault = protocol.Fault.NONE
    last_heartbeat: float = None
    last_uptime_ms: int = None
    last_frame: float = None
    alive: bool = False
    frames_received: int = 0
    frames_sent: int = 0
    clamped_setpoints: int = 0
    refused_commands: int = 0
    sequences: dict = field(default_factory=dict)
    setpoint_seq: int = 0
    new_feedback: float = None
    """When (s) this board's feedback (its currents, the last frame) came in since the joint
    states last went out; None: nothing new."""
    new_force: float = None
    """When (s) this board's foot force came in since the forces last went out; None: none."""
    last_command: float = None

    def has_feedback(self):
        """Tell whether joint positions have been received."""
        return bool(np.all(np.isfinite(self.positions)))


class LegDriver:
    """
    Driver logic for the boards of ``legs``.

    Parameters
    ----------
    legs : dict
        ``{leg name: (node id, joint limits (3, 2) rad)}``.
    command_timeout_s : float
        Age of the last joint command after which the boards are held (or disabled).
    heartbeat_timeout_s : float
        Age of the last heartbeat after which a board is reported ERROR and not commanded.
    timeout_action : {'hold', 'disable'}
    clamp_tolerance_rad : float
        How far (rad) a joint command may pass a joint limit and still be clamped to it;
        further, it is refused.

    """

    def __init__(self, legs, command_timeout_s=0.2, heartbeat_timeout_s=0.5,
                 timeout_action='hold', tool_node=None, clamp_tolerance_rad=0.05,
                 setpoint_latch_cycles=0):
        self.boards = {leg: BoardView(leg, node, np.asarray(limits, dtype=float))
                       for leg, (node, limits) in legs.items()}
        self.by_node = {board.node: board for board in self.boards.values()}
        self.tool_node = tool_node
        self.tool_wrench = np.zeros(6)
        self.new_tool_wrench = False
        self.configure(command_timeout_s, heartbeat_timeout_s, timeout_action,
                       clamp_tolerance_rad, setpoint_latch_cycles)
        self.last_sample_ns = None
        """The stamp (ns) of the last measurements sent (:meth:`sample_stamp`)."""
        self.sample_cycles = OrderedDict()
        """``{sample key: {leg: board cycle}}`` of the last :data:`SAMPLES_KEPT` samples."""
        self.rejected = Counter()
        """Rejected frames by reason: 'malformed', 'unknown node', 'stale'."""
        self.last_rejection = ''
        self.command_seq = 0
        self.timed_out = False
        self.timeouts = 0
        self.emergency_stopped = False
        """Sent an emergency stop, or heard a board in one, and no reset since."""
        self.last_reset = None
        self._traffic = deque()

    def configure(self, command_timeout_s, heartbeat_timeout_s, timeout_action,
                  clamp_tolerance_rad, setpoint_latch_cycles=0):
        """Set the watchdog, clamp and latch settings; raise :class:`ValueError` on a bad one."""
        if not (math.isfinite(command_timeout_s) and command_timeout_s > 0.0):
            raise ValueError(f'command_timeout_s must be positive, got {command_timeout_s}')
        if not (math.isfinite(heartbeat_timeout_s) and heartbeat_timeout_s > 0.0):
            raise ValueError(f'heartbeat_timeout_s must be positive, got {heartbeat_timeout_s}')
        if timeout_action not in TIMEOUT_ACTIONS:
            raise ValueError(f'timeout_action must be one of {TIMEOUT_ACTIONS}')
        if not (math.isfinite(clamp_tolerance_rad) and clamp_tolerance_rad >= 0.0):
            raise ValueError(f'clamp_tolerance_rad must be >= 0, got {clamp_tolerance_rad}')
        if not (isinstance(setpoint_latch_cycles, int) and
                0 <= setpoint_latch_cycles < protocol.LATCH_HORIZON):
            raise ValueError(f'setpoint_latch_cycles must be an integer 0..'
                             f'{protocol.LATCH_HORIZON - 1}, got {setpoint_latch_cycles}')
        self.setpoint_latch_cycles = setpoint_latch_cycles
        self.clamp_tolerance_rad = float(clamp_tolerance_rad)
        self.command_timeout_s = float(command_timeout_s)
        self.heartbeat_timeout_s = float(heartbeat_timeout_s)
        self.timeout_action = timeout_action

    def shift_times(self, delta_s):
        """
        Move every time kept by ``delta_s`` (s): the clock jumped back by it.

        The watchdogs and the traffic count go on from the new time with every age kept: a
        command or heartbeat that was fresh stays fresh, one that had stopped stays stopped.
        """
        for board in self.boards.values():
            for name in ('last_heartbeat', 'last_frame', 'last_command'):
                if getattr(board, name) is not None:
                    setattr(board, name, getattr(board, name) + delta_s)
        if self.last_reset is not None:
            self.last_reset += delta_s
        self._traffic = deque(seen + delta_s for seen in self._traffic)
        if self.last_sample_ns is not None:
            self.last_sample_ns += round(delta_s * 1e9)

    def sample_stamp(self, now_ns):
        """
        Return the stamp (ns) of measurements that go out at ``now_ns``: ``max(now, last + 1 us)``.

        Under ``use_sim_time`` the clock moves only with ``/clock``, and a stalled one gave two
        cycles one stamp; a microsecond apart they stay distinct and in order (the latch looks a
        command's sample up by its stamp, :meth:`setpoint`).
        """
        if self.last_sample_ns is not None:
            now_ns = max(now_ns, self.last_sample_ns + SAMPLE_STAMP_STEP_NS)
        self.last_sample_ns = now_ns
        return now_ns

    def _count_traffic(self, now):
        if self._traffic and self._traffic[-1] > now:
            self._traffic.clear()                    # the clock jumped back
        self._traffic.append(now)
        self.frames_per_second(now)

    def frames_per_second(self, now):
        """Return the frames seen and sent on the bus during the last second."""
        while self._traffic and not is_fresh(self._traffic[0], now, 1.0):
            self._traffic.popleft()
        return len(self._traffic)

    def _reject(self, reason, detail):
        self.rejected[reason] += 1
        self.last_rejection = detail

    def handle_frame(self, frame, now):
        """Update the boards' views from one received frame; return the message or None."""
        self._count_traffic(now)
        try:
            message = protocol.decode(frame)
        except protocol.FrameError as error:
            self._reject('malformed', str(error))
            return None
        function, node = protocol.split_id(frame.arbitration_id)
        if node == self.tool_node and function in (Function.TOOL_FORCE, Function.TOOL_TORQUE):
            offset = 0 if function is Function.TOOL_FORCE else 3
            self.tool_wrench[offset:offset + 3] = message.values
            self.new_tool_wrench = True
            return message
        board = self.by_node.get(node)
        if board is None or function in (Function.COMMAND, Function.SETPOINT):
            if board is None:
                self._reject('unknown node',
                             f'frame 0x{frame.arbitration_id:03X} from node {node}')
            return None
        if function is Function.HEARTBEAT and board.last_uptime_ms is not None and \
                message.uptime_ms < board.last_uptime_ms:
            board.sequences = {}                     # the board restarted: counters from zero
        previous = board.sequences.get(function)
        if not protocol.sequence_is_new(previous, message.seq):
            self._reject('stale', f'{function.name} seq {message.seq} after {previous}')
            return None
        board.sequences[function] = message.seq
        board.frames_received += 1
        board.last_frame = now
        if function is Function.HEARTBEAT:
            board.last_uptime_ms = message.uptime_ms
            board.state, board.faults = message.state, message.faults
            board.last_heartbeat = now
            board.alive = True
            self._adopt_emergency_stop(board, now)
        elif function is Function.FEEDBACK_POSITION:
            board.positions = np.array(message.values)
        elif function is Function.FEEDBACK_VELOCITY:
            board.velocities = np.array(message.values)
        elif function is Function.FEEDBACK_CURRENT:
            board.currents = np.array(message.values)
            if board.new_feedback is None:
                board.new_feedback = now
        elif function is Function.FOOT_FORCE:
            board.foot_force = np.array(message.values)
            if board.new_force is None:
                board.new_force = now
        elif function is Function.FOOT_MOMENT:
            board.foot_moment = np.array(message.values[:2])
        return message

    def take_joint_cycle(self, now, wait_s):
        """
        Return True once per cycle of joint feedback: the joint states go out now.

        One message per cycle for the whole robot, not one per board: a cycle is complete
        when every board has sent new feedback (its currents, the last frame), or ``wait_s``
        after the first new feedback of the cycle (a silent board must not stop the other
        legs' joint states). Nothing before every board has sent feedback once.
        """
        if not all(b.has_feedback() for b in self.boards.values()):
            return False
        return bool(self._take_cycle('new_feedback', now, wait_s))

    def take_force_cycle(self, now, wait_s):
        """
        Return ``{leg: (force, moment)}`` once per cycle of foot forces, else ``{}``.

        Complete, as the joint states' (:meth:`take_joint_cycle`), when every board has sent a
        new foot force, or ``wait_s`` after the first; it holds the boards that did. The
        moment is ``(Mx, My, 0)``: the sensor measures no moment about the normal.
        """
        return {board.leg: (board.foot_force.copy(), np.r_[board.foot_moment, 0.0])
                for board in self._take_cycle('new_force', now, wait_s)}

    def _take_cycle(self, arrival, now, wait_s):
        """
        Return (and clear) the boards whose ``arrival`` is set, once their cycle is complete.

        Complete as in :meth:`take_joint_cycle`; ``[]`` before.
        """
        boards = list(self.boards.values())
        pending = [b for b in boards if getattr(b, arrival) is not None]
        if not pending or (len(pending) < len(boards) and
                           now - min(getattr(b, arrival) for b in pending) < wait_s):
            return []
        for board in pending:
            setattr(board, arrival, None)
        return pending

    def _adopt_emergency_stop(self, board, now):
        """
        Be emergency-stopped when a board says it is: only a reset leaves a board's stop.

        A driver restarted during a stop, or one that missed the stop (another sender on the
        bus), learns it so. A heartbeat sent before the board took this driver's last reset
        (within ``heartbeat_timeout_s`` of it) is not taken for a new stop.
        """
        if board.state is BoardState.EMERGENCY_STOP and \
                (self.last_reset is None or not is_fresh(self.last_reset, now,
                                                         self.heartbeat_timeout_s)):
            self.emergency_stopped = True

    def note_sample(self, key):
        """
        Keep each board's cycle (its last joint feedback counter) at sample ``key``.

        ``key`` names the measurement that went out (its stamp, in ns): a command that answers
        it is latched to that cycle plus ``setpoint_latch_cycles`` (:meth:`setpoint`).
        """
        self.sample_cycles[key] = {leg: board.sequences.get(Function.FEEDBACK_POSITION)
                                   for leg, board in self.boards.items()}
        if len(self.sample_cycles) > SAMPLES_KEPT:
            self.sample_cycles.popitem(last=False)

    def _latch(self, leg, sample):
        """Return the SETPOINT status for a command that answers ``sample`` (0: on arrival)."""
        cycle = self.sample_cycles.get(sample, {}).get(leg) if self.setpoint_latch_cycles \
            else None
        if cycle is None:
            return 0
        return protocol.latch_status(cycle + self.setpoint_latch_cycles)

    def setpoint(self, leg, positions, now, sample=None):
        """
        Return the setpoint frame for ``leg``'s joint ``positions`` (rad), or None.

        ``sample``: the key of the measurement the command answers (:meth:`note_sample`); with
        ``setpoint_latch_cycles`` the board applies it that many of its cycles after that
        sample's, so that the delay from sample to setpoint is the same every cycle (on
        arrival if it comes later, or the sample is not known).

        Raises :class:`ValueError` for a non-finite command, or one further than
        ``clamp_tolerance_rad`` outside the joint limits (nothing is sent, counted: such a
        command is not the controller's, whose inverse kinematics stays inside them, and
        clamped it would throw the leg to its limit). A setpoint within the tolerance is
        clamped to the limits (counted). None when the board is not alive, or the driver is
        emergency-stopped.
        """
        board = self.boards[leg]
        q = np.asarray(positions, dtype=float)
        if q.shape != (3,) or not np.all(np.isfinite(q)):
            board.refused_commands += 1
            raise ValueError(f'{leg}: joint command must be 3 finite angles, got {q.tolist()}')
        outside = float(np.max(np.maximum(board.limits[:, 0] - q, q - board.limits[:, 1])))
        if outside > self.clamp_tolerance_rad:
            board.refused_commands += 1
            raise ValueError(f'{leg}: joint command {np.round(q, 4).tolist()} is {outside:.4f} '
                             f'rad outside the joint limits (clamp_tolerance_rad '
                             f'{self.clamp_tolerance_rad:g})')
        board.last_command = now
        self.timed_out = False
        if not board.alive or self.emergency_stopped:
            return None
        clamped = np.clip(q, board.limits[:, 0], board.limits[:, 1])
        if np.any(clamped != q):
            board.clamped_setpoints += 1
        # Round to the frame's resolution without leaving the limits.
        lsb = protocol.POSITION_LSB
        counts = np.clip(np.round(clamped / lsb), np.ceil(board.limits[:, 0] / lsb),
                         np.floor(board.limits[:, 1] / lsb))
        clamped = counts * lsb
        board.setpoint_seq = (board.setpoint_seq + 1) & 0xFF
        board.frames_sent += 1
        self._count_traffic(now)
        return protocol.JointSetpoint(board.node, tuple(clamped), board.setpoint_seq,
                                      self._latch(leg, sample)).encode()

    def command(self, command, now, leg=None):
        """Return the frame of a board command to ``leg`` (None: every board, broadcast)."""
        if command is Command.EMERGENCY_STOP:
            self.emergency_stopped = True           # also when it cannot be sent
        self.command_seq = (self.command_seq + 1) & 0xFF
        self._count_traffic(now)
        node = protocol.BROADCAST if leg is None else self.boards[leg].node
        return protocol.CommandMessage(node, command, self.command_seq).encode()

    def reset_sent(self, now):
        """
        Leave the emergency stop: a reset went out to the boards (only a reset leaves theirs).

        Not on building the frame: a reset that could not be sent (no bus) leaves every board
        stopped, and the driver with them.
        """
        self.emergency_stopped = False
        self.last_reset = now

    def watchdog(self, now):
        """Check heartbeats and command age; return the frames to send (hold or disable)."""
        for board in self.boards.values():
            if board.alive and not is_fresh(board.last_heartbeat, now, self.heartbeat_timeout_s):
                board.alive = False
        commanded = [b.last_command for b in self.boards.values() if b.last_command is not None]
        if commanded and not is_fresh(max(commanded), now, self.command_timeout_s):
            return self.time_out(now)
        return []

    def time_out(self, now):
        """
        Return the frame of the timeout action (hold or disable), once per stop of the commands.

        Nothing before the first command, after an emergency stop, or when the stop was acted on
        already (``timed_out``, until the next setpoint). Called by :meth:`watchdog`, and by a
        node's second watchdog on another clock (``leg_driver``'s on wall time).
        """
        if self.timed_out or self.emergency_stopped or \
                all(b.last_command is None for b in self.boards.values()):
            return []
        self.timed_out = True
        self.timeouts += 1
        action = Command.HOLD if self.timeout_action == 'hold' else Command.DISABLE
        return [self.command(action, now)]

    def watchdog_not_sent(self):
        """
        Take back the last :meth:`watchdog` action: its frames could not be sent (no bus).

        The hold or disable is undone, so the next check acts again and the status does not
        claim a hold the boards never had (they hold on their own setpoint timeout meanwhile).
        """
        if self.timed_out:
            self.timed_out = False
            self.timeouts -= 1

    def board_level(self, board, now):
        """Return ``(level, message)`` for the diagnostics: 0 OK, 1 WARN, 2 ERROR."""
        if not board.alive:
            age = 'never' if board.last_heartbeat is None else \
                f'{now - board.last_heartbeat:.2f} s ago'
            return 2, f'no heartbeat (last {age})'
        if board.state in (BoardState.FAULT, BoardState.EMERGENCY_STOP):
            return 2, f'board {board.state.name}, faults {board.faults.names()}'
        if self.timed_out:
            return 1, f'no joint command for {self.command_timeout_s} s: {self.timeout_action}'
        if board.faults:
            return 1, f'faults {board.faults.names()}'
        return 0, f'{board.state.name}'
