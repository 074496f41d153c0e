# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Latency of the control graph, from a force sample to the joint command that answers it.

The path is force sample -> ``force_filter`` -> ``impedance_controller`` -> joint command,
measured as a distribution (p50, p99, max), composed in one process or across processes.

A probe node publishes a leg's raw force (stamped with the time of publishing), its joint states
and references at the control rate; the joint command carries the stamp of the force sample it
answers. With ``trigger: timer`` (the default) the latency includes the wait for the next
control tick; with ``trigger: force`` a cycle runs on each filtered force sample.

The floor: the same messages through relay nodes that compute nothing (``relay=True``), a
``relay_filter`` and a ``relay_controller`` with the real nodes' topics, QoS and trigger. What
they take is rclpy's and DDS's own cost, which no control code can go below.
"""

import argparse
import functools
import signal
import subprocess
import sys
import threading
import time

from hexapod_compliance.dds_environment import keep_dds_local, local_environment
import numpy as np

LEG = 'front'
JOINTS = (0.0, 2.3, 1.9)
GOALS_S = {(1000.0, True): 1e-3, (500.0, False): 2e-3}
"""The issue's p99 goals (s) by ``(rate_hz, composed)``; across processes with no loss too."""
DRAIN_S = 0.2
"""How long (s) answers are still taken after the last sample, which would count lost else."""


def _graph_inputs(node):
    from sensor_msgs.msg import JointState, MultiDOFJointState
    from std_msgs.msg import Bool

    from hexapod_compliance.locomotion.body import joint_names, rig_geometry
    from hexapod_compliance import names
    from hexapod_compliance.nodes import topics
    from hexapod_compliance.nodes.messages import feet_reference_message, feet_wrench_message
    raw = node.create_publisher(MultiDOFJointState, names.FORCE_RAW, topics.SENSOR_QOS)
    joints = node.create_publisher(JointState, names.JOINT_STATES, topics.STATE_QOS)
    reference = node.create_publisher(MultiDOFJointState, names.FOOT_REFERENCES,
                                      topics.STATE_QOS)
    stance = node.create_publisher(Bool, names.leg_topic(LEG, names.STANCE), topics.STATE_QOS)
    point = rig_geometry().leg(LEG).foot_in_body(JOINTS)
    force = (0.0, 0.0, 12.0)

    def publish():
        stamp = node.get_clock().now().to_msg()
        raw.publish(feet_wrench_message(stamp, {LEG: (force, (0.0, 0.0, 0.0))}))
        state = JointState(name=list(joint_names(LEG)), position=list(JOINTS))
        state.header.stamp = stamp
        joints.publish(state)
        reference.publish(feet_reference_message(stamp, {LEG: (point, force)}))
        stance.publish(Bool(data=True))
    return publish


def relay_filter(_rate_hz, _trigger, **node_options):
    """
    Return a node with ``force_filter``'s messages: each raw sample, as filtered and contact.

    Rate and trigger are not its to use: every relay of :data:`RELAYS` takes both (and
    ``node_options`` for :class:`rclpy.node.Node`).
    """
    from rclpy.node import Node
    from sensor_msgs.msg import MultiDOFJointState
    from std_msgs.msg import Bool

    from hexapod_compliance import names
    from hexapod_compliance.nodes import topics
    node = Node('relay_filter', **node_options)
    filtered = node.create_publisher(MultiDOFJointState, names.FORCE_FILTERED,
                                     topics.SENSOR_QOS)
    contact = node.create_publisher(Bool, names.leg_topic(LEG, names.CONTACT),
                                    topics.SENSOR_QOS)

    def on_raw(message):
        filtered.publish(message)
        contact.publish(Bool(data=True))
    node.create_subscription(MultiDOFJointState, names.FORCE_RAW, on_raw,
                             topics.FILTER_INPUT_QOS)
    return node


