# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
``impedance_controller``: fuzzy-adaptive force tracking of each foot.

Inputs per leg: ``/joint_states``, ``/<leg>/force/filtered``, ``/<leg>/contact``,
``/<leg>/foot/reference`` (base_link), ``/<leg>/force/reference`` (desired F_r as force.z) and
``/<leg>/stance``. The cycles run on a timer (``trigger: timer``) or, for the lowest latency,
a leg's cycle on each of its filtered force samples (``trigger: force``). Output:
``/<leg>/joint_command`` (stamped with the force sample it answers) and
``/<leg>/impedance/state`` (``k_e_hat x_e_hat xi x_r f_error``). The control is
:class:`~hexapod_compliance.control.leg_controller.LegController`. When a sensor input or a
reference is older than its timeout (a reference from its stamp, when that is earlier than its
arrival), the last command is held (sent again, never extrapolated) and the leg is reported in
``/diagnostics``. When the control timer has not run for :data:`CYCLE_SILENCE_S` of wall time
(its clock stands: no ``/clock`` under ``use_sim_time``, or a simulation paused), every leg is
reported so, not with its last cycle's word. Mode and gains change while running, bumplessly.
"""

import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, WrenchStamped
from hexapod_compliance.control.force_tracking import (
    ForceTrackingConfig, MODES, STATE_LABELS)
from hexapod_compliance.control.fuzzy import XI_UPDATE_FORMS
from hexapod_compliance.control.leg_controller import LegController
from hexapod_compliance.locomotion.body import geometry_for, joint_names
from hexapod_compliance.nodes import topics
from hexapod_compliance.nodes.messages import (
    diagnostic_status, diagnostics_timer, joint_command_message, joint_positions, node_seconds,
    on_clock_jumping_back, stamp_seconds, wrench_array)
from hexapod_compliance.nodes.parameters import (
    declare, declare_legs, LEGS_HELP, ParameterLog, ParameterSpec, validating_callback)
from hexapod_compliance.nodes.rejoin import REJOIN_AFTER, RejoinWatch
from hexapod_compliance.nodes.runner import run
from hexapod_compliance.sensing.guard import is_fresh
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64MultiArray, MultiArrayDimension

CYCLE_SILENCE_S = 2.0
"""Wall time (s) without a control timer tick after which the legs are reported not cycling.

