# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
``leg_driver``: the bridge between ROS topics and the leg boards on the CAN bus.

Publishes ``/joint_states``, ``/feet/force/raw``, ``/tool/wrench`` and ``/diagnostics``;
subscribes ``/joint_command`` (the legs of one message go out in one burst of setpoint
frames); serves ``/leg_driver/enable`` and ``/emergency_stop``. The logic (frames, clamping,
watchdogs) is :class:`~hexapod_compliance.hardware.driver.LegDriver`; this node owns the bus
(a :class:`~hexapod_compliance.hardware.bus_link.BusLink`: reopened with backoff when it is
lost, read by a thread of its own) and the ROS interfaces. With ``publish_on_arrival``
(default) the foot forces and the joint states of every leg go out once per cycle each, when
every board's frames of the cycle have arrived (or a watchdog period after the first, without
a board that fell silent), from the bus thread: the control loop then waits for no timer
between the board and the controller. The command watchdog runs twice: on the node's clock in
the executor, and on wall time in a thread that makes no DDS call
(:meth:`LegDriverNode._wall_watchdog_loop`), whichever acts first.
"""

import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from hexapod_compliance import names
from hexapod_compliance.freshness import is_fresh
from hexapod_compliance.hardware import protocol
from hexapod_compliance.hardware.bus import bus_load, BusSettings, INTERFACES
from hexapod_compliance.hardware.bus_link import BusLink
from hexapod_compliance.hardware.driver import LegDriver, TIMEOUT_ACTIONS
from hexapod_compliance.hardware.motor import MotorParameters
from hexapod_compliance.hardware.protocol import Command
from hexapod_compliance.locomotion.body import geometry_for, joint_names
from hexapod_compliance.nodes import topics
from hexapod_compliance.nodes.messages import (
    diagnostic_status, diagnostics_timer, feet_wrench_message, joint_positions, NewCounts,
    node_seconds, wrench_message)
from hexapod_compliance.nodes.parameters import (
    declare, declare_legs, LEGS_HELP, ParameterLog, ParameterSpec)
from hexapod_compliance.nodes.runner import run
from rclpy.clock import ClockChange, JumpThreshold
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.time import Time
from sensor_msgs.msg import JointState, MultiDOFJointState
from std_msgs.msg import Bool
from std_srvs.srv import SetBool, Trigger

BUS_RECEIVE_TIMEOUT_S = 0.05
"""The bus thread's longest wait for a frame: how soon it sees the node stop."""
WALL_WATCHDOG_SLEEP_S = 0.05
"""The wall watchdog's longest sleep: how soon it sees a shorter timeout or the node stop."""
CLOCK_JUMP_S = 0.5
"""A clock that moves ahead by this much at once (or back at all) has jumped: reported."""
STRUCTURAL = [
    ParameterSpec('robot', 'rig', 'Robot whose legs the boards drive', choices=('rig', 'hexapod'),
                  read_only=True),
    ParameterSpec('can_interface', 'virtual', 'python-can interface: socketcan on the robot, '
                  'socketcand across processes, virtual in one process', choices=INTERFACES,
                  read_only=True),
    ParameterSpec('can_channel', 'hexapod_compliance', 'CAN channel (e.g. can0)',
                  read_only=True),
    ParameterSpec('can_bitrate', 1_000_000, 'CAN bitrate, bit/s', 10_000, 1_000_000,
                  read_only=True),
    ParameterSpec('socketcand_host', '127.0.0.1', 'socketcand server address', read_only=True),
    ParameterSpec('socketcand_port', 29536, 'socketcand server TCP port', 1, 65535,
                  read_only=True),
    ParameterSpec('tool_node', 0, 'CAN node of the tool force sensor (0: none)', 0, 15,
                  read_only=True),
    ParameterSpec('publish_rate_hz', 100.0, 'Rate of the watchdog checks (and of /joint_states '
                  'and the forces without publish_on_arrival), Hz', 1.0, 2000.0,
                  read_only=True),
    ParameterSpec('publish_on_arrival', True, 'Publish a force sample as soon as its frames '
                  "arrive, and the joint states once every board's feedback of the cycle has "
                  '(lowest latency), not on the timer',
                  read_only=True),
    ParameterSpec('enable_on_start', False, 'Enable the boards once their heartbeats arrive',
                  read_only=True),
]
TUNABLE = [
    ParameterSpec('command_timeout_s', 0.2, 'No joint command for this long: hold or disable',
                  0.01, 10.0),
    ParameterSpec('heartbeat_timeout_s', 0.5, 'No heartbeat for this long: board ERROR',
                  0.05, 10.0),
    ParameterSpec('timeout_action', 'hold', 'What the boards do on a command timeout',
                  choices=TIMEOUT_ACTIONS),
    ParameterSpec('bus_timeout_s', 1.0, 'Silence from every board for this long: reopen the bus',
                  0.1, 60.0),
    ParameterSpec('clamp_tolerance_rad', 0.05, 'A joint command up to this far outside the '
                  'joint limits is clamped to them; further, refused', 0.0, 0.5),
    ParameterSpec('setpoint_latch_cycles', 3, "Board cycles from a force sample to the boards' "
                  'taking the setpoint that answers it (latched in the SETPOINT frame; one that '
                  'comes later is taken on arrival); 0: every setpoint on arrival', 0,
                  protocol.LATCH_HORIZON - 1),
]