def relay_controller(rate_hz, trigger, **node_options):
    """
    Return a node with ``impedance_controller``'s messages and trigger, and no control.

    It keeps every input and answers with a joint command stamped as the force sample it
    answers (and an impedance state), on each filtered sample or, with ``trigger: timer``, on
    its tick at ``rate_hz``. ``node_options`` go to :class:`rclpy.node.Node`.
    """
    from rclpy.node import Node
    from sensor_msgs.msg import JointState, MultiDOFJointState
    from std_msgs.msg import Bool, Float64MultiArray

    from hexapod_compliance.control.force_tracking import STATE_LABELS
    from hexapod_compliance.locomotion.body import joint_names
    from hexapod_compliance import names
    from hexapod_compliance.nodes import topics
    from hexapod_compliance.nodes.messages import impedance_state_message

    def leg_topic(name):
        return names.leg_topic(LEG, name)
    node = Node('relay_controller', **node_options)
    latest = {}
    command = node.create_publisher(JointState, names.JOINT_COMMAND, topics.COMMAND_QOS)
    state = node.create_publisher(Float64MultiArray, names.IMPEDANCE_STATE, topics.STATE_QOS)

    def answer():
        if 'force' in latest:
            message = JointState(name=list(joint_names(LEG)), position=list(JOINTS))
            message.header.stamp = latest['force'].header.stamp
            command.publish(message)
            state.publish(impedance_state_message({LEG: [0.0] * len(STATE_LABELS)}))

    def keep(name, answers=False):
        def store(message):
            latest[name] = message
            if answers:
                answer()
        return store
    for message_type, name, topic, qos in (
            (JointState, 'joints', names.JOINT_STATES, topics.STATE_QOS),
            (Bool, 'contact', leg_topic(names.CONTACT), topics.SENSOR_QOS),
            (Bool, 'stance', leg_topic(names.STANCE), topics.STATE_QOS),
            (MultiDOFJointState, 'reference', names.FOOT_REFERENCES, topics.STATE_QOS)):
        node.create_subscription(message_type, topic, keep(name), qos)
    node.create_subscription(MultiDOFJointState, names.FORCE_FILTERED,
                             keep('force', trigger == 'force'), topics.SENSOR_QOS)
    if trigger == 'timer':
        node.create_timer(1.0 / rate_hz, answer)
    return node


RELAYS = (relay_filter, relay_controller)
"""The floor's nodes, in the order of the path."""


def _node_parameters(rate_hz, trigger):
    """Return the filter's and the controller's parameters at ``rate_hz`` as name-value pairs."""
    return ([('sample_rate_hz', float(rate_hz)), ('cutoff_hz', float(rate_hz) / 5.0)],
            [('control_rate_hz', float(rate_hz)), ('trigger', trigger)])


def _control_nodes(rate_hz, trigger):
    from rclpy.parameter import Parameter

    from hexapod_compliance.nodes.force_filter import ForceFilterNode
    from hexapod_compliance.nodes.impedance_controller import ImpedanceControllerNode
    return [node_class(parameter_overrides=[Parameter(n, value=v) for n, v in chosen])
            for node_class, chosen in zip((ForceFilterNode, ImpedanceControllerNode),
                                          _node_parameters(rate_hz, trigger))]


def _control_commands(rate_hz, trigger):
    return [[sys.executable, '-m', f'hexapod_compliance.nodes.{module}', '--ros-args',
             *[a for n, v in chosen for a in ('-p', f'{n}:={v}')]]
            for module, chosen in zip(('force_filter', 'impedance_controller'),
                                      _node_parameters(rate_hz, trigger))]


def _relay_commands(rate_hz, trigger):
    return [[sys.executable, '-m', __name__, '--relay', str(index), '--rate', str(rate_hz),
             '--trigger', trigger] for index in range(len(RELAYS))]


