# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""force_filter, impedance_controller, body_accommodation, gait_generator on an rclpy graph."""

import math
import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist, TwistStamped
from hexapod_compliance.locomotion.body import hexapod_geometry, joint_names, rig_geometry
from hexapod_compliance.nodes.body_accommodation import BodyAccommodationNode
from hexapod_compliance.nodes.force_filter import ForceFilterNode
from hexapod_compliance.nodes.gait_generator import GaitGeneratorNode
from hexapod_compliance.nodes.impedance_controller import ImpedanceControllerNode
from hexapod_compliance.nodes.messages import (
    feet_reference_message, feet_wrench_message, impedance_state_message, time_message)
from hexapod_compliance.nodes.topics import CLOCK_QOS, LATCHED_QOS
from hexapod_compliance.robot_messages import feet_references, feet_wrenches
from hexapod_compliance.sensing.foot_force import FootForceFilter
from nav_msgs.msg import Odometry
import numpy as np
import pytest
import rclpy
import rclpy.duration
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from ros_graph import Graph, Probe
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, MultiDOFJointState
from std_msgs.msg import Bool, Float64MultiArray

pytestmark = pytest.mark.graph


@pytest.fixture(scope='module', autouse=True)
def ros():
    rclpy.init()
    yield
    rclpy.try_shutdown()


def front_foot(stamp, sample):
    """Return ``/feet/force/*`` with the front foot's wrench ``sample`` (fx fy fz mx my mz)."""
    return feet_wrench_message(stamp, {'front': (sample[:3], sample[3:])})


class FilterRig:
    def __init__(self):
        self.node = ForceFilterNode()
        self.probe = Probe()
        self.filtered = []
        self.probe.node.create_subscription(MultiDOFJointState, '/feet/force/filtered',
                                            self.filtered.append, 100)
        self.probe.subscribe(Bool, '/front/contact')
        self.probe.subscribe(DiagnosticArray, '/diagnostics')
        self.publisher = self.probe.node.create_publisher(MultiDOFJointState, '/feet/force/raw',
                                                          100)
        self.graph = Graph(self.node, self.probe.node)

    def send(self, samples):
        for k, sample in enumerate(samples):
            stamp = rclpy.time.Time(seconds=100 + 0.01 * k).to_msg()
            self.publisher.publish(front_foot(stamp, sample))
            self.graph.spin_for(0.004)
        self.graph.spin_until(lambda: len(self.filtered) >= len(samples) - 1, 2.0)


@pytest.fixture
def filter_rig():
    rig = FilterRig()
    assert rig.graph.spin_until(lambda: rig.publisher.get_subscription_count() > 0, 2.0)
    yield rig
    rig.graph.close()


def test_force_filter_output_equals_the_sensing_chain_and_drops_bad_samples(filter_rig):
    rng = np.random.default_rng(4)
    samples = np.column_stack([rng.normal(0, 1, 60), rng.normal(0, 1, 60),
                               12 + rng.normal(0, 1, 60), np.zeros((60, 3))])
    samples[20, 2] = math.nan
    samples[30, 0] = math.inf
    samples[40, 2] = 1e5                                   # beyond the sensor's range
    filter_rig.send(samples)
    reference = FootForceFilter()
    expected = [reference.step(s)[0] for s in samples]
    got = np.array([feet_wrenches(m)['front'][:3] for m in filter_rig.filtered])
    np.testing.assert_allclose(got, np.array(expected)[:len(got), :3], atol=1e-9)
    assert filter_rig.filtered[5].joint_names == ['front_foot']
    assert filter_rig.filtered[5].header.stamp.sec == 100
    assert filter_rig.probe.latest['/front/contact'].data
    assert filter_rig.graph.spin_until(
        lambda: filter_rig.probe.value('force_filter: front', 'rejected_nonfinite') == '2' and
        filter_rig.probe.value('force_filter: front', 'rejected_out_of_range') == '1', 2.0)


