# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
``impedance_controller``: fuzzy-adaptive force tracking of each foot.

Inputs: ``/joint_states``, ``/feet/force/filtered``, ``/feet/reference`` (each foot's
reference position, base_link, and desired force F_r as force.z), ``/<leg>/contact`` and
``/<leg>/stance``. The cycles run on a timer (``trigger: timer``, the default) or on each
filtered force message, for the legs it carries (``trigger: force``: a step per sample, taken
once the gait's plan for that sample has come, as in lockstep, or at the next sample). Output,
one message per cycle for every leg served: ``/joint_command`` (stamped with the force sample it
answers) and ``/impedance/state`` (a row ``k_e_hat x_e_hat xi x_r f_error`` per leg that
cycled). The control is
:class:`~hexapod_compliance.control.leg_controller.LegController`, stepped with its rule for
stale inputs by :class:`~hexapod_compliance.control.leg_cycle.LegCycle`: when a sensor input or
a reference is older than its timeout (a reference from its stamp, when that is earlier than its
arrival), the last command is held (sent again, never extrapolated) and the leg is reported in
``/diagnostics``. When the control timer has not run for :data:`CYCLE_SILENCE_S` of wall time
(its clock stands: no ``/clock`` under ``use_sim_time``, or a simulation paused), every leg is
reported so, not with its last cycle's word. Mode and gains change while running, bumplessly.
"""

import time

from diagnostic_msgs.msg import DiagnosticArray
from hexapod_compliance import names
from hexapod_compliance.control.force_tracking import ForceTrackingConfig, MODES
from hexapod_compliance.control.fuzzy import XI_UPDATE_FORMS
from hexapod_compliance.control.leg_controller import LegController
from hexapod_compliance.control.leg_cycle import LegCycle, REFERENCE_TIMEOUT_S, SENSOR_TIMEOUT_S
from hexapod_compliance.locomotion.body import geometry_for, joint_names
from hexapod_compliance.nodes import topics
from hexapod_compliance.nodes.messages import (
    diagnostic_status, diagnostics_timer, impedance_state_message, joint_command_message,
    joint_positions, node_seconds, on_clock_jumping_back, stamp_seconds, WholeRobotReader)
from hexapod_compliance.nodes.parameters import (
    declare, declare_legs, LEGS_HELP, ParameterLog, ParameterSpec, TRIGGERS)
from hexapod_compliance.nodes.rejoin import REJOIN_AFTER, RejoinWatch
from hexapod_compliance.nodes.runner import run
from hexapod_compliance.robot_messages import feet_references, feet_wrenches
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState, MultiDOFJointState
from std_msgs.msg import Bool, Float64MultiArray

CYCLE_SILENCE_S = 2.0
"""Wall time (s) without a control timer tick after which the legs are reported not cycling.

A controller whose clock stands still (its simulator killed) runs no cycle: its status must say
so, not the last "tracking"."""

STRUCTURAL = [
    ParameterSpec('robot', 'rig', 'Robot whose legs are controlled', choices=('rig', 'hexapod'),
                  read_only=True),
    ParameterSpec('control_rate_hz', 100.0, 'Control rate, Hz (with trigger force: the rate of '
                  'the force samples)', 10.0, 2000.0, read_only=True),
    ParameterSpec('trigger', 'timer', "Run the cycles on a timer at control_rate_hz, or a leg's "
                  'cycle on each of its filtered force samples (force: a step per sample, once '
                  'a /feet/reference stamped no earlier than the sample has come, else at the '
                  'next sample; the timer then only holds legs whose inputs went stale)',
                  choices=TRIGGERS, read_only=True),
]
TIMEOUTS = [
    ParameterSpec('sensor_timeout_s', SENSOR_TIMEOUT_S, 'Joint states or force older than '
                  'this: hold', 0.005, 5.0),
    ParameterSpec('reference_timeout_s', REFERENCE_TIMEOUT_S, 'References older than this: hold',
                  0.01, 10.0),
]
_DEFAULTS = ForceTrackingConfig()
GAINS = [
    ParameterSpec('mode', _DEFAULTS.mode, 'Force control mode', choices=MODES),
    ParameterSpec('xi_update', _DEFAULTS.xi_update, 'xi(k) = xi(k-1) + dxi, or xi0 + dxi',
                  choices=XI_UPDATE_FORMS),
    ParameterSpec.of(ForceTrackingConfig, 'm_d', 'Target inertia, kg'),
    ParameterSpec.of(ForceTrackingConfig, 'b_d', 'Target damping, N s/m'),
    ParameterSpec.of(ForceTrackingConfig, 'k_d', 'Target stiffness, N/m'),
    ParameterSpec.of(ForceTrackingConfig, 'beta', 'xi2 / xi1 of the adaptive law, m^2'),
    ParameterSpec.of(ForceTrackingConfig, 'xi0', 'Adaptation gain xi0'),
    ParameterSpec.of(ForceTrackingConfig, 'xi_min', 'Lowest xi'),
    ParameterSpec.of(ForceTrackingConfig, 'xi_max', 'Highest xi'),
    ParameterSpec.of(ForceTrackingConfig, 'k_e0', 'Initial ground stiffness estimate, N/m'),
    ParameterSpec.of(ForceTrackingConfig, 'k_e_min', 'Lowest ground stiffness estimate, N/m'),
    ParameterSpec.of(ForceTrackingConfig, 'k_e_max', 'Highest ground stiffness estimate, N/m'),
    ParameterSpec.of(ForceTrackingConfig, 'x_e_min', 'Lowest ground location estimate, m'),
    ParameterSpec.of(ForceTrackingConfig, 'x_e_max', 'Highest ground location estimate, m'),
    ParameterSpec.of(ForceTrackingConfig, 'gamma_dev_f', 'Fuzzy input gain of devF, N'),
    ParameterSpec.of(ForceTrackingConfig, 'gamma_inc_f', 'Fuzzy input gain of incF, N/cycle'),
    ParameterSpec.of(ForceTrackingConfig, 'gamma_delta_xi', 'Fuzzy output gain'),
    ParameterSpec.of(ForceTrackingConfig, 'compliance_m_per_n', 'Active compliance Lambda of '
                     'eq. 3, m/N'),
    ParameterSpec.of(ForceTrackingConfig, 'compliance_time_s', 'Time constant of the active '
                     'compliance, s'),
]
TUNABLE = TIMEOUTS + GAINS


class ImpedanceControllerNode(Node):
    """The ``impedance_controller`` node (see module docstring)."""

    NAME = 'impedance_controller'
    PARAMETERS = STRUCTURAL + [LEGS_HELP] + TUNABLE + [REJOIN_AFTER]
    """What ``--help`` and docs/nodes.md list."""

    def __init__(self, **kwargs):
        super().__init__(self.NAME, **kwargs)
        settings = declare(self, STRUCTURAL)
        geometry = geometry_for(settings['robot'])
        self.legs = declare_legs(self, geometry)
        self.values = declare(self, TUNABLE)
        config = ForceTrackingConfig.from_mapping(self.values).validated()
        self.cycles = {leg: LegCycle(LegController(geometry.leg(leg), config), self.values)
                       for leg in self.legs}
        self.rejoin = RejoinWatch(self)
        self.parameter_log = ParameterLog(self, TUNABLE, self._check, self._apply)
        self.dt = 1.0 / settings['control_rate_hz']
        self.whole_robot = WholeRobotReader(self, self.legs)
        self.ticked = time.monotonic()          # the control timer's last tick (wall time)
        self.rejoin.subscribe(JointState, names.JOINT_STATES, self._on_joints, topics.STATE_QOS)
        self.rejoin.subscribe(MultiDOFJointState, names.FORCE_FILTERED, self._on_forces,
                              topics.SENSOR_QOS)
        self.rejoin.subscribe(MultiDOFJointState, names.FOOT_REFERENCES, self._on_references,
                              topics.STATE_QOS)
        for leg in self.legs:
            self.create_subscription(Bool, names.leg_topic(leg, names.CONTACT),
                                     lambda m, leg=leg: self.cycles[leg].store(
                                         'contact', m.data, self.now()), topics.SENSOR_QOS)
            self.create_subscription(Bool, names.leg_topic(leg, names.STANCE),
                                     lambda m, leg=leg: self.cycles[leg].store(
                                         'stance', m.data, self.now()), topics.STATE_QOS)
        self.command_publisher = self.create_publisher(JointState, names.JOINT_COMMAND,
                                                       topics.COMMAND_QOS)
        self.state_publisher = self.create_publisher(Float64MultiArray, names.IMPEDANCE_STATE,
                                                     topics.STATE_QOS)
        self.diagnostics_publisher = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS,
                                                           topics.STATE_QOS)
        self.trigger = settings['trigger']
        self.planned_at = None      # the newest reference's stamp, s (trigger force)
        self.waiting = {}           # leg: the stamp of its sample that waits for its plan, s
        self.create_timer(self.dt, self._control if self.trigger == 'timer' else self._watch)
        diagnostics_timer(self, self._publish_diagnostics)
        self.jump_handle = on_clock_jumping_back(self, self._shift_arrivals)

    @staticmethod
    def check_values(values, robot):
        """Raise ValueError when the tunable ``values`` make no valid force tracking."""
        ForceTrackingConfig.from_mapping(values).validated()

    def _check(self, changes):
        self.check_values({**self.values, **changes}, None)

    def _apply(self, changes):
        merged = {**self.values, **changes}
        gains = {name: value for name, value in changes.items()
                 if name not in {spec.name for spec in TIMEOUTS}}
        for cycle in self.cycles.values():
            if gains:
                cycle.controller.tracking.configure(**gains)
            cycle.configure(merged)
        self.values = merged

    def now(self):
        """Return the node's time (s): simulated time under ``use_sim_time``."""
        return node_seconds(self)

    def _shift_arrivals(self, delta_s):
        for cycle in self.cycles.values():
            cycle.shift(delta_s)

    def _on_references(self, message):
        """
        Store the feet's references; their age counts from when they were sent, if earlier.

        Sent: the stamp (0: unstamped, its arrival). A controller that takes its queue in late
        (starved on a loaded machine) would otherwise count a dead gait's last references
        fresh from then.
        """
        now, sent = self.now(), stamp_seconds(message.header.stamp)
        references = self.whole_robot.read(feet_references, message)
        for leg, (position, force) in references.items():
            cycle = self.cycles[leg]
            cycle.store('reference', position, now, sent if sent > 0.0 else None)
            cycle.store('desired_force', float(force[2]), now)
        if self.trigger == 'force':
            self.planned_at = sent if sent > 0.0 else now
            planned = [leg for leg in references
                       if leg in self.waiting and self.waiting[leg] <= self.planned_at]
            if planned:
                self._cycle(planned, now)

    def _on_forces(self, message):
        """
        Store the feet's filtered wrenches; with ``trigger: force``, step on them once planned.

        The gait plans on the same sample (lockstep's order: the plan, then the step on it). A
        leg whose last sample is still waiting when the next comes is stepped on it first, with
        the plan it has.
        """
        now, sample = self.now(), stamp_seconds(message.header.stamp)
        wrenches = self.whole_robot.read(feet_wrenches, message)
        if self.trigger == 'force':
            unplanned = [leg for leg in wrenches if leg in self.waiting]
            if unplanned:
                self._cycle(unplanned, now)
        for leg, wrench in wrenches.items():
            self.cycles[leg].store('wrench', wrench, now)
            self.cycles[leg].wrench_tag = message.header.stamp
        if self.trigger == 'force' and wrenches:
            if self.planned_at is not None and self.planned_at >= sample:
                self._cycle(list(wrenches), now)
            else:
                self.waiting.update(dict.fromkeys(wrenches, sample))

    def _on_joints(self, message):
        now = self.now()
        for leg in self.legs:
            positions = joint_positions(message, joint_names(leg))
            if np.all(np.isfinite(positions)):
                self.cycles[leg].store('joints', positions, now)

    def _control(self):
        """Run every leg's cycle (``trigger: timer``)."""
        self.ticked = time.monotonic()
        self._cycle(self.legs, self.now())

    def _watch(self):
        """Hold and report the legs whose inputs went stale (``trigger: force``)."""
        self.ticked = time.monotonic()
        now = self.now()
        stale = [leg for leg in self.legs if self.cycles[leg].stale(now) is not None]
        if stale:
            self._cycle(stale, now)

    def _cycle(self, legs, now):
        """
        Run the cycle of ``legs``; publish their commands and states, one message each.

        A leg that holds sends its last command again, in the same message.
        """
        commands, states, began_holding = {}, {}, False
        for leg in legs:
            self.waiting.pop(leg, None)
            cycle = self.cycles[leg]
            state, began = cycle.step(now, self.dt)
            began_holding |= began
            if state is not None:
                states[leg] = state
            if cycle.last_command is not None:
                commands[leg] = cycle.last_command
        if commands:
            # Stamped with the newest force sample answered, so its latency can be measured.
            stamp = max((stamp for stamp, _ in commands.values()), key=stamp_seconds)
            self.command_publisher.publish(joint_command_message(
                stamp, [name for leg in commands for name in joint_names(leg)],
                [q for _, joints in commands.values() for q in joints]))
        if states:
            self.state_publisher.publish(impedance_state_message(states))
        if began_holding:                          # reported now, not in up to 0.25 s
            self._publish_diagnostics()

    def _publish_diagnostics(self):
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        silent_s = time.monotonic() - self.ticked
        for leg in self.legs:
            cycle = self.cycles[leg]
            level, message = cycle.take_report()
            if silent_s > CYCLE_SILENCE_S:
                level, message = 2, (f'not cycling: no control tick for {silent_s:.1f} s '
                                     '(wall), its clock stands (no /clock under use_sim_time?)')
            array.status.append(diagnostic_status(
                level, f'impedance_controller: {leg}', message, leg,
                {'mode': self.values['mode'], 'unreachable_targets': cycle.unreachable_targets,
                 'held_cycles': cycle.held_cycles}))
        if self.whole_robot.status() is not None:
            array.status.append(self.whole_robot.status())
        array.status.append(self.parameter_log.status())
        array.status.append(self.rejoin.status())
        self.diagnostics_publisher.publish(array)


def main(args=None):
    """Run the ``impedance_controller`` node."""
    run(ImpedanceControllerNode, args)


if __name__ == '__main__':
    main()
