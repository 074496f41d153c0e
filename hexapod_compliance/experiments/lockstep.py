# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Lockstep experiments: the simulation and the graph's core classes stepped together, no DDS.

The same pieces as the node graph, in one thread: the PyBullet stand-in with its boards on a
python-can ``virtual`` bus, the driver logic on the other end of that bus
(:class:`~hexapod_compliance.hardware.driver.LegDriver`: protocol, clamping, watchdog, through
the node's :class:`~hexapod_compliance.hardware.bus_link.BusLink`), one
:class:`~hexapod_compliance.sensing.foot_force.FootForceFilter` and one
:class:`~hexapod_compliance.control.leg_cycle.LegCycle` (the controller with its hold rule) per
leg, and the :class:`~hexapod_compliance.locomotion.gait.GaitGenerator` with its command sum,
limits and pause (:class:`~hexapod_compliance.locomotion.gait_cycle.GaitCycle`), all configured
from the scenario's parameter file. Every control period the physics advances
``physics_rate / control_rate`` steps, the frames on the bus are decoded, the new force samples
filtered, the gait planned and each leg's command sent as a setpoint frame. Deterministic for a
seed (the sensor noise), and as fast as the machine allows.
"""

import itertools
import math
import os
import sys

from hexapod_compliance.analysis.timeseries import Trace
from hexapod_compliance.control.force_tracking import ForceTrackingConfig
from hexapod_compliance.control.insertion import (
    axial_position, InsertionController, InsertionParameters, Phase)
from hexapod_compliance.control.leg_controller import LegController
from hexapod_compliance.control.leg_cycle import LegCycle
from hexapod_compliance.frames import roll_pitch_yaw, tool_wrench_on_body
from hexapod_compliance.hardware.bus import BusSettings, InProcessBus
from hexapod_compliance.hardware.bus_link import BusLink
from hexapod_compliance.hardware.driver import LegDriver
from hexapod_compliance.hardware.motor import MotorParameters
from hexapod_compliance.hardware.protocol import BoardState, Command
from hexapod_compliance.locomotion.body import geometry_for, joint_names, TUBE_RADIUS
from hexapod_compliance.locomotion.gait import GaitGenerator, GaitInputs, GaitParameters
from hexapod_compliance.locomotion.gait_cycle import GaitCycle
from hexapod_compliance.sensing.foot_force import FootForceSettings
from hexapod_compliance.sim.boards import parse_disturbances, TOOL_NODE
from hexapod_compliance.sim.simulation import HardwareSimulation
import numpy as np

_channels = itertools.count()
STARTUP_TIMEOUT_S = 2.0
"""Simulated time allowed for every board's first heartbeat."""


BOARD_RATES = ('feedback_rate_hz', 'force_rate_hz', 'heartbeat_rate_hz')
"""``sim_hardware`` parameters that set the simulated boards' frame rates."""
DRIVER_SETTINGS = ('command_timeout_s', 'heartbeat_timeout_s', 'timeout_action',
                   'clamp_tolerance_rad')
"""``leg_driver`` parameters that the driver logic takes."""


class LockstepExperiment:
    """
    One scenario under one controller (see module docstring).

    Parameters
    ----------
    scenario : Scenario
    controller : str
        The legs' ``mode`` (``open_loop``, ``adaptive``, ``fuzzy_adaptive``,
        ``active_compliance``); on an insertion scenario the insertion ``law`` instead
        (``normal_tangent`` or ``linear``: the legs keep the file's mode), run as
        ``body_accommodation`` would: started at the scenario's ``insertion_start_s``, the
        tool force from the bus, its body velocity into the gait.
    seed : int
        Seeds the force sensors' noise.
    delay_cycles : int
        Control periods between a force sample and the setpoint it leads to: 1 stands for the
        node graph with ``trigger: timer`` (the sample waits for the controller's tick, the
        command for the driver's), 0 for an ideal loop.

    """

    def __init__(self, scenario, controller, seed=0, delay_cycles=1):
        self.scenario = scenario
        self.pending = [[] for _ in range(int(delay_cycles))]
        sim_values = scenario.parameters('sim_hardware')
        filter_values = scenario.parameters('force_filter')
        control_values = scenario.parameters('impedance_controller')
        if scenario.insertion_start_s is None:
            control_values['mode'] = controller
        gait_values = scenario.parameters('gait_generator')
        self.insertion = None if scenario.insertion_start_s is None else InsertionController(
            InsertionParameters.from_mapping({**scenario.parameters('body_accommodation'),
                                              'law': controller}))
        self.robot = scenario.robot
        self.geometry = geometry_for(self.robot)
        self.legs = self.geometry.leg_names
        self.control_rate_hz = float(control_values.get('control_rate_hz', 100.0))
        physics_rate_hz = float(sim_values.get('physics_rate_hz', 1000.0))
        self.steps_per_cycle = max(1, round(physics_rate_hz / self.control_rate_hz))
        self.dt = self.steps_per_cycle / physics_rate_hz
        channel = f'lockstep-{os.getpid()}-{next(_channels)}'
        self.board_bus = InProcessBus(channel=channel)
        self.simulation = HardwareSimulation(
            self.robot, sim_values.get('terrain', 'hard'), self.board_bus, physics_rate_hz,
            board_options={name: float(sim_values[name]) for name in BOARD_RATES
                           if name in sim_values},
            disturbances=parse_disturbances(sim_values, self.legs), seed=seed,
            obstacles=sim_values.get('obstacles', ''),
            funnel_offset=sim_values['funnel_offset_m'] if sim_values.get('funnel') else None,
            body_height=float(sim_values.get('stand_height_m', 0.0)) or None)
        self.link = BusLink(BusSettings('virtual', channel), clock=lambda: self.simulation.time)
        self.link.ensure_open()
        driver_values = scenario.parameters('leg_driver')
        self.driver = LegDriver({leg: (index + 1, self.geometry.leg(leg).kinematics.limits)
                                 for index, leg in enumerate(self.legs)},
                                tool_node=None if self.insertion is None else TOOL_NODE,
                                **{name: driver_values[name] for name in DRIVER_SETTINGS
                                   if name in driver_values})
        chain = FootForceSettings.from_mapping(filter_values).validated()
        self.filters = {leg: chain.chain() for leg in self.legs}
        config = ForceTrackingConfig.from_mapping(control_values).validated()
        self.cycles = {leg: LegCycle(LegController(self.geometry.leg(leg), config), control_values)
                       for leg in self.legs}
        self.gait = GaitGenerator(self.geometry, GaitParameters.from_mapping(gait_values))
        self.gait_cycle = GaitCycle(self.gait, gait_values)
        self.command = np.zeros(4)
        """The operator's ``(vx, vy, vz, yaw rate)`` (m/s, rad/s, base_link), as ``/cmd_vel``:
        summed with the others and limited as ``gait_generator`` does (:class:`GaitCycle`)."""
        self.tool_load = bool(gait_values.get('tool_load', False)) and self.insertion is not None
        self.filtered = {leg: np.zeros(6) for leg in self.legs}
        self.raw = {leg: np.zeros(6) for leg in self.legs}
        self.contacts = dict.fromkeys(self.legs, False)
        self.torque_per_amp = MotorParameters().joint_torque_per_amp
        names = tuple(name for leg in self.legs for name in joint_names(leg))
        self.trace = Trace(self.robot, names, metadata={
            'scenario': scenario.name, 'controller': controller, 'seed': int(seed),
            'control_rate_hz': self.control_rate_hz, 'runner': 'lockstep'})
        if self.insertion is not None:
            self.trace.metadata['normal_force_n'] = self.insertion.parameters.normal_force_n
        self.start_time = None

    def close(self):
        """Release PyBullet and the buses."""
        self.simulation.close()
        self.board_bus.shutdown()
        self.link.close()

    def __enter__(self):
        return self

    def __exit__(self, *_):
        self.close()

    @property
    def time(self):
        """Seconds since the robot left its stand (negative before)."""
        return self.simulation.time - (self.start_time if self.start_time is not None else 0.0)

    def _receive(self, now):
        while (frame := self.link.receive(0.0)) is not None:
            self.driver.handle_frame(frame, now)

    def _advance(self):
        for _ in range(self.steps_per_cycle):
            self.simulation.step()
        self._receive(self.simulation.time)

    def start(self):
        """Wait for every board's heartbeat, enable them all; time 0 is when the stand lets go."""
        while not all(board.alive for board in self.driver.boards.values()):
            if self.simulation.time > STARTUP_TIMEOUT_S:
                raise RuntimeError('the simulated boards sent no heartbeat')
            self._advance()
        self.link.send([self.driver.command(Command.ENABLE, self.simulation.time)])
        while self.simulation.on_stand:
            self._advance()
        self.start_time = self.simulation.time
        self._schedule_spikes()

    def _schedule_spikes(self):
        for leg, start, end, value in self.scenario.sensor_spikes:
            self.simulation.boards[leg].disturbances.force_spikes.append(
                (start + self.start_time, end + self.start_time, value))

    def _commanded_force(self, leg, planned, now):
        for override_leg, start, end, value in self.scenario.force_overrides:
            if override_leg == leg and start <= now < end:
                return value
        return planned

    def cycle(self):
        """One control period: physics, frames, filter, gait, control, setpoints, record."""
        self._advance()
        now = self.simulation.time
        t = self.time
        for leg, (force, moment) in self.driver.take_force_cycle(now, 0.0).items():
            self.raw[leg] = np.r_[force, moment]
            filtered, contact, _ = self.filters[leg].step(self.raw[leg])
            self.filtered[leg], self.contacts[leg] = filtered.copy(), contact
        position, orientation, linear, angular = self.simulation.body_pose()
        commands = self.gait_cycle.commands
        commands.offer('cmd_vel', self.command, now)
        if self.insertion is not None:
            commands.offer('accommodation', (*self._insert(t, position, orientation), 0.0), now)
        self.gait_cycle.emergency_stopped = self.driver.emergency_stopped
        outgoing = []
        roll, pitch, yaw = roll_pitch_yaw(orientation)
        plans = self.gait_cycle.step(now, self.dt, GaitInputs(
            contacts=dict(self.contacts),
            transfer_forces={leg: float(self.filtered[leg][0]) for leg in self.legs},
            height=float(position[2]), height_rate=float(linear[2]),
            attitude=(roll, pitch, angular[0], angular[1]),
            feet={leg: self.geometry.leg(leg).foot_in_body(self.driver.boards[leg].positions)
                  for leg in self.legs},
            normal_forces={leg: float(self.filtered[leg][2]) for leg in self.legs}, yaw=yaw,
            external_wrench=tool_wrench_on_body(self.driver.tool_wrench)
            if self.tool_load else None))
        for leg, plan in (plans or {}).items():       # None: paused before a first plan
            desired = self._commanded_force(leg, plan.desired_force, t)
            cycle = self.cycles[leg]
            for name, value in (('joints', self.driver.boards[leg].positions),
                                ('wrench', self.filtered[leg]), ('contact', self.contacts[leg]),
                                ('stance', plan.stance), ('reference', plan.reference),
                                ('desired_force', desired)):
                cycle.store(name, value, now)
            if cycle.step(now, self.dt)[0] is not None:
                self.gait_cycle.followed(leg, now)
            if cycle.last_command is not None:
                outgoing.append(self.driver.setpoint(leg, cycle.last_command[1], now))
            state = cycle.controller.tracking.state()
            self.trace.leg(leg).append(t, (
                self.filtered[leg][2], self.raw[leg][2], desired, plan.stance,
                self.contacts[leg], state[0], state[1], state[2], self.filtered[leg][0]))
        self.pending.append(outgoing)
        self.link.send([frame for frame in self.pending.pop(0) + self.driver.watchdog(now)
                        if frame is not None])
        self.trace.body.append(t, (*position, roll, pitch, yaw))
        row = []
        for leg in self.legs:
            board = self.driver.boards[leg]
            for i in range(3):
                row += [board.positions[i], board.velocities[i],
                        self.torque_per_amp * board.currents[i]]
        self.trace.joints.append(t, row)

    def _insert(self, t, position, orientation):
        """One cycle of the insertion on the tool force the driver decoded; its velocity."""
        if self.insertion.phase is Phase.IDLE and t >= self.scenario.insertion_start_s:
            self.insertion.start()
        force = self.driver.tool_wrench[:3]
        status = self.insertion.update(self.dt, force, axial_position(position, orientation))
        self.trace.tool.append(t, (*force, status.normal_force, status.in_contact,
                                   status.phase.index))
        return status.velocity

    def run(self, duration_s=None, progress=False):
        """Run the scenario for ``duration_s`` (default: its own) and return the :class:`Trace`."""
        duration = self.scenario.duration_s if duration_s is None else float(duration_s)
        if self.start_time is None:
            self.start()
        cycles = int(math.ceil(duration / self.dt - 1e-9))
        report_every = max(1, int(round(5.0 / self.dt)))
        for index in range(cycles):
            self.cycle()
            if progress and (index + 1) % report_every == 0:
                print(f'  {self.scenario.name} / {self.trace.metadata["controller"]}: '
                      f'{self.time:5.1f} of {duration:.1f} s', file=sys.stderr, flush=True)
        boards = self.simulation.boards.values()
        self.trace.metadata['simulated_energy_j'] = self.simulation.energy_j()
        self.trace.metadata['boards_enabled'] = all(b.state is BoardState.ENABLED
                                                    for b in boards)
        if self.insertion is not None:
            depth = 0.5 * self.insertion.parameters.insertion_depth_m
            self.trace.metadata['tube_in_bore'] = self.simulation.funnel.holds(
                self.simulation.tube_tip, TUBE_RADIUS, depth)
        return self.trace


def run_lockstep(scenario, controller, duration_s=None, seed=0, progress=False):
    """Run one lockstep experiment and return its :class:`Trace`."""
    with LockstepExperiment(scenario, controller, seed) as experiment:
        return experiment.run(duration_s, progress)
