# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
``body_accommodation``: body velocity from the force error (hexapod paper eq. 5 and 6).

``source: feet``: eq. 5, ``V_p = G_f (F - F_p)`` on the sum of every leg's
``/feet/force/filtered`` (:class:`~hexapod_compliance.control.accommodation.Accommodation`).

``source: tool``: the insertion of the body's tube
(:class:`~hexapod_compliance.control.insertion.InsertionController`) on ``/tool/wrench``, with
the law ``law`` (``normal_tangent``: eq. 6; ``linear``: eq. 5) selectable at run time. It moves
the body only between ``/insertion/start`` and its end (done, or aborted by
``/insertion/abort``, a force above ``max_force_n``, lost contact or a tool force older than
``force_lost_s``); its travel along the tube's axis comes from ``/body/odom`` when that is
fresh, otherwise from the velocity it commanded. An insertion is held while its tool force is
older than ``force_timeout_s`` (a sensor pause, or a graph that fell behind on a loaded
machine), and while the operator is gone (``/operator/heartbeat`` heard, then silent for
``operator_timeout_s``: the station stopped, or its link is down): the body stands where it
is, keeping its contact; a back-off goes on
(:class:`~hexapod_compliance.control.insertion.InsertionController`); it resumes when the force
or the heartbeat returns. Publishes its phase on ``/insertion/phase`` and ``/insertion/state``
(F_n, contact, F_p, phase: what an insertion is judged on from a bag) every cycle, and every
0.25 s on ``/diagnostics`` (WARN once aborted).