def test_a_starved_filter_catches_up_on_every_sample_it_missed(filter_rig):
    """
    Forty raw samples (0.4 s) arrive while the filter does not run; it filters all of them.

    Its input keeps 0.5 s of samples (``FILTER_INPUT_QOS``): the Butterworth state assumes
    every one. Keeping the last 10, a starved filter dropped the rest.
    """
    samples = np.column_stack([np.zeros((40, 2)), 12.0 + np.arange(40) * 0.1, np.zeros((40, 3))])
    for k, sample in enumerate(samples):                 # the filter's node does not spin
        stamp = rclpy.time.Time(seconds=100 + 0.01 * k).to_msg()
        filter_rig.publisher.publish(front_foot(stamp, sample))
    time.sleep(0.3)                                       # delivered into its queue meanwhile
    assert filter_rig.graph.spin_until(lambda: len(filter_rig.filtered) >= 40, 5.0), \
        f'{len(filter_rig.filtered)} of 40 samples filtered'
    reference = FootForceFilter()
    expected = np.array([reference.step(s)[0][2] for s in samples])
    np.testing.assert_allclose([feet_wrenches(m)['front'][2] for m in filter_rig.filtered],
                               expected, atol=1e-9)


def test_a_sensor_that_never_sent_or_went_silent_is_reported(filter_rig):
    status = 'force_filter: front'
    assert filter_rig.graph.spin_until(lambda: status in filter_rig.probe.diagnostics(), 2.0)
    assert filter_rig.probe.diagnostics()[status].message == 'no raw samples yet'
    filter_rig.send(np.tile([0.0, 0.0, 12.0, 0.0, 0.0, 0.0], (10, 1)))
    assert filter_rig.graph.spin_until(
        lambda: filter_rig.probe.diagnostics()[status].message == 'ok', 2.0)
    assert filter_rig.graph.spin_until(                   # silent for silent_after_s (0.5 s)
        lambda: filter_rig.probe.diagnostics()[status].message.startswith(
            'no raw samples for'), 2.0)
    assert filter_rig.probe.diagnostics()[status].level == b'\x02'


def test_a_dropout_is_reported_as_soon_as_the_samples_return(slow_reports, filter_rig):
    filter_rig.send(np.tile([0.0, 0.0, 12.0, 0.0, 0.0, 0.0], (10, 1)))
    assert 'force_filter: front' not in filter_rig.probe.diagnostics()
    after_gap = rclpy.time.Time(seconds=100.5).to_msg()            # 0.41 s after the last
    filter_rig.publisher.publish(front_foot(after_gap, [0, 0, 12, 0, 0, 0]))
    assert filter_rig.graph.spin_until(lambda: 'samples missing: a gap of 0.410 s' in getattr(
        filter_rig.probe.diagnostics().get('force_filter: front'), 'message', ''), 2.0)


def test_a_controller_that_begins_to_hold_reports_it_at_once(slow_reports):
    controller = ImpedanceControllerNode()
    probe = Probe()
    probe.subscribe(DiagnosticArray, '/diagnostics')
    graph = Graph(controller, probe.node)
    try:
        assert graph.spin_until(lambda: getattr(probe.diagnostics().get(
            'impedance_controller: front'), 'message', '') == 'holding: no joint states yet', 2.0)
    finally:
        graph.close()


class FrontLegInputs:
    """A probe's publishers of every input of the front leg's controller, its foot standing."""

    FOOT = rig_geometry().nominal_foot('front')

    def __init__(self, node):
        self.joints = node.create_publisher(JointState, '/joint_states', 10)
        self.force = node.create_publisher(MultiDOFJointState, '/feet/force/filtered', 10)
        self.contact = node.create_publisher(Bool, '/front/contact', 10)
        self.stance = node.create_publisher(Bool, '/front/stance', 10)
        self.reference = node.create_publisher(MultiDOFJointState, '/feet/reference', 10)

    def standing(self):
        """Publish the joints, contact and stance of a foot standing where the gait puts it."""
        self.joints.publish(stance_joint_state(rig_geometry()))
        self.contact.publish(Bool(data=True))
        self.stance.publish(Bool(data=True))

    def sample(self, stamp):
        """Publish a filtered force sample of 12 N, stamped ``stamp``."""
        self.force.publish(front_foot(stamp, (0.0, 0.0, 12.0, 0.0, 0.0, 0.0)))

    def plan(self, stamp):
        """Publish the gait's plan, stamped ``stamp``: the foot where it stands, 12 N."""
        self.reference.publish(feet_reference_message(
            stamp, {'front': (self.FOOT, (0.0, 0.0, 12.0))}))


