# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
``sim_hardware``: the PyBullet stand-in for the robot, answering on the CAN bus like its boards.

THIS IS A SIMULATOR: never run it on a bus with real boards. It steps
:class:`~hexapod_compliance.sim.simulation.HardwareSimulation` in its own thread at
``real_time_factor`` (0: as fast as possible), publishes ``/clock`` and ``/body/odom``, and with
``can_interface: socketcand`` serves its bus on 127.0.0.1 so ``leg_driver`` can run in another
process. Faults are scheduled at start (``force_spikes``, ``force_dropouts``,
``heartbeat_stops``, ``board_resets``) or injected while it runs through the parameter
``fault``: ``ros2 param set /sim_hardware fault front:freeze:1.0`` (kinds: an invalid reading,
a spike, a frozen or silent sensor, a stopped heartbeat, a reset; ``bus:outage:1.0``: the
socketcand server goes away and comes back); ``clock_offset_s`` makes
the published clock jump (what a looping bag does to ``use_sim_time`` nodes). Its status
``sim_hardware: simulation`` on ``/diagnostics`` gives the real-time factor and the last fault
injected with its time on ``/clock`` (reported at once, so a fault's effects can be timed from
when it went in, not from when it was asked for). When the machine cannot keep the pace (the
factor below 0.95 of ``real_time_factor`` over 5 s of wall time: :mod:`~hexapod_compliance.sim.
pace`) that status is WARN with the factor, and the node logs it.
"""

import math
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from hexapod_compliance import names
from hexapod_compliance.hardware.bus import InProcessBus
from hexapod_compliance.locomotion.body import geometry_for
from hexapod_compliance.nodes import topics
from hexapod_compliance.nodes.messages import diagnostic_status, diagnostics_timer, time_message
from hexapod_compliance.nodes.parameters import declare, handle_parameters, ParameterSpec
from hexapod_compliance.nodes.runner import run
from hexapod_compliance.sim.boards import FAULT_KINDS, parse_disturbances, parse_fault
from hexapod_compliance.sim.pace import PaceWatch
from hexapod_compliance.sim.simulation import HardwareSimulation
from hexapod_compliance.sim.socketcand_server import SocketcandServer
from hexapod_compliance.sim.terrain import parse_obstacles, parse_terrain
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

BUS_OUTAGE = 'bus:outage:'
FACTOR_WINDOW_S = 0.1
"""The shortest wall time (s) the real-time factor is measured over."""

STRUCTURAL = [
    ParameterSpec('robot', 'rig', 'Robot to simulate', choices=('rig', 'hexapod'),
                  read_only=True),
    ParameterSpec('terrain', 'hard', 'Soil patches along x, e.g. sand or sand:0,hard:0.6',
                  read_only=True),
    ParameterSpec('obstacles', '', 'Hard blocks across the path, x_start:x_end:height (m), '
                  'comma-separated', read_only=True),
    ParameterSpec('physics_rate_hz', 1000.0, 'PyBullet step rate, Hz', 200.0, 10000.0,
                  read_only=True),
    ParameterSpec('feedback_rate_hz', 100.0, "Rate of the boards' joint feedback, Hz",
                  1.0, 1000.0, read_only=True),
    ParameterSpec('force_rate_hz', 100.0, 'Rate of the foot force sensor frames, Hz',
                  1.0, 1000.0, read_only=True),
    ParameterSpec('heartbeat_rate_hz', 10.0, "Rate of the boards' heartbeats, Hz", 0.5, 100.0,
                  read_only=True),
    ParameterSpec('force_noise_n', 0.0, 'White noise on each force channel, N', 0.0, 50.0,
                  read_only=True),
    ParameterSpec('force_spikes', [''], 'Force spikes, each leg:start_s:end_s:value_N',
                  read_only=True),
    ParameterSpec('force_dropouts', [''], 'Force sensor dropouts, each leg:start_s:end_s',
                  read_only=True),
    ParameterSpec('heartbeat_stops', [''], 'Boards whose heartbeat stops, each leg:time_s',
                  read_only=True),
    ParameterSpec('board_resets', [''], 'Boards that reset, each leg:time_s', read_only=True),
    ParameterSpec('can_interface', 'virtual', 'virtual (one process) or socketcand (a server '
                  'on 127.0.0.1)', choices=('virtual', 'socketcand'), read_only=True),
    ParameterSpec('can_channel', 'hexapod_compliance', 'Virtual bus channel', read_only=True),
    ParameterSpec('socketcand_port', 29536, 'TCP port of the socketcand server', 1, 65535,
                  read_only=True),
    ParameterSpec('stand_height_m', 0.0, "Height of the body's origin on its stand, m (0: the "
                  'nominal stance)', 0.0, 0.5, read_only=True),
    ParameterSpec('funnel', False, 'Hexapod: the tube on the body and the funnel-shaped hole '
                  'ahead of it', read_only=True),
    ParameterSpec('funnel_offset_m', [0.02, 0.0, 0.0], "Funnel mouth from the tube's tip at "
                  'the start: x the gap, y and z the hole axis off the tube axis, m',
                  read_only=True),
    ParameterSpec('gui', False, 'Open the PyBullet window', read_only=True),
    ParameterSpec('clock_rate_hz', 100.0, 'Rate of /clock, Hz of simulated time: at least the '
                  "rate of the graph's fastest use_sim_time timer (control: 100 Hz); every "
                  'use_sim_time node wakes for each tick', 10.0, 10000.0, read_only=True),
    ParameterSpec('odom_rate_hz', 100.0, 'Rate of /body/odom, Hz of simulated time', 1.0,
                  1000.0, read_only=True),
]
TUNABLE = [
    ParameterSpec('real_time_factor', 1.0, 'Simulated seconds per wall second (0: as fast as '
                  'possible)', 0.0, 1000.0),
    ParameterSpec('fault', '', 'Inject a fault now, leg:kind:duration_s[:value]; kinds: ' +
                  ', '.join(FAULT_KINDS) + ' (spike takes the force in N); or '
                  'bus:outage:SECONDS (the socketcand server goes away)'),
    ParameterSpec('clock_offset_s', 0.0, 'Added to the simulated time on /clock and the odometry '
                  'stamps: changing it makes the clock jump, s', -1e6, 1e6),
]


class SimHardwareNode(Node):
    """The ``sim_hardware`` node (see module docstring)."""

    NAME = 'sim_hardware'
    PARAMETERS = STRUCTURAL + TUNABLE
    """What ``--help`` and docs/nodes.md list."""

    def __init__(self, **kwargs):
        super().__init__(self.NAME, **kwargs)
        self.get_logger().warning(
            'THIS IS A SIMULATOR answering as the leg boards on the CAN bus: never run it on a '
            'bus with the real robot.')
        self.settings = declare(self, STRUCTURAL)
        self.tunable = declare(self, TUNABLE)
        handle_parameters(self, TUNABLE, self._check, self._apply)
        parse_terrain(self.settings['terrain'])
        parse_obstacles(self.settings['obstacles'])
        channel = self.settings['can_channel']
        self.server = None
        if self.settings['can_interface'] == 'socketcand':
            self.server = SocketcandServer(channel, self.settings['socketcand_port'])
            self.get_logger().info(f'socketcand server on 127.0.0.1:{self.server.port}')
        self.bus = InProcessBus(channel=channel)
        s = self.settings
        legs = geometry_for(s['robot']).leg_names
        self.simulation = HardwareSimulation(
            s['robot'], s['terrain'], self.bus, s['physics_rate_hz'],
            board_options={'feedback_rate_hz': s['feedback_rate_hz'],
                           'force_rate_hz': s['force_rate_hz'],
                           'heartbeat_rate_hz': s['heartbeat_rate_hz']},
            disturbances=parse_disturbances(s, legs), gui=s['gui'], obstacles=s['obstacles'],
            funnel_offset=s['funnel_offset_m'] if s['funnel'] else None,
            body_height=s['stand_height_m'] or None)
        self.clock_publisher = self.create_publisher(Clock, names.CLOCK, topics.CLOCK_QOS)
        self.odom_publisher = self.create_publisher(Odometry, names.BODY_ODOM, topics.STATE_QOS)
        self.diagnostics_publisher = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS,
                                                           topics.STATE_QOS)
        self.faults_injected, self.last_fault, self.last_fault_at = 0, '', math.nan
        self.last_measure = (time.monotonic(), self.simulation.time)
        self.measured_factor = None
        self.pace = PaceWatch()
        self.was_lagging = False
        diagnostics_timer(self, self._publish_diagnostics)
        self.running = True
        self.thread = threading.Thread(target=self._run, name='physics', daemon=True)
        self.thread.start()

    def _check(self, changes):
        """Raise ValueError when ``fault`` names no fault this simulation can inject."""
        fault = changes.get('fault')
        if fault and fault.startswith(BUS_OUTAGE):
            self._bus_outage_s(fault)
        elif fault:
            parse_fault(fault, geometry_for(self.settings['robot']).leg_names, 0.0)

    def _apply(self, changes):
        """Take tunable changes; a ``fault`` is injected at once."""
        fault = changes.get('fault')
        if fault and fault.startswith(BUS_OUTAGE):
            seconds = self._bus_outage_s(fault)
            self.server.interrupt(seconds)
            self.get_logger().warning(f'bus outage injected for {seconds:g} s')
        elif fault:
            legs = geometry_for(self.settings['robot']).leg_names
            now = self.simulation.time
            leg, schedule = parse_fault(fault, legs, now)
            schedule(self.simulation.boards[leg].disturbances)
            self.get_logger().warning(f'fault injected at {now:.3f} s: {fault}')
        self.tunable.update(changes)
        if fault:
            self.faults_injected += 1
            self.last_fault, self.last_fault_at = fault, self._clock_seconds()
            self._publish_diagnostics()

    def _clock_seconds(self):
        """Return the time on /clock now: the simulated time plus ``clock_offset_s``."""
        return self.simulation.time + self.tunable['clock_offset_s']

    def real_time_factor(self):
        """
        Return simulated over wall seconds since the last measure, over FACTOR_WINDOW_S at least.

        A report sooner after the last (a fault's, at once) repeats the last measure: over a
        millisecond the physics may not have stepped at all, and read 0 x real time.
        """
        wall, simulated = time.monotonic(), self.simulation.time
        elapsed = wall - self.last_measure[0]
        if self.measured_factor is not None and elapsed < FACTOR_WINDOW_S:
            return self.measured_factor
        factor = (simulated - self.last_measure[1]) / max(1e-9, elapsed)
        if elapsed >= FACTOR_WINDOW_S:
            self.last_measure, self.measured_factor = (wall, simulated), factor
        return factor

    def _publish_diagnostics(self):
        """Report the real-time factor (WARN when the pace lags: :class:`PaceWatch`), faults."""
        simulated, factor = self.simulation.time, self.real_time_factor()
        windowed = self.pace.update(time.monotonic(), simulated, self.tunable['real_time_factor'])
        lagging = self.pace.lagging()
        message = (f'{windowed:.2f} x real time over the last {self.pace.window_s:g} s, target '
                   f'{self.pace.target:g}: the machine cannot keep up') if lagging else \
            f'{factor:.2f} x real time'
        if lagging != self.was_lagging:
            self.was_lagging = lagging
            if lagging:
                self.get_logger().warning(message)
            else:
                self.get_logger().info(message)
        array = DiagnosticArray()
        array.header.stamp = time_message(self._clock_seconds())
        array.status.append(diagnostic_status(
            1 if lagging else 0, f'{self.NAME}: simulation', message, 'simulator', {
                'simulated_time_s': f'{simulated:.3f}', 'real_time_factor': f'{factor:.3f}',
                'windowed_real_time_factor': f'{windowed:.3f}',
                'window_s': f'{self.pace.window_s:g}',
                'faults_injected': self.faults_injected, 'last_fault': self.last_fault,
                'last_fault_at_s': f'{self.last_fault_at:.3f}'}))
        self.diagnostics_publisher.publish(array)

    def _bus_outage_s(self, fault):
        """
        Return the seconds of ``bus:outage:SECONDS`` (ValueError if this node cannot do it).

        The socketcand server goes away for that long, then returns.
        """
        try:
            seconds = float(fault[len(BUS_OUTAGE):])
        except ValueError:
            raise ValueError(f'fault {fault!r} is not {BUS_OUTAGE}SECONDS') from None
        if self.server is None or not 0.0 < seconds <= 600.0:
            raise ValueError(f'{fault!r}: a bus outage needs can_interface socketcand and '
                             '0 < SECONDS <= 600')
        return seconds

    def _run(self):
        sim = self.simulation
        clock_every = max(1, round(1.0 / (self.settings['clock_rate_hz'] * sim.dt)))
        odom_every = max(1, round(1.0 / (self.settings['odom_rate_hz'] * sim.dt)))
        step = 0
        wall_start, sim_start = time.monotonic(), sim.time
        paced_at = self.tunable['real_time_factor']
        while self.running:
            sim.step()
            step += 1
            if step % clock_every == 0:
                self._publish_clock()
            if step % odom_every == 0:
                self._publish_odom()
            factor = self.tunable['real_time_factor']
            if factor != paced_at:               # a new pace is kept from now on
                wall_start, sim_start, paced_at = time.monotonic(), sim.time, factor
            if factor > 0.0:
                ahead = (sim.time - sim_start) / factor - (time.monotonic() - wall_start)
                if ahead > 0.002:
                    time.sleep(ahead)
                elif ahead < -0.5:               # fell behind: do not try to catch up
                    wall_start, sim_start = time.monotonic(), sim.time
            else:
                wall_start, sim_start = time.monotonic(), sim.time

    def _publish_clock(self):
        self.clock_publisher.publish(Clock(clock=time_message(self._clock_seconds())))

    def _publish_odom(self):
        position, orientation, linear, angular = self.simulation.body_pose()
        message = Odometry()
        message.header.stamp = time_message(self._clock_seconds())
        message.header.frame_id = 'odom'
        message.child_frame_id = 'base_link'
        pose, twist = message.pose.pose, message.twist.twist
        pose.position.x, pose.position.y, pose.position.z = (float(v) for v in position)
        (pose.orientation.x, pose.orientation.y, pose.orientation.z,
         pose.orientation.w) = (float(v) for v in orientation)
        twist.linear.x, twist.linear.y, twist.linear.z = (float(v) for v in linear)
        twist.angular.x, twist.angular.y, twist.angular.z = (float(v) for v in angular)
        self.odom_publisher.publish(message)

    def stop_threads(self):
        """Stop the physics thread (the simulated robot stands still from here)."""
        self.running = False
        self.thread.join(timeout=2.0)

    def destroy_node(self):
        """Stop the physics thread, the socketcand server and PyBullet."""
        self.stop_threads()
        if self.server is not None:
            self.server.close()
        self.bus.shutdown()
        self.simulation.close()
        return super().destroy_node()


def main(args=None):
    """Run the ``sim_hardware`` node."""
    run(SimHardwareNode, args)


if __name__ == '__main__':
    main()