Publishes ``/body/accommodation`` at ``rate_hz``, zero when the force is older than
``force_timeout_s``; every speed is limited to ``max_speed_mps`` whatever the operator sends.
"""

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped, WrenchStamped
from hexapod_compliance import names
from hexapod_compliance.control.accommodation import Accommodation
from hexapod_compliance.control.insertion import (
    axial_position, InsertionController, InsertionParameters, LAWS, Phase)
from hexapod_compliance.freshness import is_fresh, OPERATOR_TIMEOUT_S
from hexapod_compliance.locomotion.body import geometry_for
from hexapod_compliance.nodes import topics
from hexapod_compliance.nodes.messages import (
    diagnostic_status, diagnostics_timer, node_seconds, on_clock_jumping_back, watch_operator,
    WholeRobotReader, wrench_array)
from hexapod_compliance.nodes.parameters import (
    declare, declare_legs, LEGS_HELP, ParameterLog, ParameterSpec)
from hexapod_compliance.nodes.rejoin import REJOIN_AFTER, RejoinWatch
from hexapod_compliance.nodes.runner import run
from hexapod_compliance.robot_messages import feet_wrenches
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import MultiDOFJointState
from std_msgs.msg import Bool, Float64MultiArray, MultiArrayDimension, String
from std_srvs.srv import Trigger

_INSERTION = InsertionParameters()
STRUCTURAL = [
    ParameterSpec('robot', 'rig', 'Robot', choices=('rig', 'hexapod'), read_only=True),
    ParameterSpec('source', 'feet', 'Force measured: the tool sensor (insertion) or the sum of '
                  'the feet (eq. 5)', choices=('tool', 'feet'), read_only=True),
    ParameterSpec('rate_hz', 50.0, 'Publishing rate, Hz', 1.0, 1000.0, read_only=True),
]
TUNABLE = [
    ParameterSpec('gains', [0.0, 0.0, 0.0], 'Diagonal of G_f along x, y, z of eq. 5, (m/s)/N'),
    ParameterSpec('programmed_force', [0.0, 0.0, 0.0], 'Programmed force F_p of eq. 5 along x, '
                  'y, z, N'),
    ParameterSpec.of(InsertionParameters, 'max_speed_mps', 'Limit of the accommodation speed, '
                     'm/s'),
    ParameterSpec('force_timeout_s', 0.2, 'Force older than this: zero velocity (an insertion '
                  'is held)', 0.01, 10.0),
    ParameterSpec('force_lost_s', 1.0, 'Tool force older than this aborts a running '
                  'insertion (above force_timeout_s)', 0.02, 60.0),
    ParameterSpec('operator_timeout_s', OPERATOR_TIMEOUT_S, 'The operator is gone when its '
                  'heartbeat, once heard, is older than this: an insertion holds, s', 0.05,
                  60.0),
    ParameterSpec('law', _INSERTION.law, 'Insertion law: normal_tangent (eq. 6) or linear '
                  '(eq. 5)', choices=LAWS),
    ParameterSpec.of(InsertionParameters, 'normal_force_n', 'Programmed normal force F_p of eq. '
                     '6, N'),
    ParameterSpec.of(InsertionParameters, 'normal_gain_mps_per_n', 'lambda of eq. 6, (m/s)/N'),
    ParameterSpec.of(InsertionParameters, 'contour_speed_mps', 'V_tau of eq. 6, m/s'),
    ParameterSpec.of(InsertionParameters, 'friction_coefficient', 'Tube-funnel friction '
                     'estimate: n of eq. 6 is f turned back by atan(mu) (0: n = f/|f|)'),
    ParameterSpec.of(InsertionParameters, 'contact_force_n', 'Tool force that counts as '
                     'contact, N'),
    ParameterSpec.of(InsertionParameters, 'entry_axial_ratio', "In the bore when the force's "
                     'axial part stays below this fraction of it'),
    ParameterSpec.of(InsertionParameters, 'entry_dwell_s', 'How long such contacts must add up '
                     'to, s'),
    ParameterSpec.of(InsertionParameters, 'entry_gain_mps_per_n', 'Centring gain in the bore '
                     '(eq. 5 across the axis), (m/s)/N'),
    ParameterSpec.of(InsertionParameters, 'insert_speed_mps', 'Speed along the axis in the '
                     'bore, m/s'),
    ParameterSpec.of(InsertionParameters, 'insertion_depth_m', 'Travel in the bore that '
                     'completes the insertion, m'),
    ParameterSpec.of(InsertionParameters, 'max_force_n', 'Tool force that aborts, N'),
    ParameterSpec.of(InsertionParameters, 'contact_timeout_s', 'Contact lost on the funnel for '
                     'longer than this aborts, s'),
    ParameterSpec.of(InsertionParameters, 'max_travel_m', 'Travel without entering the bore '
                     'that aborts, m'),
    ParameterSpec.of(InsertionParameters, 'backoff_distance_m', 'How far an abort backs off '
                     'along the axis, m'),
    ParameterSpec.of(InsertionParameters, 'backoff_speed_mps', 'Speed of the back-off, m/s'),
]
ODOM_TIMEOUT_S = 0.5
"""A body pose older than this is not used: the travel is counted from the commands."""


class BodyAccommodationNode(Node):
    """The ``body_accommodation`` node (see module docstring)."""

    NAME = 'body_accommodation'
    PARAMETERS = STRUCTURAL + [LEGS_HELP] + TUNABLE + [REJOIN_AFTER]
    """What ``--help`` and docs/nodes.md list."""

    def __init__(self, **kwargs):
        super().__init__(self.NAME, **kwargs)
        settings = declare(self, STRUCTURAL)
        legs = declare_legs(self, geometry_for(settings['robot']))
        self.values = declare(self, TUNABLE)
        self.law = Accommodation(self.values['gains'], self.values['programmed_force'],
                                 self.values['max_speed_mps'])
        self.insertion = InsertionController(InsertionParameters.from_mapping(self.values))
        self.rejoin = RejoinWatch(self)
        self.parameter_log = ParameterLog(self, TUNABLE, self._check, self._apply)
        self.dt = 1.0 / settings['rate_hz']
        self.tool = settings['source'] == 'tool'
        self.forces = {}
        self.odom = None
        if self.tool:
            self.rejoin.subscribe(WrenchStamped, names.TOOL_WRENCH,
                                  lambda m: self._store('tool', m), topics.SENSOR_QOS)
            self.create_subscription(Odometry, names.BODY_ODOM, self._on_odom,
                                     topics.STATE_QOS)
        else:
            self.whole_robot = WholeRobotReader(self, legs)
            self.rejoin.subscribe(MultiDOFJointState, names.FORCE_FILTERED, self._on_feet,
                                  topics.SENSOR_QOS)
        self.sources = ['tool'] if self.tool else legs
        self.publisher = self.create_publisher(TwistStamped, names.BODY_ACCOMMODATION,
                                               topics.COMMAND_QOS)
        self.phase_publisher = self.create_publisher(String, names.INSERTION_PHASE,
                                                     topics.STATE_QOS)
        self.state_publisher = self.create_publisher(Float64MultiArray, names.INSERTION_STATE,
                                                     topics.STATE_QOS)
        labels = names.INSERTION_STATE_LABELS
        self.state_message = Float64MultiArray()
        self.state_message.layout.dim = [MultiArrayDimension(
            label=' '.join(labels), size=len(labels), stride=len(labels))]
        self.diagnostics_publisher = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS,
                                                           topics.STATE_QOS)
        self.create_service(Trigger, names.INSERTION_START_SERVICE, self._on_start)
        self.create_service(Trigger, names.INSERTION_ABORT_SERVICE, self._on_abort)
        self.create_subscription(Bool, names.EMERGENCY_STOPPED, self._on_emergency_stop,
                                 topics.LATCHED_QOS)
        self.operator = watch_operator(self, self.values['operator_timeout_s'])
        self.status = None
        self.create_timer(self.dt, self._publish)
        diagnostics_timer(self, self._publish_diagnostics)
        self.jump_handle = on_clock_jumping_back(self, self._shift_arrivals)

    @staticmethod
    def check_values(values, robot):
        """Raise ValueError when the tunable ``values`` make no valid accommodation."""
        Accommodation(values['gains'], values['programmed_force'], values['max_speed_mps'])
        InsertionParameters.from_mapping(values).validated()
        if values['force_lost_s'] <= values['force_timeout_s']:
            raise ValueError(f"force_lost_s ({values['force_lost_s']} s) must exceed "
                             f"force_timeout_s ({values['force_timeout_s']} s): a stale force "
                             'holds an insertion before a lost one aborts it')

    def _check(self, changes):
        self.check_values({**self.values, **changes}, None)

    def _apply(self, changes):
        merged = {**self.values, **changes}
        self.law = Accommodation(merged['gains'], merged['programmed_force'],
                                 merged['max_speed_mps'])
        self.insertion.configure(**InsertionParameters.from_mapping(merged).__dict__)
        self.values = merged
        self.operator.after_s = merged['operator_timeout_s']

    def _shift_arrivals(self, delta_s):
        self.forces = {source: (seen + delta_s, force)
                       for source, (seen, force) in self.forces.items()}
        if self.odom is not None:
            self.odom = (self.odom[0] + delta_s, self.odom[1])
        self.operator.shift(delta_s)

    def _store(self, source, message):
        self._store_force(source, wrench_array(message)[:3])

    def _store_force(self, source, force):
        if np.all(np.isfinite(force)):               # a bad reading counts as none
            self.forces[source] = (node_seconds(self), force)

    def _on_feet(self, message):
        for leg, wrench in self.whole_robot.read(feet_wrenches, message).items():
            self._store_force(leg, wrench[:3])

    def _on_odom(self, message):
        pose = message.pose.pose
        position = (pose.position.x, pose.position.y, pose.position.z)
        quaternion = (pose.orientation.x, pose.orientation.y, pose.orientation.z,
                      pose.orientation.w)
        if np.all(np.isfinite(position)) and np.all(np.isfinite(quaternion)):
            self.odom = (node_seconds(self), axial_position(position, quaternion))

    def _stale_tool_force_s(self, seconds):
        """Return the tool force's age (s) once older than ``force_timeout_s`` (inf: none yet)."""
        if self._fresh_forces(seconds):
            return None
        return seconds - self.forces['tool'][0] if 'tool' in self.forces else float('inf')

    def _fresh_forces(self, seconds):
        return [force for stamp, force in self.forces.values()
                if is_fresh(stamp, seconds, self.values['force_timeout_s'])]

    def _on_start(self, _request, response):
        if not self.tool:
            response.success, response.message = False, 'an insertion needs source: tool'
        elif not self._fresh_forces(node_seconds(self)):
            response.success, response.message = False, 'no fresh /tool/wrench'
        else:
            try:
                self.insertion.start()
                response.success, response.message = True, f'inserting ({self.values["law"]})'
            except ValueError as error:
                response.success, response.message = False, str(error)
        self.get_logger().info(f'/insertion/start: {response.message}')
        return response

    def _on_abort(self, _request, response):
        response.success = self.insertion.abort('asked')
        response.message = f'aborted: {self.insertion.reason}' if response.success else \
            f'no insertion running ({self.insertion.phase.value})'
        self.get_logger().info(f'/insertion/abort: {response.message}')
        return response

    def _on_emergency_stop(self, message):
        """Abort a running insertion where it is: no back-off, nothing resumes on enable."""
        if message.data and self.insertion.abort('emergency stop', back_off=False):
            self.get_logger().warning(f'insertion aborted: {self.insertion.reason}')

    def _velocity(self, seconds):
        fresh = self._fresh_forces(seconds)
        if not self.tool:
            return self.law.velocity(np.sum(fresh, axis=0)) if len(fresh) == len(self.sources) \
                else np.zeros(3)
        if not self.insertion.phase.active:
            return np.zeros(3)
        stale_s = self._stale_tool_force_s(seconds)
        if stale_s is not None and stale_s >= self.values['force_lost_s'] and \
                self.insertion.abort(f'the tool force is stale ({stale_s:.1f} s old)'):
            self.get_logger().warning(f'insertion aborted: {self.insertion.reason}')
        position = self.odom[1] if self.odom is not None and \
            is_fresh(self.odom[0], seconds, ODOM_TIMEOUT_S) else None
        phase = self.insertion.phase
        held = stale_s is not None or self.operator.silent_for('operator', seconds) is not None
        known = fresh[0] if fresh else self.forces.get('tool', (None, np.zeros(3)))[1]
        self.status = self.insertion.update(self.dt, known, position, hold=held)
        if self.status.phase is not phase and self.status.phase is not Phase.BACKING_OFF:
            self.get_logger().info(f'insertion: {self.status.phase.value} '
                                   f'({self.status.reason})')
        return self.status.velocity

    def _publish(self):
        now = self.get_clock().now()
        velocity = self._velocity(node_seconds(self))
        message = TwistStamped()
        message.header.stamp = now.to_msg()
        message.header.frame_id = 'base_link'
        message.twist.linear.x, message.twist.linear.y, message.twist.linear.z = \
            (float(v) for v in velocity)
        self.publisher.publish(message)
        if self.tool:
            phase = self.insertion.phase
            self.phase_publisher.publish(String(data=phase.value))
            status = self.status if phase.active and self.status is not None else None
            self.state_message.data = [
                status.normal_force if status else 0.0, float(bool(status and status.in_contact)),
                self.insertion.parameters.normal_force_n, float(phase.index)]
            self.state_publisher.publish(self.state_message)

    def _publish_diagnostics(self):
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        if self.tool:
            phase = self.insertion.phase
            message = f'{phase.value}: {self.insertion.reason}'
            seconds = node_seconds(self)
            gone = self.operator.silent_for('operator', seconds)
            stale_s = self._stale_tool_force_s(seconds)
            held_by_force = stale_s is not None and phase.inserting
            if gone is not None and phase.inserting:
                message += f'; held, the operator is gone (no heartbeat for {gone:.1f} s)'
            if held_by_force:
                message += f'; held, the tool force is {stale_s:.2f} s old'
            level = 1 if phase in (Phase.BACKING_OFF, Phase.ABORTED) or gone is not None or \
                held_by_force else 0
            normal_force = self.status.normal_force if self.status is not None else 0.0
            array.status.append(diagnostic_status(
                level, 'body_accommodation: insertion', message, 'tool',
                {'law': self.values['law'], 'normal_force_n': f'{normal_force:.2f}',
                 'operator': 'gone' if gone is not None else 'present'
                 if 'operator' in self.operator.last_heard else 'not heard'}))
        elif self.whole_robot.status() is not None:
            array.status.append(self.whole_robot.status())
        array.status.append(self.parameter_log.status())
        array.status.append(self.rejoin.status())
        self.diagnostics_publisher.publish(array)


def main(args=None):
    """Run the ``body_accommodation`` node."""
    run(BodyAccommodationNode, args)


if __name__ == '__main__':
    main()
