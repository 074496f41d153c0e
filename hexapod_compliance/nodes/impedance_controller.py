# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
``impedance_controller``: fuzzy-adaptive force tracking of each foot.

Inputs: ``/joint_states``, ``/feet/force/filtered``, ``/feet/reference`` (each foot's
reference position, base_link, and desired force F_r as force.z), ``/<leg>/contact`` and
``/<leg>/stance``. The cycles run on a timer (``trigger: timer``) or, for the lowest latency,
on each filtered force message, for the legs it holds (``trigger: force``). Output, one
message per cycle for every leg served: ``/joint_command`` (stamped with the force sample it
answers) and ``/impedance/state`` (a row ``k_e_hat x_e_hat xi x_r f_error`` per leg that
cycled). The control is
:class:`~hexapod_compliance.control.leg_controller.LegController`. When a sensor input or a
reference is older than its timeout (a reference from its stamp, when that is earlier than its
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
from hexapod_compliance.freshness import is_fresh
from hexapod_compliance.locomotion.body import geometry_for, joint_names
from hexapod_compliance.nodes import topics
from hexapod_compliance.nodes.messages import (
    diagnostic_status, diagnostics_timer, impedance_state_message, joint_command_message,
    joint_positions, node_seconds, on_clock_jumping_back, stamp_seconds, WholeRobotReader)
from hexapod_compliance.nodes.parameters import (
    declare, declare_legs, LEGS_HELP, ParameterLog, ParameterSpec, validating_callback)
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
    ParameterSpec('trigger', 'timer', 'Run the cycles on a timer at control_rate_hz, or a '
                  "leg's cycle on each of its filtered force samples (lower latency, but the "
                  "cycle then follows the samples' jitter)", choices=('timer', 'force'),
                  read_only=True),
]
TIMEOUTS = [
    ParameterSpec('sensor_timeout_s', 0.1, 'Joint states or force older than this: hold', 0.005,
                  5.0),
    ParameterSpec('reference_timeout_s', 0.5, 'References older than this: hold', 0.01, 10.0),
]
_DEFAULTS = ForceTrackingConfig()
GAINS = [
    ParameterSpec('mode', _DEFAULTS.mode, 'Force control mode', choices=MODES),
    ParameterSpec('xi_update', _DEFAULTS.xi_update, 'xi(k) = xi(k-1) + dxi, or xi0 + dxi',
                  choices=XI_UPDATE_FORMS),
    ParameterSpec('m_d', _DEFAULTS.m_d, 'Target inertia, kg', 1e-3, 100.0),
    ParameterSpec('b_d', _DEFAULTS.b_d, 'Target damping, N s/m', 1e-3, 1e5),
    ParameterSpec('k_d', _DEFAULTS.k_d, 'Target stiffness, N/m', 1e-3, 1e6),
    ParameterSpec('beta', _DEFAULTS.beta, 'xi2 / xi1 of the adaptive law, m^2', 1e-6, 1e3),
    ParameterSpec('xi0', _DEFAULTS.xi0, 'Adaptation gain xi0', 1e-3, 1e5),
    ParameterSpec('xi_min', _DEFAULTS.xi_min, 'Lowest xi', 1e-3, 1e5),
    ParameterSpec('xi_max', _DEFAULTS.xi_max, 'Highest xi', 1e-3, 1e5),
    ParameterSpec('k_e0', _DEFAULTS.k_e0, 'Initial ground stiffness estimate, N/m', 1.0, 1e8),
    ParameterSpec('k_e_min', _DEFAULTS.k_e_min, 'Lowest ground stiffness estimate, N/m', 1.0,
                  1e8),
    ParameterSpec('k_e_max', _DEFAULTS.k_e_max, 'Highest ground stiffness estimate, N/m', 1.0,
                  1e9),
    ParameterSpec('x_e_min', _DEFAULTS.x_e_min, 'Lowest ground location estimate, m', -1.0,
                  1.0),
    ParameterSpec('x_e_max', _DEFAULTS.x_e_max, 'Highest ground location estimate, m', -1.0,
                  1.0),
    ParameterSpec('gamma_dev_f', _DEFAULTS.gamma_dev_f, 'Fuzzy input gain of devF, N', 1e-3,
                  1e4),
    ParameterSpec('gamma_inc_f', _DEFAULTS.gamma_inc_f, 'Fuzzy input gain of incF, N/cycle',
                  1e-4, 1e3),
    ParameterSpec('gamma_delta_xi', _DEFAULTS.gamma_delta_xi, 'Fuzzy output gain', 1e-4, 1e4),
    ParameterSpec('compliance_m_per_n', _DEFAULTS.compliance_m_per_n, 'Active compliance '
                  'Lambda of eq. 3, m/N', 1e-6, 0.1),
    ParameterSpec('compliance_time_s', _DEFAULTS.compliance_time_s, 'Time constant of the '
                  'active compliance, s', 1e-3, 5.0),
]
TUNABLE = TIMEOUTS + GAINS


