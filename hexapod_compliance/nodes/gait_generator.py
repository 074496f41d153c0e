# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
``gait_generator``: stance, swing, foot references and desired foot forces of every leg.

The body velocity is ``/cmd_vel`` plus ``/body/accommodation`` (each ignored when older than
``velocity_timeout_s``; ``/cmd_vel`` followed at ``max_accel_mps2`` and ``max_yaw_accel``, so a
jump or a drop of it does not jerk the body), plus the gait's nominal forward speed once it
walks; it is limited to ``max_speed_mps`` and ``max_yaw_rate`` here, and by the gait to the
speed at which the support feet travel one stride in a stance (``stride_m / (duty_factor
cycle_s)``: faster, the feet leave the legs' reach; ``/diagnostics`` has both, ``commanded_mps``
and the walked ``body_velocity_mps``).
Contact and the force in the transfer direction come
from the filtered foot forces; the body height, attitude and yaw (for the heading hold,
``heading_gain_per_s``) from ``/body/odom``; with ``tool_load`` the feet also take over the
wrench the tool's sensor measures (``/tool/wrench``). Publishes, at ``control_rate_hz`` (``trigger:
timer``, the default) or once per cycle of the filtered force samples (``trigger: force``: when
every leg's has come; stamped with the last of them), ``/feet/reference`` (every foot's
reference position and the distributed force on it, base_link axes: the controllers track its
z; one message for all legs) and ``/<leg>/stance`` (on change), and every 0.25 s on
``/diagnostics`` the support: polygon margin, whether the body's wrench could be balanced inside
the friction cones, and the speed scale (WARN when slowed, waiting for landing feet, or
unbalanced). While a leg does not follow (its row of
``/impedance/state`` older than ``controller_timeout_s``: its controller holds or is gone) or
``/emergency_stopped`` is set, the gait pauses: the same references and forces go out and the gait
does not advance, so the leg finds its reference where it left it (``gait_generator: pause``). The
command sum, the limits and the pause are
:class:`~hexapod_compliance.locomotion.gait_cycle.GaitCycle`, as in the lockstep run; the gait
itself is :class:`~hexapod_compliance.locomotion.gait.GaitGenerator`; the feet (forward kinematics
of ``/joint_states``) and the filtered normal forces feed its load-sinkage fit. ``gait_generator:
operator`` in ``/diagnostics`` says WARN when the operator's station is gone
(``/operator/heartbeat`` heard, then silent for ``operator_timeout_s``).
"""

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist, TwistStamped, WrenchStamped
from hexapod_compliance import names
from hexapod_compliance.control.leg_cycle import SENSOR_TIMEOUT_S
from hexapod_compliance.frames import roll_pitch_yaw, tool_wrench_on_body
from hexapod_compliance.freshness import is_fresh, OPERATOR_TIMEOUT_S
from hexapod_compliance.locomotion.body import geometry_for, joint_names
from hexapod_compliance.locomotion.gait import (
    GAIT_FIELDS, GaitGenerator, GaitInputs, GaitParameters, PHASE_OFFSETS)
from hexapod_compliance.locomotion.gait_cycle import (
    CONTROLLER_TIMEOUT_S, GaitCycle, MAX_ACCEL_MPS2, MAX_SPEED_MPS, MAX_YAW_ACCEL, MAX_YAW_RATE,
    VELOCITY_TIMEOUT_S)
from hexapod_compliance.nodes import topics
from hexapod_compliance.nodes.messages import (
    ChangeOrRepeat, diagnostic_status, diagnostics_timer, feet_reference_message, joint_positions,
    NewCounts, node_seconds, on_clock_jumping_back, watch_operator, WholeRobotReader,
    wrench_array)
from hexapod_compliance.nodes.parameters import (
    declare, declare_legs, LEGS_HELP, ParameterLog, ParameterSpec, TRIGGERS)
from hexapod_compliance.nodes.rejoin import REJOIN_AFTER, RejoinWatch
from hexapod_compliance.nodes.runner import run
from hexapod_compliance.robot_messages import feet_wrenches, impedance_rows
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState, MultiDOFJointState
from std_msgs.msg import Bool, Float64MultiArray

_GAIT = GaitParameters()
STRUCTURAL = [
    ParameterSpec('robot', 'rig', 'Robot whose legs are planned', choices=('rig', 'hexapod'),
                  read_only=True),
    ParameterSpec('control_rate_hz', 100.0, 'Planning rate, Hz (with trigger force: the rate of '
                  'the force samples)', 10.0, 2000.0, read_only=True),
    ParameterSpec('trigger', 'timer', 'Plan on a timer at control_rate_hz, or once for each '
                  "cycle of the filtered force samples (force: when every leg's has come; the "
                  "timer then plans while none came for the controllers' sensor timeout, 0.1 s)",
                  choices=TRIGGERS, read_only=True),
    ParameterSpec('tool_load', False, "The feet also take over the tool's measured wrench "
                  '(/tool/wrench, dropped when older than velocity_timeout_s)', read_only=True),
]
TUNABLE = [
    ParameterSpec('gait', _GAIT.gait, 'Gait: phase offsets of the legs',
                  choices=tuple(sorted(PHASE_OFFSETS))),
    ParameterSpec('walking', False, 'Step with the nominal forward speed (otherwise stand or '
                  'follow /cmd_vel)'),
    ParameterSpec.of(GaitParameters, 'cycle_s', 'Gait cycle time, s'),
    ParameterSpec.of(GaitParameters, 'duty_factor', 'Fraction of the cycle in stance'),
    ParameterSpec.of(GaitParameters, 'stride_m', 'Stride length, m'),
    ParameterSpec.of(GaitParameters, 'body_height_m', 'Mount-to-foot distance in stance, m'),
    ParameterSpec.of(GaitParameters, 'clearance_m', 'Swing foot clearance, m'),
    ParameterSpec.of(GaitParameters, 'swing_lift_fraction', 'Fraction of the swing at each end '
                     'spent rising or landing without moving on'),
    ParameterSpec.of(GaitParameters, 'load_ramp_s', 'Load ramp at touchdown and lift-off, s'),
    ParameterSpec.of(GaitParameters, 'touchdown_force_n', 'Least desired force of a foot during '
                     'its touchdown ramp, N'),
    ParameterSpec.of(GaitParameters, 'search_depth_m', 'How far a foot searches below the '
                     'planned ground, m'),
    ParameterSpec.of(GaitParameters, 'search_speed_mps', 'Downward search speed, m/s'),
    ParameterSpec.of(GaitParameters, 'obstacle_force_n', 'Force against the swing that stops '
                     'the foot, N'),
    ParameterSpec.of(GaitParameters, 'obstacle_lift_speed_mps', 'Speed at which a stopped swing '
                     'foot rises over the obstacle, m/s'),
    ParameterSpec.of(GaitParameters, 'body_weight_n', 'Body weight the stance legs carry, N'),
    ParameterSpec.of(GaitParameters, 'height_gain_n_per_m', 'Body height gain, N/m'),
    ParameterSpec.of(GaitParameters, 'height_damping_n_s_per_m', 'Body height damping, N s/m'),
    ParameterSpec.of(GaitParameters, 'attitude_gain_nm_per_rad', 'Body attitude gain of the '
                     'force distribution, N m/rad'),
    ParameterSpec.of(GaitParameters, 'attitude_damping_nm_s_per_rad', 'Body attitude damping, N '
                     'm s/rad'),
    ParameterSpec.of(GaitParameters, 'attitude_integral_nm_per_rad_s', 'Body attitude integral '
                     'gain, N m/(rad s)'),
    ParameterSpec.of(GaitParameters, 'attitude_integral_limit_nm', 'Largest moment of the '
                     'attitude integral, N m'),
    ParameterSpec.of(GaitParameters, 'friction_coefficient', 'Friction cone of the force '
                     "distribution (below the ground's)"),
    ParameterSpec.of(GaitParameters, 'max_leg_force_n', 'Largest normal force asked of a leg, N'),
    ParameterSpec.of(GaitParameters, 'support_margin_m', 'Support polygon margin below which '
                     'the gait slows down, m'),
    ParameterSpec.of(GaitParameters, 'sinkage_forgetting', 'Per-cycle forgetting of the '
                     'load-sinkage fit'),
    ParameterSpec.of(GaitParameters, 'max_sinkage_m', 'Largest sinkage compensated, m (0: none)'),
    ParameterSpec.of(GaitParameters, 'max_height_offset_m', 'How far vertical velocity commands '
                     '(and the gait, down to a foot out of reach) may raise or lower the body '
                     'from body_height_m, m'),
    ParameterSpec.of(GaitParameters, 'heading_gain_per_s', 'Heading hold: yaw rate per radian '
                     'of yaw error from /body/odom, 1/s (0: off)'),
    ParameterSpec('velocity_timeout_s', VELOCITY_TIMEOUT_S, 'Velocity commands older than this '
                  'are dropped', 0.01, 10.0),
    ParameterSpec('operator_timeout_s', OPERATOR_TIMEOUT_S, "The operator's station is reported "
                  'gone when its heartbeat, once heard, is older than this, s', 0.05, 60.0),
    ParameterSpec('controller_timeout_s', CONTROLLER_TIMEOUT_S, 'A leg whose last row on '
                  '/impedance/state is older than this (its controller holds or is gone) is not '
                  'following: the gait pauses, every reference and force held, until it follows '
                  'again, s', 0.01, 10.0),
    ParameterSpec('max_speed_mps', MAX_SPEED_MPS, 'Largest body speed, m/s (the gait also keeps '
                  'it to stride_m / (duty_factor cycle_s), a stride per stance)', 0.0, 1.0),
    ParameterSpec('max_yaw_rate', MAX_YAW_RATE, 'Largest body yaw rate, rad/s', 0.0, 3.0),
    ParameterSpec('max_accel_mps2', MAX_ACCEL_MPS2, "How fast the body's velocity follows a "
                  'change of /cmd_vel (a new command, a dropped one), m/s^2', 0.001, 10.0),
    ParameterSpec('max_yaw_accel', MAX_YAW_ACCEL, "How fast the body's yaw rate follows a "
                  'change of /cmd_vel, rad/s^2', 0.001, 30.0),
]


class GaitGeneratorNode(Node):
    """The ``gait_generator`` node (see module docstring)."""

    NAME = 'gait_generator'
    PARAMETERS = STRUCTURAL + [LEGS_HELP] + TUNABLE + [REJOIN_AFTER]
    """What ``--help`` and docs/nodes.md list."""

    def __init__(self, **kwargs):
        super().__init__(self.NAME, **kwargs)
        settings = declare(self, STRUCTURAL)
        self.geometry = geometry_for(settings['robot'])
        self.legs = declare_legs(self, self.geometry)
        if set(self.legs) != set(self.geometry.leg_names):
            raise ValueError('the gait plans every leg of the robot together')
        self.values = declare(self, TUNABLE)
        self.gait = GaitGenerator(self.geometry, GaitParameters.from_mapping(self.values))
        self.cycle = GaitCycle(self.gait, self.values)
        self.rejoin = RejoinWatch(self)
        self.parameter_log = ParameterLog(self, TUNABLE, self._check, self._apply)
        self.dt = 1.0 / settings['control_rate_hz']
        self.trigger = settings['trigger']
        self.sampled = None          # the node's time of the last force cycle planned on
        self.unplanned = set()       # legs whose filtered sample came since that plan
        self.fresh_sources = set()              # of the velocities, at the last cycle
        self.reported_refusals = NewCounts()
        self.contacts = {}
        self.transfer_forces = dict.fromkeys(self.legs, 0.0)
        self.normal_forces = dict.fromkeys(self.legs, 0.0)
        self.feet = {}
        self.height = None
        self.attitude = (0.0, 0.0, 0.0, 0.0)
        self.yaw = None
        self.create_subscription(Twist, names.CMD_VEL,
                                 lambda m: self._store_velocity('cmd_vel', m),
                                 topics.COMMAND_QOS)
        self.create_subscription(TwistStamped, names.BODY_ACCOMMODATION,
                                 lambda m: self._store_velocity('accommodation', m.twist),
                                 topics.COMMAND_QOS)
        self.create_subscription(Odometry, names.BODY_ODOM, self._on_odom, topics.STATE_QOS)
        self.tool_wrench = None
        if settings['tool_load']:
            self.create_subscription(WrenchStamped, names.TOOL_WRENCH, self._on_tool,
                                     topics.SENSOR_QOS)
        self.rejoin.subscribe(JointState, names.JOINT_STATES, self._on_joints, topics.SENSOR_QOS)
        self.reported_pauses = NewCounts()
        self.create_subscription(Bool, names.EMERGENCY_STOPPED,
                                 lambda m: setattr(self.cycle, 'emergency_stopped', m.data),
                                 topics.LATCHED_QOS)
        self.whole_robot = WholeRobotReader(self, self.legs)
        self.rejoin.subscribe(Float64MultiArray, names.IMPEDANCE_STATE, self._on_states,
                              topics.STATE_QOS)
        self.rejoin.subscribe(MultiDOFJointState, names.FORCE_FILTERED, self._on_forces,
                              topics.SENSOR_QOS)
        for leg in self.legs:
            self.create_subscription(Bool, names.leg_topic(leg, names.CONTACT),
                                     lambda m, leg=leg: self.contacts.__setitem__(leg, m.data),
                                     topics.SENSOR_QOS)
        self.reference_publisher = self.create_publisher(
            MultiDOFJointState, names.FOOT_REFERENCES, topics.STATE_QOS)
        self.stance_publishers = {
            leg: self.create_publisher(Bool, names.leg_topic(leg, names.STANCE),
                                       topics.STATE_QOS) for leg in self.legs}
        self.stance_due = {leg: ChangeOrRepeat() for leg in self.legs}
        self.diagnostics_publisher = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS,
                                                           topics.STATE_QOS)
        self.operator = watch_operator(self, self.values['operator_timeout_s'])
        self.create_timer(self.dt, self._plan if self.trigger == 'timer' else self._watch)
        diagnostics_timer(self, self._publish_diagnostics)
        self.jump_handle = on_clock_jumping_back(self, self._shift_arrivals)

    @staticmethod
    def check_values(values, robot):
        """Raise ValueError when the tunable ``values`` make no valid gait of ``robot``."""
        GaitParameters.from_mapping(values).validated(geometry_for(robot).leg_names)

    def _check(self, changes):
        self.check_values({**self.values, **changes}, self.geometry.robot)

    def _apply(self, changes):
        merged = {**self.values, **changes}
        gait_changes = {k: v for k, v in changes.items() if k in GAIT_FIELDS}
        if gait_changes:
            self.gait.configure(**gait_changes)
        self.values = merged
        self.cycle.configure(merged)
        self.operator.after_s = merged['operator_timeout_s']

    def now(self):
        """Return the node's time (s): simulated time under ``use_sim_time``."""
        return node_seconds(self)

    def _shift_arrivals(self, delta_s):
        self.cycle.shift(delta_s)
        if self.sampled is not None:
            self.sampled += delta_s
        self.operator.shift(delta_s)
        if self.tool_wrench is not None:
            self.tool_wrench = (self.tool_wrench[0] + delta_s, self.tool_wrench[1])

    def _store_velocity(self, source, twist):
        self.cycle.commands.offer(source, (twist.linear.x, twist.linear.y, twist.linear.z,
                                           twist.angular.z), self.now())

    def _on_states(self, message):
        now = self.now()
        for leg in self.whole_robot.read(impedance_rows, message):
            self.cycle.followed(leg, now)

    def _on_forces(self, message):
        wrenches = self.whole_robot.read(feet_wrenches, message)
        for leg, wrench in wrenches.items():
            if np.isfinite(wrench[0]) and np.isfinite(wrench[2]):
                self.transfer_forces[leg] = float(wrench[0])
                self.normal_forces[leg] = float(wrench[2])
        if self.trigger == 'force':
            self.unplanned.update(wrenches)          # the legs' filters may send them apart
            if self.unplanned.issuperset(self.legs):
                self.sampled, self.unplanned = self.now(), set()
                self._plan(message.header.stamp)

    def _on_tool(self, message):
        wrench = wrench_array(message)
        if np.all(np.isfinite(wrench)):
            self.tool_wrench = (self.now(), tool_wrench_on_body(wrench))

    def _tool_load(self, now):
        """Return the tool's fresh wrench on the body, or None."""
        if self.tool_wrench is None or not is_fresh(self.tool_wrench[0], now,
                                                    self.values['velocity_timeout_s']):
            return None
        return self.tool_wrench[1]

    def _on_joints(self, message):
        for leg in self.legs:
            joints = joint_positions(message, joint_names(leg))
            if np.all(np.isfinite(joints)):
                self.feet[leg] = self.geometry.leg(leg).foot_in_body(joints)

    def _on_odom(self, message):
        pose, twist = message.pose.pose, message.twist.twist
        q = pose.orientation
        roll, pitch, yaw = roll_pitch_yaw((q.x, q.y, q.z, q.w))
        values = (pose.position.z, twist.linear.z, roll, pitch, twist.angular.x,
                  twist.angular.y, yaw)
        if not all(np.isfinite(values)):
            return                                   # keep the last good pose
        self.height = values[:2]
        self.attitude = values[2:6]
        self.yaw = yaw

    def _publish_diagnostics(self):
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        array.status.append(self._commands_status())
        array.status.append(self._operator_status())
        array.status.append(self._pause_status())
        if self.values['walking'] and not self.gait.started:
            down = ', '.join(f'{leg} {"yes" if self.contacts.get(leg) else "no"}'
                             for leg in self.legs)
            array.status.append(diagnostic_status(
                1, 'gait_generator: start', 'asked to walk, waiting for every foot to stand '
                f'on the ground (contact: {down})', 'body', {
                    'standing_s': f'{self.gait.standing_s():.2f}',
                    'stand_interruptions': self.gait.stand_interruptions}))
        support = self.gait.support
        if support is not None:
            slowed = self.gait.speed_scale < 1.0
            level = 0 if support.balanced and not slowed and not self.gait.waiting else 1
            waiting = 'waiting for the landing feet before a lift-off'
            if self.gait.out_of_reach:
                lowest = self.gait.height_offset <= \
                    -self.gait.parameters.max_height_offset_m + 1e-9
                waiting += (f'; {", ".join(self.gait.out_of_reach)} out of reach of the '
                            'ground, ' + ('the body as low as max_height_offset_m lets it'
                                          if lowest else 'the body comes down to it'))
            message = 'ok' if level == 0 else (
                waiting if self.gait.waiting else
                'support polygon too small: slowed down' if slowed else
                'body wrench not balanced inside the friction cones')
            array.status.append(diagnostic_status(
                level, 'gait_generator: support', message, 'body', {
                    'margin_m': f'{support.margin_m:.4f}', 'balanced': support.balanced,
                    'speed_scale': f'{self.gait.speed_scale:.2f}',
                    'height_offset_m': f'{self.gait.height_offset:.4f}',
                    'residual': ' '.join(f'{v:.2f}' for v in support.residual)}))
        if self.whole_robot.status() is not None:
            array.status.append(self.whole_robot.status())
        array.status.append(self.parameter_log.status())
        array.status.append(self.rejoin.status())
        self.diagnostics_publisher.publish(array)

    def _commands_status(self):
        """Report the velocity commands: the fresh ones, the refusals since the last report."""
        now = self.now()
        commands = self.cycle.commands
        fresh = sorted(commands.fresh(now))
        refused = self.reported_refusals.since_last(commands.refused)
        problems = [f'{count} non-finite velocity commands refused on {source}'
                    for source, count in refused.items()]
        if 'accommodation' in commands.latest and 'accommodation' not in fresh:
            problems.append('the accommodation velocity went stale (body_accommodation down?)')
        operator = commands.latest.get('cmd_vel')
        if operator is not None and 'cmd_vel' not in fresh and np.any(operator[1]):
            problems.append('/cmd_vel stopped mid-command, without a zero (its sender is '
                            'gone?): dropped')
        level, message = (1, '; '.join(problems)) if problems else (0, 'ok')
        commanded, yaw_rate = self.cycle.body_velocity(now)
        return diagnostic_status(level, 'gait_generator: commands', message, 'body', {
            'fresh': ' '.join(fresh) or 'none',
            'commanded_mps': ' '.join(f'{v:.4f}' for v in commanded),
            'body_velocity_mps': ' '.join(f'{v:.4f}' for v in self.gait.velocity),
            'yaw_rate': f'{yaw_rate:.4f}',
            **{f'refused_{source}': count for source, count in commands.refused.items()}})

    def _operator_status(self):
        """Report the operator's station: present, gone (how long), or never heard."""
        gone = self.operator.silent_for('operator', self.now())
        heard = 'operator' in self.operator.last_heard
        level, message = (1, f'the operator is gone: no /operator/heartbeat for {gone:.1f} s '
                             '(its /cmd_vel dropped after velocity_timeout_s)') \
            if gone is not None else (0, 'present' if heard else 'no operator heard')
        return diagnostic_status(level, 'gait_generator: operator', message, 'body', {
            'heartbeat_age_s': f'{self.now() - self.operator.last_heard["operator"]:.2f}'
            if heard else 'never'})

    def _pause_status(self):
        """Report a pause: the current one, or one since the last report (a short hold)."""
        cycle = self.cycle
        new = self.reported_pauses.since_last({'cycles': cycle.paused_cycles}).get('cycles')
        if cycle.pause is not None:
            level, message = 1, f'paused: {cycle.pause}'
        elif new:
            level, message = 1, f'paused for {new} cycles since the last report, walking again'
        else:
            level, message = 0, 'ok'
        return diagnostic_status(level, 'gait_generator: pause', message, 'body', {
            'paused_cycles': cycle.paused_cycles, 'last_reason': cycle.last_pause})

    def _watch(self):
        """
        Plan on the timer while no force cycle came for SENSOR_TIMEOUT_S (``trigger: force``).

        Not sooner: samples that come late on a loaded machine would be planned on twice, by
        the timer and on arrival, and the gait would run ahead; the controllers hold then.
        """
        if not is_fresh(self.sampled, self.now(), SENSOR_TIMEOUT_S):
            self._plan()

    def _plan(self, stamp=None):
        """Plan every leg; the references stamped ``stamp`` (the samples planned on), else now."""
        if self.height is None or len(self.feet) < len(self.legs) or \
                len(self.contacts) < len(self.legs):
            return       # no body height, feet or contacts yet: nothing to plan or start from
        now = self.now()
        fresh = set(self.cycle.commands.fresh(now))
        if self.fresh_sources - fresh:          # a velocity went stale: reported now
            self._publish_diagnostics()
        self.fresh_sources = fresh
        plans = self.cycle.step(now, self.dt, GaitInputs(
            contacts=self.contacts, transfer_forces=self.transfer_forces,
            height=self.height[0], height_rate=self.height[1], attitude=self.attitude,
            feet=self.feet, normal_forces=self.normal_forces, yaw=self.yaw,
            external_wrench=self._tool_load(now)))
        if plans is not None:
            self._publish_plans(plans, stamp)    # paused: the same references and forces

    def _publish_plans(self, plans, stamp=None):
        """Publish every leg's reference and force (one message), and its stance on change."""
        now = self.get_clock().now()
        stamp, seconds = now.to_msg() if stamp is None else stamp, now.nanoseconds * 1e-9
        self.reference_publisher.publish(feet_reference_message(
            stamp, {leg: (plan.reference, plan.ground_force) for leg, plan in plans.items()}))
        for leg, plan in plans.items():
            if self.stance_due[leg].due(bool(plan.stance), seconds):
                self.stance_publishers[leg].publish(Bool(data=bool(plan.stance)))


def main(args=None):
    """Run the ``gait_generator`` node."""
    run(GaitGeneratorNode, args)


if __name__ == '__main__':
    main()