def measure(rate_hz, composed, trigger='timer', executor='events', seconds=3.0, relay=False):
    """
    Measure the joint commands' latency at ``rate_hz``, composed or across processes.

    ``executor`` (``runner.EXECUTORS``) is what the nodes spin on: the probe's and the nodes'
    in this process when composed, the node processes' otherwise (the probe then spins on the
    SingleThreadedExecutor). ``relay``: the relay nodes (the floor) instead of ``force_filter``
    and ``impedance_controller``. Returns the latencies (s) and, over the measured
    ``seconds``, the force samples published, how many of them a command answered (the rest
    were lost or skipped by the timer) and the node processes' exit codes (SIGINT at the end).
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState

    from hexapod_compliance.bringup import stop_processes
    from hexapod_compliance import names
    from hexapod_compliance.nodes import topics
    from hexapod_compliance.nodes.messages import stamp_seconds
    from hexapod_compliance.nodes.runner import EXECUTOR_ENVIRONMENT, make_executor
    probe = rclpy.create_node('latency_probe')
    latencies, answered = [], set()

    def on_command(message):
        sent = stamp_seconds(message.header.stamp)
        if sent > 0.0 and sent not in answered:      # a sample's first answer, not a repeat
            latencies.append(time.time() - sent)
            answered.add(sent)
    probe.create_subscription(JointState, names.JOINT_COMMAND, on_command, topics.COMMAND_QOS)
    spinner = make_executor(executor) if composed else SingleThreadedExecutor()
    spinner.add_node(probe)
    nodes, processes = [], []
    if composed:
        nodes = [relay(rate_hz, trigger) for relay in RELAYS] if relay else \
            _control_nodes(rate_hz, trigger)
        for node in nodes:
            spinner.add_node(node)
    else:
        environment = local_environment(**{EXECUTOR_ENVIRONMENT: executor})
        for command in (_relay_commands(rate_hz, trigger) if relay
                        else _control_commands(rate_hz, trigger)):
            processes.append(subprocess.Popen(command, stdout=subprocess.DEVNULL,
                                              stderr=subprocess.DEVNULL, env=environment))
    publish = _graph_inputs(probe)
    published = 0
    try:
        period = 1.0 / rate_hz
        warm_up = time.monotonic() + (1.0 if composed else 8.0)
        end = warm_up + seconds
        next_publish = time.monotonic()
        while time.monotonic() < end:
            if time.monotonic() >= next_publish:
                publish()
                if time.monotonic() >= warm_up:
                    published += 1
                next_publish += period
            wait = min(period / 4, next_publish - time.monotonic())
            spinner.spin_once(timeout_sec=max(0.0, wait))
            if time.monotonic() < warm_up:
                latencies.clear()
                answered.clear()
        while time.monotonic() < end + DRAIN_S:       # the last samples' answers
            spinner.spin_once(timeout_sec=period)
    finally:
        for node in nodes:
            spinner.remove_node(node)
            node.destroy_node()
        spinner.remove_node(probe)
        probe.destroy_node()
        codes = stop_processes(dict(enumerate(processes)))
    return {'latencies': np.array(latencies), 'published': published,
            'answered': len(answered), 'exit_codes': list(codes.values())}


def bench_latency(rates=(100.0, 500.0, 1000.0), executors=('events', 'single')):
    """
    Measure the latency at each rate, composed and across processes, per trigger, executor.

    At the goals' rates and placements (``GOALS_S``) the relays' floor is measured as well.
    Keys: ``(rate_hz, composed, trigger, executor, relay)``.
    """
    keep_dds_local()                     # before rclpy is imported
    import rclpy
    rclpy.init()
    try:
        return {(rate, composed, trigger, executor, relay):
                measure(rate, composed, trigger, executor, relay=relay)
                for trigger in ('timer', 'force') for rate in rates
                for composed in (True, False) for executor in executors
                for relay in ((False, True) if (rate, composed) in GOALS_S else (False,))}
    finally:
        rclpy.try_shutdown()


def _p99(result):
    latencies = result['latencies']
    return np.percentile(latencies, 99) if len(latencies) else np.inf


def goal_verdicts(results):
    """
    Return a line per goal of ``GOALS_S``: the best of the nodes' runs and of the relays'.

    A run meets its goal when its p99 is below the goal and, across processes, every sample
    was answered.
    """
    lines = []
    for (rate, composed), goal in GOALS_S.items():
        for relay in (False, True):
            runs = {key: result for key, result in results.items()
                    if key[:2] == (rate, composed) and key[4] == relay}
            if not runs:
                continue
            key, best = min(runs.items(), key=lambda item: _p99(item[1]))
            lossless = composed or best['answered'] >= best['published']
            met = _p99(best) < goal and lossless
            lines.append(f'  goal {rate:.0f} Hz {"composed" if composed else "processes"} p99 < '
                         f'{goal * 1e3:.0f} ms{"" if composed else ", no loss"}: '
                         f'{"relays (the floor)" if relay else "the nodes"} best '
                         f'{_p99(best) * 1e3:.2f} ms ({key[2]}, {key[3]}), answered '
                         f'{best["answered"]} of {best["published"]}: '
                         f'{"met" if met else "not met"}')
    return lines


def format_latency(results):
    """Format the latency distributions, the samples answered and the goals for people."""
    lines = ['force sample -> force_filter -> impedance_controller -> joint command latency '
             '("relay": the same messages through nodes that compute nothing):']
    for (rate, composed, trigger, executor, relay), result in results.items():
        where = ('composed ' if composed else 'processes') + \
            f' {trigger:<5} {executor:<6} {"relay" if relay else "nodes"}'
        latencies = result['latencies']
        if len(latencies) == 0:
            lines.append(f'  {rate:6.0f} Hz {where}  no commands received')
            continue
        p50, p99 = np.percentile(latencies, [50, 99]) * 1e3
        lines.append(f'  {rate:6.0f} Hz {where}  p50 {p50:6.2f} ms  p99 {p99:6.2f} ms  '
                     f'max {latencies.max() * 1e3:6.2f} ms  answered {result["answered"]} of '
                     f'{result["published"]} samples')
    return '\n'.join(lines + goal_verdicts(results))


def main(args=None):
    """Spin one relay node (``--relay 0``: the filter, ``1``: the controller) until stopped."""
    keep_dds_local()                     # before rclpy is imported
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from hexapod_compliance.nodes.runner import spin_until_stopped
    parser = argparse.ArgumentParser(description='A relay node of the latency floor.')
    parser.add_argument('--relay', type=int, choices=range(len(RELAYS)), required=True)
    parser.add_argument('--rate', type=float, required=True)
    parser.add_argument('--trigger', choices=('timer', 'force'), required=True)
    arguments = parser.parse_args(args)
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    spin_until_stopped([functools.partial(RELAYS[arguments.relay], arguments.rate,
                                          arguments.trigger)], lambda _: not stop.is_set())


if __name__ == '__main__':
    main()