@pytest.mark.parametrize('sent_before_s', [0.0, None, 0.6])
def test_a_reference_counts_as_old_as_its_stamp_says(sent_before_s):
    """
    References arriving all the time, stamped now, unstamped, or 0.6 s ago (timeout 0.5 s).

    The last holds: a controller that takes its queue in late would count a dead gait's last
    references fresh from then (a killed ``gait_generator`` was seen only after 1.0 s).
    """
    controller = ImpedanceControllerNode(parameter_overrides=[
        Parameter('legs', value=['front'])])
    probe = Probe('reference_age_probe')
    probe.subscribe(DiagnosticArray, '/diagnostics')
    node = probe.node
    inputs = FrontLegInputs(node)
    graph = Graph(controller, probe.node)

    def publish():
        now = node.get_clock().now()
        inputs.standing()
        inputs.sample(now.to_msg())
        inputs.plan(Time() if sent_before_s is None else
                    (now - rclpy.duration.Duration(seconds=sent_before_s)).to_msg())

    def front():
        return getattr(probe.diagnostics().get('impedance_controller: front'), 'message', '')
    try:
        graph.spin_until(lambda: False, 1.5, every=publish)
        if sent_before_s == 0.6:
            assert front() == 'holding: no recent foot reference'
        else:
            assert not front().startswith('holding'), front()
    finally:
        graph.close()


def test_a_controller_on_the_samples_steps_on_each_once_its_plan_has_come():
    """
    ``trigger: force``: a sample is stepped on once a reference stamped no earlier has come.

    That is lockstep's order (the gait plans on the sample, then the controller steps on it).
    A sample whose plan has not come when the next sample does is stepped on then, with the
    plan there is: one period late, never missed.
    """
    controller = ImpedanceControllerNode(parameter_overrides=[
        Parameter('legs', value=['front']), Parameter('trigger', value='force')])
    probe = Probe('plan_order_probe')
    node = probe.node
    commands = []
    node.create_subscription(JointState, '/joint_command', commands.append, 50)
    inputs = FrontLegInputs(node)
    graph = Graph(controller, probe.node)
    start = []

    def stamp(k):
        return (start[0] + rclpy.duration.Duration(seconds=0.01 * k)).to_msg()

    def key(stamp):
        return stamp.sec, stamp.nanosec

    def answered():
        return [key(m.header.stamp) for m in commands]

    def wait(k, seconds=1.0):
        return graph.spin_until(lambda: key(stamp(k)) in answered(), seconds,
                                every=inputs.standing)
    try:
        assert graph.spin_until(lambda: controller.count_publishers('/feet/reference') > 0 and
                                inputs.force.get_subscription_count() > 0, 2.0,
                                every=inputs.standing)
        graph.spin_for(0.1)
        start.append(node.get_clock().now())
        inputs.plan(stamp(0))
        graph.spin_for(0.02)
        inputs.sample(stamp(0))                      # its plan is in: answered at once
        assert wait(0)
        inputs.sample(stamp(1))                      # its plan is not: it waits for it
        assert not wait(1, 0.05), answered()
        inputs.plan(stamp(1))
        assert wait(1)
        inputs.sample(stamp(2))                      # no plan for it: the next sample takes it
        assert not wait(2, 0.05), answered()
        inputs.sample(stamp(3))
        assert wait(2)
        assert key(stamp(3)) not in answered()
        assert answered().count(key(stamp(1))) == 1
    finally:
        graph.close()


def test_filter_settings_change_at_run_time_and_bad_ones_are_refused(filter_rig):
    client = AsyncParameterClient(filter_rig.probe.node, 'force_filter')
    assert client.wait_for_services(timeout_sec=2.0)
    future = client.set_parameters([Parameter('cutoff_hz', value=10.0),
                                    Parameter('cutoff_hz', value=80.0),
                                    Parameter('order', value=12)])
    assert filter_rig.graph.spin_until(future.done, 3.0)
    results = future.result().results
    assert [r.successful for r in results] == [True, False, False]
    assert 'Nyquist' in results[1].reason
    assert filter_rig.node.filters['front'].lowpass.cutoff_hz == 10.0