A CI run's controller stood for over 10 s after a killed peer, its simulated clock still, and
went on saying "tracking"."""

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
        self.last_command = dict.fromkeys(self.legs, None)
        self.status = dict.fromkeys(self.legs, (0, 'waiting for inputs'))
        self.unreachable = dict.fromkeys(self.legs, 0)
        self.held = dict.fromkeys(self.legs, 0)
        self.hold_reported = dict.fromkeys(self.legs, None)
        self.ticked = time.monotonic()          # the control timer's last tick (wall time)
        self.rejoin.subscribe(JointState, topics.JOINT_STATES, self._on_joints, topics.STATE_QOS)
        self.command_publishers, self.state_publishers = {}, {}
        for leg in self.legs:
            def topic(name, leg=leg):
                return topics.leg_topic(leg, name)
            self.rejoin.subscribe(WrenchStamped, topic(topics.FORCE_FILTERED),
                                  lambda m, leg=leg: self._on_force(leg, m), topics.SENSOR_QOS)
            self.create_subscription(Bool, topic(topics.CONTACT),
                                     lambda m, leg=leg: self._store(leg, 'contact', m.data),
                                     topics.SENSOR_QOS)
            self.create_subscription(Bool, topic(topics.STANCE),
                                     lambda m, leg=leg: self._store(leg, 'stance', m.data),
                                     topics.STATE_QOS)
            self.rejoin.subscribe(PointStamped, topic(topics.FOOT_REFERENCE),
                                  lambda m, leg=leg: self._on_reference(leg, m), topics.STATE_QOS)
            self.create_subscription(
                WrenchStamped, topic(topics.FORCE_REFERENCE),
                lambda m, leg=leg: self._store(leg, 'desired_force', m.wrench.force.z),
                topics.STATE_QOS)
            self.command_publishers[leg] = self.create_publisher(
                JointState, topic(topics.JOINT_COMMAND), topics.COMMAND_QOS)
            self.state_publishers[leg] = self.create_publisher(
                Float64MultiArray, topic(topics.IMPEDANCE_STATE), topics.STATE_QOS)
        self.diagnostics_publisher = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS,
                                                           topics.STATE_QOS)
        self.state_message = Float64MultiArray()
        self.state_message.layout.dim = [MultiArrayDimension(
            label=' '.join(STATE_LABELS), size=len(STATE_LABELS), stride=len(STATE_LABELS))]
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

    def _on_reference(self, leg, message):
        """
        Store a foot reference; its age counts from when it was sent, if that was earlier.

        Sent: its stamp (0: unstamped, its arrival). A controller that takes its queue in late
        (starved on a loaded machine) would otherwise count a dead gait's last references
        fresh from then (a killed ``gait_generator`` was seen only 1.0 s after, its timeout
        0.5 s).
        """
        self._store(leg, 'reference', np.array([message.point.x, message.point.y,
                                                message.point.z]))
        sent = stamp_seconds(message.header.stamp)
        if sent > 0.0:
            times = self.inputs[leg].times
            times['reference'] = min(times['reference'], sent)

    def _on_force(self, leg, message):
        self._store(leg, 'wrench', wrench_array(message))
        self.inputs[leg].wrench_stamp = message.header.stamp
        if self.trigger == 'force':
            self._cycle(leg, self.now())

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
        now = self.now()
        for leg in self.legs:
            self._cycle(leg, now)

    def _watch(self):
        """Hold and report the legs whose inputs went stale (``trigger: force``)."""
        self.ticked = time.monotonic()
        now = self.now()
        for leg in self.legs:
            if self._stale(leg, now) is not None:
                self._cycle(leg, now)

    def _cycle(self, leg, now):
        reason = self._stale(leg, now)
        if reason is not None:
            began = not self.status[leg][1].startswith('holding')
            self.status[leg] = (1 if self.last_command[leg] is None else 2,
                                f'holding: {reason}')
            self.held[leg] += 1
            self.hold_reported[leg] = self.hold_reported[leg] or self.status[leg]
            if self.last_command[leg] is not None:
                self.command_publishers[leg].publish(self.last_command[leg])
            if began:                              # reported now, not in up to 0.25 s
                self._publish_diagnostics()
            return
        inputs = self.inputs[leg]
        try:
            command = self.controllers[leg].update(
                self.joints[leg], inputs.wrench, inputs.contact, inputs.stance,
                inputs.reference, inputs.desired_force, self.dt)
        except ValueError as error:
            self.status[leg] = (2, f'holding: {error}')
            return
        if not command.reachable:
            self.unreachable[leg] += 1
        self.status[leg] = (0 if command.reachable else 1,
                            'tracking' if command.reachable else
                            f'foot target out of reach by {command.position_error:.4f} m')
        # Stamped with the force sample it answers, so its latency can be measured.
        message = joint_command_message(inputs.wrench_stamp, joint_names(leg), command.joints)
        self.last_command[leg] = message
        self.command_publishers[leg].publish(message)
        self.state_message.data = [float(v) for v in self.controllers[leg].tracking.state()]
        self.state_publishers[leg].publish(self.state_message)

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
        array.status.append(self.parameter_log.status())
        array.status.append(self.rejoin.status())
        self.diagnostics_publisher.publish(array)


def main(args=None):
    """Run the ``impedance_controller`` node."""
    run(ImpedanceControllerNode, STRUCTURAL + [LEGS_HELP] + TUNABLE + [REJOIN_AFTER], args)


if __name__ == '__main__':
    main()
