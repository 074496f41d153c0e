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
"""

import subprocess
import sys
import time

from hexapod_compliance.dds_environment import keep_dds_local, local_environment
import numpy as np

LEG = 'front'
JOINTS = (0.0, 2.3, 1.9)


def _graph_inputs(node):
    from geometry_msgs.msg import PointStamped, WrenchStamped
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Bool

    from hexapod_compliance.locomotion.body import joint_names, rig_geometry
    from hexapod_compliance.nodes import topics
    from hexapod_compliance.nodes.messages import wrench_message
    qos = topics.SENSOR_QOS
    raw = node.create_publisher(WrenchStamped, topics.leg_topic(LEG, topics.FORCE_RAW), qos)
    joints = node.create_publisher(JointState, topics.JOINT_STATES, topics.STATE_QOS)
    reference = node.create_publisher(PointStamped, topics.leg_topic(LEG, topics.FOOT_REFERENCE),
                                      topics.STATE_QOS)
    force = node.create_publisher(WrenchStamped, topics.leg_topic(LEG, topics.FORCE_REFERENCE),
                                  topics.STATE_QOS)
    stance = node.create_publisher(Bool, topics.leg_topic(LEG, topics.STANCE), topics.STATE_QOS)
    foot = rig_geometry().leg(LEG)
    point = foot.foot_in_body(JOINTS)

    def publish():
        stamp = node.get_clock().now().to_msg()
        raw.publish(wrench_message(stamp, f'{LEG}_foot', (0.0, 0.0, 12.0), (0.0, 0.0, 0.0)))
        state = JointState(name=list(joint_names(LEG)), position=list(JOINTS))
        state.header.stamp = stamp
        joints.publish(state)
        target = PointStamped()
        target.header.stamp = stamp
        target.point.x, target.point.y, target.point.z = (float(v) for v in point)
        reference.publish(target)
        force.publish(wrench_message(stamp, f'{LEG}_foot', (0.0, 0.0, 12.0), (0.0, 0.0, 0.0)))
        stance.publish(Bool(data=True))
    return publish


def measure(rate_hz, composed, trigger='timer', executor='events', seconds=3.0):
    """
    Measure the joint commands' latency at ``rate_hz``, composed or across processes.

    ``executor`` (``runner.EXECUTORS``) is what the nodes spin on: the probe's and the nodes'
    in this process when composed, the node processes' otherwise (the probe then spins on the
    SingleThreadedExecutor). Returns the latencies (s) and, over the measured ``seconds``, the
    force samples published and how many of them a command answered (the rest were lost or
    skipped by the timer).
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState

    from hexapod_compliance.nodes import topics
    from hexapod_compliance.nodes.force_filter import ForceFilterNode
    from hexapod_compliance.nodes.impedance_controller import ImpedanceControllerNode
    from hexapod_compliance.nodes.messages import stamp_seconds
    from hexapod_compliance.nodes.runner import EXECUTOR_ENVIRONMENT, make_executor
    probe = rclpy.create_node('latency_probe')
    latencies, answered = [], set()

    def on_command(message):
        sent = stamp_seconds(message.header.stamp)
        if sent > 0.0:
            latencies.append(time.time() - sent)
            answered.add(sent)
    probe.create_subscription(JointState, topics.leg_topic(LEG, topics.JOINT_COMMAND),
                              on_command, topics.COMMAND_QOS)
    spinner = make_executor(executor) if composed else SingleThreadedExecutor()
    spinner.add_node(probe)
    nodes, processes = [], []
    parameters = [('sample_rate_hz', float(rate_hz)), ('cutoff_hz', float(rate_hz) / 5.0),
                  ('control_rate_hz', float(rate_hz)), ('trigger', trigger)]
    if composed:
        nodes = [ForceFilterNode(parameter_overrides=[Parameter(n, value=v)
                                                      for n, v in parameters[:2]]),
                 ImpedanceControllerNode(parameter_overrides=[Parameter(n, value=v)
                                                              for n, v in parameters[2:]])]
        for node in nodes:
            spinner.add_node(node)
    else:
        environment = local_environment(**{EXECUTOR_ENVIRONMENT: executor})
        for module, chosen in (('force_filter', parameters[:2]),
                               ('impedance_controller', parameters[2:])):
            arguments = [a for n, v in chosen for a in ('-p', f'{n}:={v}')]
            processes.append(subprocess.Popen(
                [sys.executable, '-m', f'hexapod_compliance.nodes.{module}', '--ros-args',
                 *arguments], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                env=environment))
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
    finally:
        for node in nodes:
            spinner.remove_node(node)
            node.destroy_node()
        spinner.remove_node(probe)
        probe.destroy_node()
        for process in processes:
            process.terminate()
            process.wait(timeout=10)
    return {'latencies': np.array(latencies), 'published': published,
            'answered': len(answered)}


def bench_latency(rates=(100.0, 500.0, 1000.0), executors=('events', 'single')):
    """Measure the latency at each rate, composed and across processes, per trigger, executor."""
    import rclpy
    keep_dds_local()
    rclpy.init()
    try:
        return {(rate, composed, trigger, executor): measure(rate, composed, trigger, executor)
                for trigger in ('timer', 'force') for rate in rates
                for composed in (True, False) for executor in executors}
    finally:
        rclpy.try_shutdown()


def format_latency(results):
    """Format the latency distributions and the samples answered for people."""
    lines = ['force sample -> force_filter -> impedance_controller -> joint command latency:']
    for (rate, composed, trigger, executor), result in results.items():
        where = ('composed ' if composed else 'processes') + f' {trigger:<5} {executor:<6}'
        latencies = result['latencies']
        if len(latencies) == 0:
            lines.append(f'  {rate:6.0f} Hz {where}  no commands received')
            continue
        p50, p99 = np.percentile(latencies, [50, 99]) * 1e3
        lines.append(f'  {rate:6.0f} Hz {where}  p50 {p50:6.2f} ms  p99 {p99:6.2f} ms  '
                     f'max {latencies.max() * 1e3:6.2f} ms  answered {result["answered"]} of '
                     f'{result["published"]} samples')
    return '\n'.join(lines)