def test_every_refused_parameter_set_shows_in_diagnostics_with_its_reason(filter_rig):
    """Refused by rclpy (read-only, range, type, undeclared) or by the node: each is counted."""
    client = AsyncParameterClient(filter_rig.probe.node, 'force_filter')
    assert client.wait_for_services(timeout_sec=2.0)
    sets = [Parameter('robot', value='hexapod'),           # read-only
            Parameter('order', value=12),                  # outside its range
            Parameter('order', value='two'),               # wrong type
            Parameter('no_such_parameter', value=1.0),     # not declared
            Parameter('cutoff_hz', value=80.0),            # the node's own check: Nyquist
            Parameter('cutoff_hz', value=15.0)]            # fine
    future = client.set_parameters(sets)
    assert filter_rig.graph.spin_until(future.done, 3.0)
    assert [r.successful for r in future.result().results] == [False] * 5 + [True]
    name = 'force_filter: parameters'

    assert filter_rig.graph.spin_until(lambda: filter_rig.probe.value(name, 'refused') == '5',
                                       2.0)
    status = filter_rig.probe.diagnostics()[name]
    values = {v.key: v.value for v in status.values}
    assert status.level == b'\x01' and '5 parameter sets refused' in status.message
    assert values['accepted'] == '1' and 'cutoff_hz = 80.0' in values['last_refusal']
    assert 'Nyquist' in values['last_refusal']
    reasons = []                                   # one set at a time: each one's reason
    for count, parameter in enumerate(sets[:4], start=6):
        future = client.set_parameters([parameter])
        assert filter_rig.graph.spin_until(future.done, 3.0)
        assert filter_rig.graph.spin_until(
            lambda count=count: filter_rig.probe.value(name, 'refused') == str(count), 2.0)
        reasons.append(filter_rig.probe.value(name, 'last_refusal').split(': ', 1)[1])
    assert reasons == ['robot is read-only', 'order is outside its range',
                       'order is of another type', 'no_such_parameter is not declared']
    assert filter_rig.graph.spin_until(                    # latched for one report, then ok
        lambda: filter_rig.probe.diagnostics()[name].message == 'ok', 2.0)


def test_body_accommodation_publishes_the_law_and_zero_without_fresh_force():
    node = BodyAccommodationNode(parameter_overrides=[
        Parameter('source', value='feet'), Parameter('legs', value=['front']),
        Parameter('gains', value=[0.01, 0.01, 0.001]),
        Parameter('programmed_force', value=[0.0, 0.0, 10.0])])
    probe = Probe('accommodation_probe')
    probe.subscribe(TwistStamped, '/body/accommodation')
    publisher = probe.node.create_publisher(MultiDOFJointState, '/feet/force/filtered', 10)
    graph = Graph(node, probe.node)
    try:
        stamp = probe.node.get_clock().now().to_msg()
        graph.spin_until(lambda: False, 0.5, every=lambda: publisher.publish(
            front_foot(stamp, (1.0, -2.0, 15.0, 0.0, 0.0, 0.0))))
        twist = probe.latest['/body/accommodation'].twist.linear
        np.testing.assert_allclose([twist.x, twist.y, twist.z], [0.01, -0.02, 0.005])
        graph.spin_for(0.5)                                # the force goes stale
        twist = probe.latest['/body/accommodation'].twist.linear
        assert (twist.x, twist.y, twist.z) == (0.0, 0.0, 0.0)
    finally:
        graph.close()


def stance_joint_state(geometry, sink=0.0):
    """Return /joint_states with every foot at its nominal stance, ``sink`` (m) lower."""
    names, positions = [], []
    for leg in geometry.leg_names:
        mount = geometry.leg(leg)
        target = mount.body_to_leg(geometry.nominal_foot(leg) - [0.0, 0.0, sink])
        names += list(joint_names(leg))
        positions += [float(a) for a in mount.kinematics.inverse(target).joints]
    return JointState(name=names, position=positions)