class LegDriverNode(Node):
    """The ``leg_driver`` node (see module docstring)."""

    NAME = 'leg_driver'
    PARAMETERS = STRUCTURAL + [LEGS_HELP] + TUNABLE
    """What ``--help`` and docs/nodes.md list."""

    def __init__(self, **kwargs):
        super().__init__(self.NAME, **kwargs)
        self.settings = declare(self, STRUCTURAL)
        geometry = geometry_for(self.settings['robot'])
        self.legs = declare_legs(self, geometry)
        self.tunable = declare(self, TUNABLE)
        nodes = {leg: (geometry.leg_names.index(leg) + 1, geometry.leg(leg).kinematics.limits)
                 for leg in self.legs}
        self.driver = LegDriver(nodes, self.tunable['command_timeout_s'],
                                self.tunable['heartbeat_timeout_s'],
                                self.tunable['timeout_action'],
                                tool_node=self.settings['tool_node'] or None,
                                clamp_tolerance_rad=self.tunable['clamp_tolerance_rad'],
                                setpoint_latch_cycles=self.tunable['setpoint_latch_cycles'])
        self.parameter_log = ParameterLog(self, TUNABLE, apply=self._apply)
        self.bus_settings = BusSettings(self.settings['can_interface'],
                                        self.settings['can_channel'],
                                        self.settings['can_bitrate'],
                                        self.settings['socketcand_host'],
                                        self.settings['socketcand_port'])
        self.motor = MotorParameters()
        self.lock = threading.Lock()
        self.link = BusLink(self.bus_settings, self.tunable['bus_timeout_s'], self._on_bus_event)
        self.enabled_once = False
        self.last_command_wall = None             # time.monotonic() of the last joint command
        self.timeouts_reported = 0
        self.joint_names = [name for leg in self.legs for name in joint_names(leg)]
        self.joint_state_publisher = self.create_publisher(JointState, names.JOINT_STATES,
                                                           topics.STATE_QOS)
        self.force_publisher = self.create_publisher(MultiDOFJointState, names.FORCE_RAW,
                                                     topics.SENSOR_QOS)
        self.tool_publisher = self.create_publisher(WrenchStamped, names.TOOL_WRENCH,
                                                    topics.SENSOR_QOS)
        self.reported = {name: NewCounts() for name in (*self.legs, 'bus', 'clock')}
        self.clock_jumps, self.last_clock_jump_s = 0, 0.0
        self.unstamped_samples = 0    # measurements not published for want of a clock
        self.jump_handle = self.get_clock().create_jump_callback(
            JumpThreshold(min_forward=Duration(seconds=CLOCK_JUMP_S),
                          min_backward=Duration(nanoseconds=-1)),
            post_callback=self._on_clock_jump)
        self.diagnostics_publisher = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS,
                                                           topics.STATE_QOS)
        self.create_subscription(JointState, names.JOINT_COMMAND, self._on_command,
                                 topics.COMMAND_QOS)
        self.create_service(SetBool, names.ENABLE_SERVICE, self._on_enable)
        self.create_service(Trigger, names.EMERGENCY_STOP_SERVICE, self._on_emergency_stop)
        self.emergency_publisher = self.create_publisher(Bool, names.EMERGENCY_STOPPED,
                                                         topics.LATCHED_QOS)
        self.emergency_published = None
        self._publish_emergency_state()
        self.period = 1.0 / self.settings['publish_rate_hz']
        self.create_timer(self.period, self._publish)
        diagnostics_timer(self, self._publish_diagnostics)
        self.running = True
        self.bus_thread = threading.Thread(target=self._bus_loop, name='can-rx', daemon=True)
        self.bus_thread.start()
        self.watchdog_thread = threading.Thread(target=self._wall_watchdog_loop,
                                                name='wall-watchdog', daemon=True)
        self.watchdog_thread.start()

    def _apply(self, changes):
        merged = {**self.tunable, **changes}
        with self.lock:
            self.driver.configure(merged['command_timeout_s'], merged['heartbeat_timeout_s'],
                                  merged['timeout_action'], merged['clamp_tolerance_rad'],
                                  merged['setpoint_latch_cycles'])
        self.link.silence_s = merged['bus_timeout_s']
        self.tunable = merged

    def now(self):
        """Return the node's time (s): simulated time under ``use_sim_time``."""
        return node_seconds(self)

    # --- bus ---------------------------------------------------------------------------
    def _on_bus_event(self, kind, detail):
        if kind == 'open':
            self.get_logger().info(f'CAN bus open: {detail}')
        elif kind == 'lost':
            self.get_logger().error(f'CAN bus lost ({detail}); reopening',
                                    throttle_duration_sec=10.0)
        else:
            with self.lock:
                self.driver.rejected['malformed'] += 1

    def _bus_loop(self):
        while self.running:
            frame = self.link.receive(BUS_RECEIVE_TIMEOUT_S)
            if frame is None:
                continue
            with self.lock:
                decoded = self.driver.handle_frame(frame, self.now())
            if decoded is not None and self.settings['publish_on_arrival']:
                self._on_frame(decoded)

    # --- ROS interfaces ------------------------------------------------------------------
    def _on_command(self, message):
        """
        Send the setpoints of every leg of the command whose three joints it names, together.

        Unnamed positions are taken for this driver's joints in order (``<leg>_root, _hip,
        _knee`` of each of ``legs``). A leg's bad command is refused, the others are sent.
        """
        now, frames, commanded = self.now(), [], False
        sample = message.header.stamp.sec * 10**9 + message.header.stamp.nanosec
        for leg, positions in self._commanded_legs(message).items():
            try:
                with self.lock:
                    frame = self.driver.setpoint(leg, positions, now, sample)
            except ValueError as error:
                self.get_logger().warning(f'refused joint command: {error}',
                                          throttle_duration_sec=1.0)
                continue
            commanded = True
            if frame is not None:
                frames.append(frame)
        if commanded:
            self.last_command_wall = time.monotonic()
        if frames:
            self.link.send(frames)

    def _commanded_legs(self, message):
        """Return ``{leg: positions}`` of the legs this driver serves that ``message`` names."""
        if not message.name:
            values = list(message.position)
            if len(values) != 3 * len(self.legs):
                with self.lock:
                    for leg in self.legs:               # a command for all of them, refused
                        self.driver.boards[leg].refused_commands += 1
                self.get_logger().warning(
                    f'refused joint command: {len(values)} unnamed positions for the '
                    f'{3 * len(self.legs)} joints of {self.legs}', throttle_duration_sec=1.0)
                return {}
            return {leg: values[3 * i:3 * i + 3] for i, leg in enumerate(self.legs)}
        named = set(message.name)
        return {leg: joint_positions(message, joint_names(leg)) for leg in self.legs
                if named.intersection(joint_names(leg))}

    def _on_enable(self, request, response):
        now = self.now()
        with self.lock:
            if request.data:
                frames = [self.driver.command(Command.RESET, now),
                          self.driver.command(Command.ENABLE, now)]
            else:
                frames = [self.driver.command(Command.DISABLE, now)]
        response.success = self.link.send(frames)
        if response.success and request.data:
            with self.lock:
                self.driver.reset_sent(now)
            self._publish_emergency_state()
        response.message = ('boards enabled' if request.data else 'boards disabled') \
            if response.success else f'bus not open: {self.link.last_error}'
        return response

    def _on_emergency_stop(self, request, response):
        with self.lock:
            frame = self.driver.command(Command.EMERGENCY_STOP, self.now())
        response.success = self.link.send([frame])
        self._publish_emergency_state()                      # also when the bus is down
        response.message = 'emergency stop sent' if response.success else \
            f'bus not open ({self.link.last_error}): boards stop on their own setpoint timeout'
        return response

    def _publish(self):
        now = self.now()
        with self.lock:
            alive = [b.alive for b in self.driver.boards.values()]
            held = self.driver.watchdog(now)
            acted = self.driver.timeouts != self.timeouts_reported or \
                alive != [b.alive for b in self.driver.boards.values()]
            self.timeouts_reported = self.driver.timeouts
            frames = list(held)
            enabling = self.settings['enable_on_start'] and not self.enabled_once and \
                all(b.alive for b in self.driver.boards.values())
            if enabling:
                self.enabled_once = True
                frames.append(self.driver.command(Command.ENABLE, now))
        if frames and not self.link.send(frames):       # tried again at the next check
            with self.lock:
                if held:
                    self.driver.watchdog_not_sent()
                if enabling:
                    self.enabled_once = False
        if acted:                  # a board lost or the boards held: reported now, not in 0.25 s
            self._publish_diagnostics()
        self._publish_emergency_state()
        # On arrival, the tick only sends a cycle that a silent board left incomplete.
        self._publish_measurements(True, True)

    def _publish_emergency_state(self):
        """
        Publish ``/emergency_stopped`` (latched) when the driver's stop changed.

        Set by ``/emergency_stop`` or by a board heard in its stop (a driver restarted during
        one), cleared by ``/leg_driver/enable``'s reset. Not "false" before every board was
        heard: a restarted driver would say so, then learn the boards' stop.
        """
        stopped = self.driver.emergency_stopped
        heard = all(b.last_heartbeat is not None for b in self.driver.boards.values())
        if stopped != self.emergency_published and (stopped or heard):
            self.emergency_published = stopped
            self.emergency_publisher.publish(Bool(data=stopped))

    def _wall_watchdog_loop(self):
        """
        Run the command watchdog again, on wall time, in a thread that makes no DDS call.

        The node's own (:meth:`_publish`) runs in the executor on the node's clock. A DDS write
        that stalls there holds it up: Fast DDS's shared memory blocks a publisher for a second
        or more after a subscriber is SIGKILLed (docs/faults.md), and the HOLD would come late.
        This one acts when no joint command came for ``command_timeout_s`` of wall time, unless
        the first acted (:meth:`LegDriver.time_out`, once per stop); it is reported at the next
        check. It sleeps until the last command's deadline, at most ``WALL_WATCHDOG_SLEEP_S``:
        a wake-up costs more than the check on a shared machine, so not one per cycle.
        """
        while self.running:
            timeout = self.tunable['command_timeout_s']
            last, now = self.last_command_wall, time.monotonic()
            if last is not None and not is_fresh(last, now, timeout):
                with self.lock:
                    frames = self.driver.time_out(self.now())
                if frames and not self.link.send(frames):       # tried again at the next check
                    with self.lock:
                        self.driver.watchdog_not_sent()
                time.sleep(WALL_WATCHDOG_SLEEP_S)
            else:
                deadline = WALL_WATCHDOG_SLEEP_S if last is None else last + timeout - now
                time.sleep(min(WALL_WATCHDOG_SLEEP_S, max(deadline, 0.0) + 1e-3))

    def _on_frame(self, message):
        """Publish what a frame completes (``publish_on_arrival``): forces, joint states."""
        if isinstance(message, protocol.FootMoment):       # the second frame of a sample
            self._publish_measurements(False, True)
        elif isinstance(message, protocol.MotorCurrents):  # the last of a board's feedback
            self._publish_measurements(True, False)
        elif isinstance(message, protocol.ToolTorque):
            self._publish_measurements(False, True)

    def _publish_measurements(self, joints, forces):
        """Publish the joint states of a complete cycle (LegDriver.take_joint_cycle), forces."""
        now = self.get_clock().now()
        if now.nanoseconds == 0:      # use_sim_time before the first /clock: no time to stamp
            self.unstamped_samples += 1
            return
        state, wrenches, tool = None, {}, None
        seconds = now.nanoseconds * 1e-9
        with self.lock:
            boards = [self.driver.boards[leg] for leg in self.legs]
            if joints and self.driver.take_joint_cycle(seconds, self.period):
                state = JointState()
                state.name = self.joint_names
                torque = self.motor.joint_torque_per_amp
                for board in boards:
                    state.position.extend(float(v) for v in board.positions)
                    state.velocity.extend(float(v) for v in board.velocities)
                    state.effort.extend(float(torque * i) for i in board.currents)
            if forces:
                wrenches = self.driver.take_force_cycle(seconds, self.period)
                if self.driver.new_tool_wrench:
                    tool = self.driver.tool_wrench.copy()
                    self.driver.new_tool_wrench = False
            if state is None and not wrenches and tool is None:
                return
            stamp_ns = self.driver.sample_stamp(now.nanoseconds)
            if wrenches:                # a command stamped with it is latched to its cycle
                self.driver.note_sample(stamp_ns)
        stamp = Time(nanoseconds=stamp_ns).to_msg()
        if state is not None:
            state.header.stamp = stamp
            self.joint_state_publisher.publish(state)
        if wrenches:
            self.force_publisher.publish(feet_wrench_message(stamp, wrenches))
        if tool is not None:
            self.tool_publisher.publish(wrench_message(stamp, 'tool', tool[:3], tool[3:]))

    def _on_clock_jump(self, jump):
        """
        Count a jump of the node's clock (backwards, or ahead by CLOCK_JUMP_S or more).

        Not the first simulated time that arrives (from zero) nor a switch of clock source.
        Back: the watchdogs go on from the new time, every age kept (``LegDriver.shift_times``).
        """
        before = self.get_clock().now().nanoseconds - jump.delta.nanoseconds
        if before == 0 or jump.clock_change != ClockChange.ROS_TIME_NO_CHANGE:
            return
        self.clock_jumps += 1
        self.last_clock_jump_s = jump.delta.nanoseconds * 1e-9
        if self.last_clock_jump_s < 0.0:
            with self.lock:
                self.driver.shift_times(self.last_clock_jump_s)

    def _publish_diagnostics(self):
        now = self.now()
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        with self.lock:
            rate = self.driver.frames_per_second(now)
            for leg in self.legs:
                board = self.driver.boards[leg]
                level, message = self.driver.board_level(board, now)
                new = self.reported[leg].since_last({'refused': board.refused_commands,
                                                     'clamped': board.clamped_setpoints,
                                                     'timeouts': self.driver.timeouts})
                if new and level == 0:
                    level, message = 1, ', '.join(
                        f'{count} {what}' for what, count in (
                            ('joint commands refused (not 3 finite angles, or far outside '
                             'the limits)', new.get('refused')),
                            ('joint commands clamped to the joint limits', new.get('clamped')),
                            (f'command timeouts ({self.driver.timeout_action})',
                             new.get('timeouts'))) if count)
                seen = 'never' if board.last_frame is None else f'{now - board.last_frame:.3f}'
                array.status.append(diagnostic_status(
                    level, f'leg_driver: {leg} board', message, f'node {board.node}', {
                        'state': board.state.name if board.state is not None else 'unknown',
                        'faults': board.faults.names(), 'frames_received': board.frames_received,
                        'frames_sent': board.frames_sent, 'last_seen_s': seen,
                        'clamped_setpoints': board.clamped_setpoints,
                        'refused_commands': board.refused_commands}))
            rejected = dict(self.driver.rejected)
            last_rejection = self.driver.last_rejection
        load = bus_load(rate, self.bus_settings.bitrate)
        level, message = (0, 'bus open') if self.link.is_open else (2, f'bus {self.link.status}')
        new = sum(self.reported['bus'].since_last(rejected).values())
        if new and level == 0:
            level, message = 1, f'bus open; {new} frames rejected (last: {last_rejection})'
        jumps = self.reported['clock'].since_last({'jumps': self.clock_jumps}).get('jumps')
        effect = 'every age kept' if self.last_clock_jump_s < 0.0 else 'inputs aged by it'
        clock_level, clock_message = (1, f'the clock jumped {jumps} times, last '
                                      f'{self.last_clock_jump_s:+.3f} s ({effect})') \
            if jumps else (0, 'ok')
        if self.get_clock().now().nanoseconds == 0:
            clock_level, clock_message = 1, (f'no /clock yet (use_sim_time): '
                                             f'{self.unstamped_samples} measurements held back')
        array.status.append(diagnostic_status(
            clock_level, 'leg_driver: clock', clock_message, 'clock', {
                'jumps': self.clock_jumps, 'last_jump_s': f'{self.last_clock_jump_s:.3f}',
                'unstamped_samples': self.unstamped_samples}))
        array.status.append(diagnostic_status(
            level, 'leg_driver: CAN bus', message, self.bus_settings.channel, {
                'interface': self.bus_settings.interface, 'frames_per_s': rate,
                'bus_load': f'{load:.3f}', 'errors': self.link.errors,
                'reopens': self.link.reopens, 'last_error': self.link.last_error,
                'rejected_frames': sum(rejected.values()),
                **{f'rejected_{k.replace(" ", "_")}': v for k, v in rejected.items()},
                'last_rejection': last_rejection}))
        array.status.append(self.parameter_log.status())
        self.diagnostics_publisher.publish(array)

    def stop_threads(self):
        """Stop the bus and wall-clock watchdog threads."""
        self.running = False
        self.bus_thread.join(timeout=2.0)
        self.watchdog_thread.join(timeout=2.0)

    def destroy_node(self):
        """Stop the bus thread and close the bus."""
        self.stop_threads()
        self.link.close()
        return super().destroy_node()


def main(args=None):
    """Run the ``leg_driver`` node."""
    run(LegDriverNode, args)


if __name__ == '__main__':
    main()