class LegInputs:
    """The latest inputs of one leg, with their arrival times (s, node clock)."""

    def __init__(self):
        self.wrench = None
        self.contact = False
        self.stance = True
        self.reference = None
        self.desired_force = 0.0
        self.wrench_stamp = None
        self.times = {}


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
        config = ForceTrackingConfig.from_mapping(self.values)
        self.controllers = {leg: LegController(geometry.leg(leg), config) for leg in self.legs}
        self.rejoin = RejoinWatch(self)
        self.parameter_log = ParameterLog(self, validating_callback(TUNABLE, self._apply))
        self.dt = 1.0 / settings['control_rate_hz']
        self.inputs = {leg: LegInputs() for leg in self.legs}
        self.joints = dict.fromkeys(self.legs, None)
        self.joint_time = None
        self.last_command = dict.fromkeys(self.legs, None)   # (stamp, joint positions)
        self.whole_robot = WholeRobotReader(self, self.legs)
        self.status = dict.fromkeys(self.legs, (0, 'waiting for inputs'))
        self.unreachable = dict.fromkeys(self.legs, 0)
        self.held = dict.fromkeys(self.legs, 0)
        self.hold_reported = dict.fromkeys(self.legs, None)
        self.ticked = time.monotonic()          # the control timer's last tick (wall time)
        self.rejoin.subscribe(JointState, names.JOINT_STATES, self._on_joints, topics.STATE_QOS)
        self.rejoin.subscribe(MultiDOFJointState, names.FORCE_FILTERED, self._on_forces,
                              topics.SENSOR_QOS)
        self.rejoin.subscribe(MultiDOFJointState, names.FOOT_REFERENCES, self._on_references,
                              topics.STATE_QOS)
        for leg in self.legs:
            self.create_subscription(Bool, names.leg_topic(leg, names.CONTACT),
                                     lambda m, leg=leg: self._store(leg, 'contact', m.data),
                                     topics.SENSOR_QOS)
            self.create_subscription(Bool, names.leg_topic(leg, names.STANCE),
                                     lambda m, leg=leg: self._store(leg, 'stance', m.data),
                                     topics.STATE_QOS)
        self.command_publisher = self.create_publisher(JointState, names.JOINT_COMMAND,
                                                       topics.COMMAND_QOS)
        self.state_publisher = self.create_publisher(Float64MultiArray, names.IMPEDANCE_STATE,
                                                     topics.STATE_QOS)
        self.diagnostics_publisher = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS,
                                                           topics.STATE_QOS)
        self.trigger = settings['trigger']
        self.create_timer(self.dt, self._control if self.trigger == 'timer' else self._watch)
        diagnostics_timer(self, self._publish_diagnostics)
        self.jump_handle = on_clock_jumping_back(self, self._shift_arrivals)

    def _apply(self, changes):
        merged = {**self.values, **changes}
        gains = {name: value for name, value in changes.items()
                 if name not in {spec.name for spec in TIMEOUTS}}
        if gains:
            ForceTrackingConfig.from_mapping(merged)      # raises ValueError with the reason
            for controller in self.controllers.values():
                controller.tracking.configure(**gains)
        self.values = merged

    def now(self):
        """Return the node's time (s): simulated time under ``use_sim_time``."""
        return node_seconds(self)

    def _shift_arrivals(self, delta_s):
        for inputs in self.inputs.values():
            inputs.times = {name: seen + delta_s for name, seen in inputs.times.items()}
        if self.joint_time is not None:
            self.joint_time += delta_s

    def _store(self, leg, name, value):
        inputs = self.inputs[leg]
        setattr(inputs, name, value)
        inputs.times[name] = self.now()

    def _on_references(self, message):
        """
        Store the feet's references; their age counts from when they were sent, if earlier.

        Sent: the stamp (0: unstamped, its arrival). A controller that takes its queue in late
        (starved on a loaded machine) would otherwise count a dead gait's last references
        fresh from then.
        """
        sent = stamp_seconds(message.header.stamp)
        for leg, (position, force) in self.whole_robot.read(feet_references, message).items():
            self._store(leg, 'reference', position)
            self._store(leg, 'desired_force', float(force[2]))
            if sent > 0.0:
                times = self.inputs[leg].times
                times['reference'] = min(times['reference'], sent)

    def _on_forces(self, message):
        legs = []
        for leg, wrench in self.whole_robot.read(feet_wrenches, message).items():
            self._store(leg, 'wrench', wrench)
            self.inputs[leg].wrench_stamp = message.header.stamp
            legs.append(leg)
        if self.trigger == 'force' and legs:
            self._cycle(legs, self.now())

    def _on_joints(self, message):
        for leg in self.legs:
            positions = joint_positions(message, joint_names(leg))
            if np.all(np.isfinite(positions)):
                self.joints[leg] = positions
        self.joint_time = self.now()

    def _stale(self, leg, now):
        """Return why the leg's inputs cannot be used now, or None."""
        inputs = self.inputs[leg]
        sensor, reference = self.values['sensor_timeout_s'], self.values['reference_timeout_s']
        if self.joints[leg] is None or self.joint_time is None:
            return 'no joint states yet'
        if not is_fresh(self.joint_time, now, sensor):
            return f'joint states {now - self.joint_time:.3f} s old'
        if inputs.wrench is None or not is_fresh(inputs.times['wrench'], now, sensor):
            return 'no recent filtered force'
        if inputs.reference is None or not is_fresh(inputs.times['reference'], now, reference):
            return 'no recent foot reference'
        return None

    def _control(self):
        """Run every leg's cycle (``trigger: timer``)."""
        self.ticked = time.monotonic()
        self._cycle(self.legs, self.now())

    def _watch(self):
        """Hold and report the legs whose inputs went stale (``trigger: force``)."""
        self.ticked = time.monotonic()
        now = self.now()
        stale = [leg for leg in self.legs if self._stale(leg, now) is not None]
        if stale:
            self._cycle(stale, now)

    def _cycle(self, legs, now):
        """
        Run the cycle of ``legs``; publish their commands and states, one message each.

        A leg with stale inputs holds: its last command goes out again in the message.
        """
        commands, states, began_holding = {}, {}, False
        for leg in legs:
            reason = self._stale(leg, now)
            if reason is None:
                state = self._track(leg)
                if state is not None:
                    states[leg] = state
            else:
                began_holding |= self._hold(leg, reason)
            if self.last_command[leg] is not None:
                commands[leg] = self.last_command[leg]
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

    def _hold(self, leg, reason):
        """Take ``leg`` into a hold for ``reason``; return True if it began now."""
        began = not self.status[leg][1].startswith('holding')
        self.status[leg] = (1 if self.last_command[leg] is None else 2, f'holding: {reason}')
        self.held[leg] += 1
        self.hold_reported[leg] = self.hold_reported[leg] or self.status[leg]
        return began

    def _track(self, leg):
        """Run ``leg``'s control step; return its estimator state, or None if it failed."""
        inputs = self.inputs[leg]
        try:
            command = self.controllers[leg].update(
                self.joints[leg], inputs.wrench, inputs.contact, inputs.stance,
                inputs.reference, inputs.desired_force, self.dt)
        except ValueError as error:
            self.status[leg] = (2, f'holding: {error}')
            return None
        if not command.reachable:
            self.unreachable[leg] += 1
        self.status[leg] = (0 if command.reachable else 1,
                            'tracking' if command.reachable else
                            f'foot target out of reach by {command.position_error:.4f} m')
        self.last_command[leg] = (inputs.wrench_stamp, command.joints)
        return self.controllers[leg].tracking.state()

    def _publish_diagnostics(self):
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        silent_s = time.monotonic() - self.ticked
        for leg in self.legs:
            # A hold since the last report is reported even if it is over (a short dropout).
            level, message = self.hold_reported[leg] or self.status[leg]
            self.hold_reported[leg] = None
            if silent_s > CYCLE_SILENCE_S:
                level, message = 2, (f'not cycling: no control tick for {silent_s:.1f} s '
                                     '(wall), its clock stands (no /clock under use_sim_time?)')
            array.status.append(diagnostic_status(
                level, f'impedance_controller: {leg}', message, leg,
                {'mode': self.values['mode'], 'unreachable_targets': self.unreachable[leg],
                 'held_cycles': self.held[leg]}))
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