def test_gait_generator_learns_the_sinkage_from_joint_states_and_forces_and_plans_lower():
    """Feet sunk 1 cm under 4 N (400 N/m foam): the node's fit finds it; the plan goes lower."""
    geometry = hexapod_geometry()
    node = GaitGeneratorNode(parameter_overrides=[
        Parameter('robot', value='hexapod'), Parameter('gait', value='stand'),
        Parameter('body_weight_n', value=48.3), Parameter('max_sinkage_m', value=0.06)])
    probe = Probe('gait_probe')
    probe.subscribe(MultiDOFJointState, '/feet/reference')
    probe.subscribe(DiagnosticArray, '/diagnostics')
    graph = Graph(node, probe.node)
    odom = probe.node.create_publisher(Odometry, '/body/odom', 10)
    joints = probe.node.create_publisher(JointState, '/joint_states', 10)
    contacts = {leg: probe.node.create_publisher(Bool, f'/{leg}/contact', 10)
                for leg in geometry.leg_names}
    forces = probe.node.create_publisher(MultiDOFJointState, '/feet/force/filtered', 10)
    assert graph.spin_until(lambda: joints.get_subscription_count() > 0 and
                            odom.get_subscription_count() > 0, 5.0)

    def publish(sink, load):
        message = Odometry()
        message.pose.pose.position.z = 0.215
        message.pose.pose.orientation.w = 1.0
        odom.publish(message)
        for leg in geometry.leg_names:
            contacts[leg].publish(Bool(data=True))
        forces.publish(feet_wrench_message(Time(), {leg: ((0.0, 0.0, load), (0.0, 0.0, 0.0))
                                                    for leg in geometry.leg_names}))
        joints.publish(stance_joint_state(geometry, sink))
    try:
        graph.spin_until(lambda: False, 0.5, every=lambda: publish(0.0, 0.0))   # touchdown
        # Sunk first, loaded after (topics arrive in no fixed order): every loaded sample
        # the fit sees has the foot 1 cm down (within the spread leg's reach).
        graph.spin_until(lambda: False, 0.3, every=lambda: publish(0.01, 0.0))
        graph.spin_until(lambda: False, 1.0, every=lambda: publish(0.01, 4.0))
        assert node.gait.sinkage['lf'].stiffness == pytest.approx(400.0, rel=0.02)
        planned = feet_references(probe.latest['/feet/reference'])['lf'][0][2]
        desired = node.gait.support.forces['lf'][2]
        assert planned == pytest.approx(geometry.nominal_foot('lf')[2] - desired / 400.0,
                                        abs=1e-3)
        # The support is reported: six feet down, the body balanced, full speed.
        assert graph.spin_until(lambda: 'gait_generator: support' in probe.diagnostics(), 3.0)
        assert probe.value('gait_generator: support', 'balanced') == 'True'
        assert probe.diagnostics()['gait_generator: support'].message == 'ok'
    finally:
        graph.close()


def test_a_controller_whose_clock_stands_says_so():
    """Under use_sim_time without /clock no cycle runs: not "waiting", not "tracking"."""
    node = ImpedanceControllerNode(parameter_overrides=[
        Parameter('use_sim_time', value=True), Parameter('legs', value=['front'])])
    probe = Probe('clock_probe')
    probe.subscribe(DiagnosticArray, '/diagnostics')
    clock = probe.node.create_publisher(Clock, '/clock', CLOCK_QOS)
    graph = Graph(node, probe.node)

    def front():
        return probe.diagnostics().get('impedance_controller: front')
    try:
        assert graph.spin_until(lambda: front() is not None and
                                front().message.startswith('not cycling'), 5.0)
        assert front().level == b'\x02'
        seconds = [100.0]

        def tick():
            seconds[0] += 0.01
            clock.publish(Clock(clock=time_message(seconds[0])))
        assert graph.spin_until(lambda: 'no joint states yet' in front().message, 5.0,
                                every=tick)
    finally:
        graph.close()


def test_a_velocity_command_keeps_its_age_when_the_clock_jumps_back():
    """
    A looping bag takes /clock back 5 s: a command 0.3 s old stays 0.3 s old.

    Once stale it is not obeyed again when the clock catches up with the time it came at (the
    fault campaign's rig walked backwards on a /cmd_vel flood's last command, 5 s after).
    """
    node = GaitGeneratorNode(parameter_overrides=[Parameter('use_sim_time', value=True)])
    probe = Probe('clock_probe')
    clock = probe.node.create_publisher(Clock, '/clock', CLOCK_QOS)
    cmd_vel = probe.node.create_publisher(Twist, '/cmd_vel', 10)
    graph = Graph(node, probe.node)

    def fresh_command():
        """Return the operator's command the gait follows now (x, m/s), 0 when none is fresh."""
        return node.cycle.commands.fresh(node.now()).get('cmd_vel', [0.0])[0]

    def commanded_at(seconds):
        clock.publish(Clock(clock=time_message(seconds)))
        assert graph.spin_until(lambda: abs(node.now() - seconds) < 1e-6, 2.0), node.now()
        return fresh_command()

    try:
        assert graph.spin_until(lambda: cmd_vel.get_subscription_count() > 0, 5.0)
        commanded_at(100.0)
        command = Twist()
        command.linear.x = -0.02
        cmd_vel.publish(command)
        assert graph.spin_until(lambda: fresh_command() < 0.0, 2.0)
        assert commanded_at(100.3) == pytest.approx(-0.02)
        assert commanded_at(95.3) == pytest.approx(-0.02)       # back 5 s: still 0.3 s old
        assert commanded_at(95.8) == 0.0                        # 0.8 s old: stale
        assert commanded_at(100.2) == 0.0                       # and not fresh again
    finally:
        graph.close()


class GaitRig:
    """The rig's gait_generator, walking, fed by a probe: odometry, joints, contacts, states."""

    def __init__(self, *parameters):
        self.node = GaitGeneratorNode(parameter_overrides=[Parameter('walking', value=True),
                                                           *parameters])
        self.probe = Probe('gait_probe')
        node = self.probe.node
        self.references = {leg: [] for leg in ('front', 'rear')}
        self.plan_stamps = []
        node.create_subscription(MultiDOFJointState, '/feet/reference', self._on_references, 100)
        self.probe.subscribe(DiagnosticArray, '/diagnostics')
        self.graph = Graph(self.node, node)
        self.odom = node.create_publisher(Odometry, '/body/odom', 10)
        self.contacts = {leg: node.create_publisher(Bool, f'/{leg}/contact', 10)
                         for leg in self.references}
        self.states = node.create_publisher(Float64MultiArray, '/impedance/state', 10)
        self.stopped = node.create_publisher(Bool, '/emergency_stopped', LATCHED_QOS)
        self.joints = node.create_publisher(JointState, '/joint_states', 10)
        self.cmd_vel = node.create_publisher(Twist, '/cmd_vel', 10)
        assert self.graph.spin_until(
            lambda: self.states.get_subscription_count() and
            self.odom.get_subscription_count() > 0 and
            self.joints.get_subscription_count() > 0, 5.0)

    def publish(self, following=('front', 'rear'), down=('front', 'rear'), command=None):
        """Publish one cycle of the inputs: the body at 0.2 m, the legs' contacts and states."""
        message = Odometry()
        message.pose.pose.position.z = 0.2
        message.pose.pose.orientation.w = 1.0
        self.odom.publish(message)
        self.joints.publish(stance_joint_state(rig_geometry()))
        for leg in self.references:
            self.contacts[leg].publish(Bool(data=leg in down))
        if following:
            self.states.publish(impedance_state_message({leg: [0.0] * 5 for leg in following}))
        if command is not None:
            self.cmd_vel.publish(command)

    def _on_references(self, message):
        self.plan_stamps.append(message.header.stamp)
        for leg, (position, _) in feet_references(message).items():
            self.references[leg].append(position)

    def run(self, seconds, **kwargs):
        """Spin for ``seconds``, publishing the inputs at 100 Hz."""
        self.graph.spin_until(lambda: False, seconds, every=lambda: self.publish(**kwargs))


def test_the_gait_pauses_while_a_leg_does_not_follow_and_resumes_where_it_stopped():
    """A controller that holds or is gone, or an emergency stop: no reference moves on."""
    rig = GaitRig()
    probe, graph, run = rig.probe, rig.graph, rig.run

    def front_x():
        return rig.references['front'][-1][0]

    def status():
        return probe.diagnostics().get('gait_generator: pause')
    try:
        run(0.6, down=('rear',))                        # asked to walk, a foot in the air
        start = probe.diagnostics().get('gait_generator: start')
        assert start is not None and 'contact: front no, rear yes' in start.message
        run(1.5)                                       # standing, loaded, walking
        assert 'gait_generator: start' not in probe.diagnostics()
        before = front_x()
        run(0.5)
        assert front_x() < before - 0.002, 'the stance foot does not move back'
        assert status() is not None and status().message == 'ok'
        run(0.3, following=('front',))                  # the rear controller stops
        held = front_x()
        run(0.6, following=('front',))
        assert front_x() == held
        assert graph.spin_until(lambda: status().message.startswith('paused: rear'), 1.0)
        count = len(rig.references['front'])
        run(0.3)                                        # it follows again
        assert len(rig.references['front']) > count
        step = np.diff([r[0] for r in rig.references['front'][count - 1:]])
        assert np.all(np.abs(step) < 0.001), 'the resume jumped'
        assert front_x() < held
        rig.stopped.publish(Bool(data=True))
        run(0.3)
        held = front_x()
        run(0.5)
        assert front_x() == held
        assert graph.spin_until(lambda: status().message == 'paused: emergency stop', 1.0)
        assert int(probe.value('gait_generator: pause', 'paused_cycles')) > 0
    finally:
        graph.close()


def test_a_gait_on_the_force_samples_plans_once_for_each_and_on_its_timer_without_them():
    """
    ``trigger: force``: a plan per cycle of samples, however they come; else the timer's.

    A plan on the samples carries the stamp of the last of them, the controller's cue.
    """
    rig = GaitRig(Parameter('trigger', value='force'), Parameter('control_rate_hz', value=20.0))
    forces = rig.probe.node.create_publisher(MultiDOFJointState, '/feet/force/filtered', 100)
    graph = rig.graph
    sample = {leg: ((0.0, 0.0, 12.0), (0.0, 0.0, 0.0)) for leg in rig.references}

    def plans():
        return len(rig.references['front'])
    try:
        rig.run(1.0)                                  # no samples yet: the timer plans, 20 Hz
        assert 12 <= plans() <= 22, plans()
        forces.publish(feet_wrench_message(Time(), sample))      # the timer stops planning
        assert graph.spin_until(lambda: rig.node.sampled is not None, 1.0)
        graph.spin_for(0.02)                          # the timer's last plan arrives
        for burst in range(10):                       # 4 samples 2 ms apart, every ~10 ms
            rig.publish()
            graph.spin_for(0.001)
            before = plans()
            for _ in range(4):
                forces.publish(feet_wrench_message(Time(), sample))
                graph.spin_for(0.002)
            assert graph.spin_until(lambda: plans() >= before + 4, 1.0)
            assert plans() == before + 4, f'burst {burst}: {plans() - before} plans for 4'
        for pair in range(5):                         # each leg's filter on its own: a plan
            before = plans()                          # once both legs' samples came
            rear_stamp = Time(sec=50 + pair, nanosec=1000)
            forces.publish(feet_wrench_message(Time(sec=50 + pair), {'front': sample['front']}))
            assert graph.spin_until(lambda: rig.node.unplanned == {'front'}, 1.0)
            assert plans() == before, f'pair {pair}: a plan on the front leg alone'
            forces.publish(feet_wrench_message(rear_stamp, {'rear': sample['rear']}))
            assert graph.spin_until(lambda: plans() > before, 1.0)
            assert plans() == before + 1 and not rig.node.unplanned
            assert rig.plan_stamps[-1] == rear_stamp, rig.plan_stamps[-1]
        count = plans()
        rig.run(1.0)                                  # the samples stop: the timer again
        assert 12 <= plans() - count <= 22, plans() - count
    finally:
        graph.close()


def test_the_gait_says_when_the_operators_station_is_gone_and_back():
    from std_msgs.msg import Header
    rig = GaitRig()
    heartbeat = rig.probe.node.create_publisher(Header, '/operator/heartbeat', 1)
    moving = Twist()
    moving.linear.x = 0.02

    def status():
        return rig.probe.diagnostics().get('gait_generator: operator')
    try:
        rig.run(0.5)
        assert status().level == b'\x00' and status().message == 'no operator heard'
        for _ in range(30):
            heartbeat.publish(Header(frame_id='station'))
            rig.run(0.05, command=moving)
        assert rig.graph.spin_until(lambda: status().message == 'present', 1.0)
        rig.run(1.5)                                  # operator_timeout_s is 1 s
        assert status().level == b'\x01' and 'the operator is gone' in status().message, status()
        heartbeat.publish(Header(frame_id='station'))
        assert rig.graph.spin_until(lambda: status().message == 'present', 1.0,
                                    every=rig.publish)
    finally:
        rig.graph.close()


def test_a_velocity_command_that_stops_mid_command_is_reported_at_once(slow_reports):
    rig = GaitRig()
    moving = Twist()
    moving.linear.x = 0.02
    try:
        rig.run(0.5, command=moving)
        assert 'gait_generator: commands' not in rig.probe.diagnostics()
        rig.run(1.0)                  # its sender gone: dropped after velocity_timeout_s (0.5 s)
        status = rig.probe.diagnostics().get('gait_generator: commands')
        assert status is not None and 'dropped' in status.message, status
    finally:
        rig.graph.close()
