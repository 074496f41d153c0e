# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
What the node graph costs the machine, beside the floor: the same traffic through relays.

:func:`measure_graph` runs a scenario's graph (the bring-up's processes, or composed in one)
and measures, over the same wall-time window, each process's CPU (cores), the machine's idle
share and the simulator's real-time factor (simulated over wall seconds, from ``/clock``).
Then it slows the simulator down until every node keeps up and reads the graph's traffic off
the running graph (:meth:`Observer.capture_traffic`: every node's publishers and subscriptions
with their types and QoS, each topic's rate per simulated second, a sample of each message),
and runs the floor: one relay node per node (:func:`relay_node`), each publishing the same
topics at the same rates at real time and subscribing to the same topics, computing nothing.
What the floor costs is what rclpy and Fast DDS take for that traffic by themselves: no
control code can cost less than that.
"""

import argparse
import importlib
import json
import os
from pathlib import Path
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

from hexapod_compliance.dds_environment import keep_dds_local, local_environment
from hexapod_compliance.names import CLOCK, DIAGNOSTICS

GRAPH_LOAD_RUNS = (('rig_sand', 'grouped', 20), ('hexapod_flat', 'grouped', 20),
                   ('insertion', 'grouped', 0), ('rig_sand', 'nodes', 0),
                   ('hexapod_flat', 'nodes', 0), ('insertion', 'nodes', 0),
                   ('hexapod_flat', 'composed', 0))
"""What ``make bench`` measures: ``(scenario, layout, new participants probed)``; the layouts
are the bring-up's (``bringup.LAYOUTS``, and ``composed``)."""
SKIPPED_TOPICS = ('/rosout', '/parameter_events')
"""rclpy's own topics, which every node (a relay too) has anyway."""
WALL_TIME_TOPICS = (DIAGNOSTICS,)
"""Published on wall time (``messages.diagnostics_timer``), not on the simulated clock."""
DISCOVERY_GOAL_S = 3.0
"""A new participant (what ``ros2 node list`` starts) should see every node this soon."""
ANSWER_GOAL_S = 1.0
"""... and get a parameter answer (``ros2 param get``) this soon."""
CAPTURE_S = 5.0
"""Wall seconds over which the traffic is counted."""
CAPTURE_PACE = 0.2
"""The simulator's real-time factor while the traffic is counted: slow enough that every node
keeps up (a starved timer skips ticks, which would count as a lower rate)."""


def process_cpu_seconds(pid):
    """Return the CPU time (user + system, s) process ``pid`` has used (Linux /proc)."""
    fields = Path(f'/proc/{pid}/stat').read_text().rpartition(')')[2].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def machine_idle_seconds():
    """Return the idle and total CPU time (s, summed over cores) of the machine (/proc/stat)."""
    ticks = [int(v) for v in Path('/proc/stat').read_text().split('\n')[0].split()[1:]]
    return ticks[3] + ticks[4], sum(ticks[:8])


def message_class(type_name):
    """Return the message class of ``pkg/msg/Name``."""
    package, _, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


def qos_of(description):
    """Return a QoSProfile from :func:`describe_qos`'s dict."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=description['depth'], history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy(description['reliability']),
                      durability=DurabilityPolicy(description['durability']))


RELAY_DEPTH = 10
"""History depth of a relay's endpoints: discovery does not carry an endpoint's depth."""


def describe_qos(profile):
    """Return the parts of a QoSProfile that a relay copies (depth: :data:`RELAY_DEPTH`)."""
    return {'depth': RELAY_DEPTH, 'reliability': int(profile.reliability),
            'durability': int(profile.durability)}


class Observer:
    """
    A participant of the bench's own: reads ``/clock``, and counts the graph's traffic.

    The counting subscriptions take messages serialized (no conversion to Python), and are
    made only for :meth:`capture_traffic`, after the load was measured.
    """

    def __init__(self):
        keep_dds_local()                   # before rclpy is imported
        from rosgraph_msgs.msg import Clock

        from hexapod_compliance.nodes import topics
        from hexapod_compliance.nodes.messages import stamp_seconds
        from hexapod_compliance.nodes.runner import OwnParticipant
        self.participant = OwnParticipant('graph_load_observer')
        self.context, self.node = self.participant.context, self.participant.node
        self.executor, self.close = self.participant.executor, self.participant.close
        self.sim_time = None
        self.node.create_subscription(
            Clock, CLOCK, lambda m: setattr(self, 'sim_time', stamp_seconds(m.clock)),
            topics.CLOCK_QOS)

    def spin_for(self, seconds):
        """Spin for ``seconds``; return the wall time and the last simulated time (or None)."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)
        return time.monotonic(), self.sim_time

    def wait_for_nodes(self, names, timeout):
        """Wait until every node in ``names`` is in the graph; return whether they came."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if set(names) <= set(self.node.get_node_names()):
                return True
            self.spin_for(0.2)
        return False

    def capture_traffic(self, nodes, seconds=CAPTURE_S):
        """
        Return ``{node: {'publish': [...], 'subscribe': [...]}}``: the graph's traffic.

        A published topic is ``[topic, type, rate_hz, qos, sample]``: its rate per simulated
        second (per wall second for :data:`WALL_TIME_TOPICS`) over ``seconds``, and one
        message as serialized bytes (hex); a subscribed one is ``[topic, type, qos]``.
        """
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        counts, samples, subscriptions = {}, {}, []
        traffic = {name: {'publish': [], 'subscribe': []} for name in nodes}
        endpoints = []
        for topic, types in self.node.get_topic_names_and_types():
            if topic in SKIPPED_TOPICS:
                continue
            publishers = [p for p in self.node.get_publishers_info_by_topic(topic)
                          if p.node_name in traffic]
            subscribers = [s for s in self.node.get_subscriptions_info_by_topic(topic)
                           if s.node_name in traffic]
            endpoints.append((topic, types[0], publishers, subscribers))
            if not publishers:
                continue
            reliability = publishers[0].qos_profile.reliability
            counts[topic] = 0

            def count(serialized, topic=topic):
                counts[topic] += 1
                samples[topic] = serialized
            subscriptions.append(self.node.create_subscription(
                message_class(types[0]), topic, count,
                QoSProfile(depth=100, reliability=ReliabilityPolicy(reliability)), raw=True))
        self.spin_for(1.0)                                   # matched, then counted
        counts.update(dict.fromkeys(counts, 0))
        wall_0, sim_0 = self.spin_for(0.0)
        wall_1, sim_1 = self.spin_for(seconds)
        for subscription in subscriptions:
            self.node.destroy_subscription(subscription)
        simulated = (sim_1 - sim_0) if sim_0 is not None and sim_1 is not None else 0.0
        for topic, type_name, publishers, subscribers in endpoints:
            elapsed = (wall_1 - wall_0) if topic in WALL_TIME_TOPICS else simulated
            for endpoint in publishers:
                rate = counts.get(topic, 0) / elapsed / len(publishers) if elapsed > 0 else 0.0
                traffic[endpoint.node_name]['publish'].append(
                    [topic, type_name, rate, describe_qos(endpoint.qos_profile),
                     samples.get(topic, b'').hex()])
            for endpoint in subscribers:
                traffic[endpoint.node_name]['subscribe'].append(
                    [topic, type_name, describe_qos(endpoint.qos_profile)])
        return traffic

    def probe_discovery(self, nodes, count, answering='impedance_controller'):
        """
        Return ``count`` ``(discovery s, answer s)``: a new participant each, as a CLI tool's.

        Each probe is a context of its own: the time until it sees every node of ``nodes``,
        then the time of a ``get_parameters`` answer from ``answering`` (from when it asked:
        its service found, the request answered); None when it took more than ten times the
        goal. The service is watched every spin (20 ms), not with rclpy's ``wait_for_service``,
        which sleeps in steps of 0.25 s.
        """
        from rcl_interfaces.srv import GetParameters

        from hexapod_compliance.nodes.runner import OwnParticipant
        results = []
        for index in range(count):
            start = time.monotonic()
            participant = OwnParticipant(f'discovery_probe_{index}',
                                         start_parameter_services=False)
            probe, executor = participant.node, participant.executor
            try:
                seen = _until(lambda: set(nodes) <= set(probe.get_node_names()), executor,
                              start, 10 * DISCOVERY_GOAL_S)
                asked = time.monotonic()
                client = probe.create_client(GetParameters, f'/{answering}/get_parameters')
                found = _until(client.service_is_ready, executor, asked, 10 * ANSWER_GOAL_S)
                future = None if found is None else client.call_async(
                    GetParameters.Request(names=['use_sim_time']))
                answered = None if future is None else _until(
                    future.done, executor, asked, 10 * ANSWER_GOAL_S)
                results.append((seen, answered))
            finally:
                participant.close()
        return results

    def set_pace(self, factor):
        """Set the simulator's ``real_time_factor`` (RuntimeError: it did not take it)."""
        from rclpy.parameter import Parameter
        from rclpy.parameter_client import AsyncParameterClient
        client = AsyncParameterClient(self.node, 'sim_hardware')
        if not client.wait_for_services(timeout_sec=30.0):      # a starved graph is slow
            raise RuntimeError('sim_hardware has no parameter services')
        future = client.set_parameters([Parameter('real_time_factor', value=float(factor))])
        end = time.monotonic() + 30.0
        while not future.done() and time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)
        if not future.done() or not future.result().results[0].successful:
            raise RuntimeError(f'sim_hardware did not take real_time_factor {factor}')


def _until(condition, executor, start, timeout):
    """Spin ``executor`` until ``condition()``; return the time since ``start`` or None."""
    while time.monotonic() - start < timeout:
        if condition():
            return time.monotonic() - start
        executor.spin_once(timeout_sec=0.02)
    return None


def relay_node(name, traffic, **node_options):
    """
    Return a node named ``name`` with ``traffic``'s publishers and subscriptions, no work.

    Each topic is published at its rate as the captured sample (converted from Python on each
    publish, as a node's message is), from one wall-time timer at the node's highest rate (a
    slower topic goes out on the ticks its rate is due); every subscription's callback does
    nothing.
    """
    from rclpy.node import Node
    from rclpy.serialization import deserialize_message
    node = Node(name, **node_options)
    outgoing = []
    for topic, type_name, rate, qos, sample in traffic['publish']:
        kind = message_class(type_name)
        message = deserialize_message(bytes.fromhex(sample), kind) if sample else kind()
        if rate > 0.0:
            outgoing.append([node.create_publisher(kind, topic, qos_of(qos)), message, rate, 0.0])
    tick_hz = max((entry[2] for entry in outgoing), default=0.0)
    for entry in outgoing:
        entry[2] /= tick_hz
    for topic, type_name, qos in traffic['subscribe']:
        node.create_subscription(message_class(type_name), topic, lambda _: None, qos_of(qos))

    def tick():
        for entry in outgoing:
            entry[3] += entry[2]
            if entry[3] >= 1.0:
                entry[3] -= 1.0
                entry[0].publish(entry[1])
    if outgoing:
        node.create_timer(1.0 / tick_hz, tick)
    return node


def _window(observer, pids, seconds):
    """Measure ``pids``' cores, the idle share and the real-time factor over ``seconds``."""
    wall_0, sim_0 = observer.spin_for(0.0)
    cpu_0 = {name: process_cpu_seconds(pid) for name, pid in pids.items()}
    idle_0, total_0 = machine_idle_seconds()
    wall_1, sim_1 = observer.spin_for(seconds)
    cpu_1 = {name: process_cpu_seconds(pid) for name, pid in pids.items()}
    idle_1, total_1 = machine_idle_seconds()
    wall = wall_1 - wall_0
    factor = (sim_1 - sim_0) / wall if sim_0 is not None and sim_1 is not None else None
    return {'cores': {name: (cpu_1[name] - cpu_0[name]) / wall for name in pids},
            'idle': (idle_1 - idle_0) / max(1e-9, total_1 - total_0),
            'real_time_factor': factor}


def _start(command, log, environment):
    with open(log, 'w', encoding='utf-8') as output:
        return subprocess.Popen(command, stdout=output, stderr=subprocess.STDOUT,
                                env=local_environment(**environment), process_group=0)


def measure_graph(scenario, layout=None, executor=None, seconds=15.0, settle_s=8.0,
                  floor=True, extra_environment=None, capture_s=CAPTURE_S,
                  discovery_probes=0):
    """
    Return the load of ``scenario``'s graph and, with ``floor``, of its relay floor.

    ``{'nodes': load, 'floor': load or None, 'traffic': ..., 'discovery': ...}``; a load is
    ``{'cores': {process: cores}, 'idle': share, 'real_time_factor': x}`` over ``seconds``
    after ``settle_s``, the traffic counted over ``capture_s``; after the load, with the graph
    at full pace, ``discovery_probes`` new participants (:meth:`Observer.probe_discovery`).
    ``layout``: the bring-up's (``bringup.LAYOUTS``; None: its default) or ``composed``; the
    floor has the same processes. ``executor`` names what the processes spin on
    (``runner.EXECUTORS``; None: ``runner.DEFAULT_EXECUTOR``). ``extra_environment`` goes to
    every process of the graph (another source tree's ``PYTHONPATH``, say).
    """
    from hexapod_compliance.bringup import (DEFAULT_LAYOUT, LAYOUTS, NODES, override_arguments,
                                            start_processes, stop_processes)
    from hexapod_compliance.nodes.runner import EXECUTOR_ENVIRONMENT
    environment = {**(extra_environment or {}),
                   **({EXECUTOR_ENVIRONMENT: executor} if executor else {})}
    with socket.create_server(('127.0.0.1', 0)) as free:     # no other graph's bus port
        port = free.getsockname()[1]
    observer = Observer()
    try:
        with tempfile.TemporaryDirectory(prefix='graph-load-') as logs:
            if layout == 'composed':
                processes = {'composed': _start(
                    [sys.executable, '-m', 'hexapod_compliance.cli', 'bringup', '--layout',
                     'composed', '--scenario', scenario], Path(logs) / 'composed.log',
                    environment)}
                groups = {'composed': NODES}
            else:
                groups = LAYOUTS[layout or DEFAULT_LAYOUT]
                processes = start_processes(
                    scenario, logs, extra_environment=environment, groups=groups,
                    extra_arguments=override_arguments([f'socketcand_port={port}']))
            try:
                _wait_for_graph(observer, NODES, processes, logs)
                observer.spin_for(settle_s)
                nodes = _window(observer, {n: p.pid for n, p in processes.items()}, seconds)
                discovery = observer.probe_discovery(NODES, discovery_probes)
                observer.set_pace(CAPTURE_PACE)
                observer.spin_for(2.0)
                traffic = observer.capture_traffic(NODES, capture_s)
            finally:
                stop_processes(processes)
            relays = None
            if floor:
                relays = _measure_floor(observer, traffic, groups, environment, logs,
                                        seconds, settle_s)
    finally:
        observer.close()
    return {'nodes': nodes, 'floor': relays, 'traffic': traffic, 'discovery': discovery}


def _wait_for_graph(observer, names, processes, logs, timeout=60.0):
    """Wait for ``names`` in the graph; RuntimeError with the log of a process that died."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        dead = [name for name, process in processes.items() if process.poll() is not None]
        if dead:
            log = Path(logs) / f'{dead[0]}.log'
            tail = log.read_text(encoding='utf-8')[-2000:] if log.exists() else ''
            raise RuntimeError(f'{", ".join(dead)} stopped while the graph came up:\n{tail}')
        if observer.wait_for_nodes(names, 0.5):
            return
    raise RuntimeError(f'the graph did not come up in {timeout:g} s')


def _measure_floor(observer, traffic, groups, environment, logs, seconds, settle_s):
    from hexapod_compliance.bringup import stop_processes
    logs = Path(logs) / 'floor'
    logs.mkdir()
    spec = logs / 'traffic.json'
    spec.write_text(json.dumps(traffic), encoding='utf-8')
    processes = {}
    for label, group in groups.items():
        members = [name for name in group if name in traffic]
        processes[label] = _start([sys.executable, '-m', __name__, str(spec), *members],
                                  logs / f'{label}.log', environment)
    try:
        _wait_for_graph(observer, list(traffic), processes, logs)
        observer.spin_for(min(settle_s, 3.0))
        load = _window(observer, {n: p.pid for n, p in processes.items()}, seconds)
    finally:
        codes = stop_processes(processes)
    load['exit_codes'] = codes
    return load


def traffic_rates(traffic):
    """Return the messages published and delivered per second of real time in ``traffic``."""
    readers = {}
    for node in traffic.values():
        for topic, *_ in node['subscribe']:
            readers[topic] = readers.get(topic, 0) + 1
    published = [(topic, rate) for node in traffic.values()
                 for topic, _, rate, *_ in node['publish']]
    return (sum(rate for _, rate in published),
            sum(rate * readers.get(topic, 0) for topic, rate in published))


def format_graph_load(results):
    """
    Format :func:`measure_graph` results (``{(scenario, layout): result}``) side by side.

    One row per run: the real-time factor, the cores of all processes and the idle share, for
    the nodes and for their floor; then each process's cores, node beside relay.
    """
    lines = [f'graph load on {os.cpu_count()} cores: the nodes beside the floor (relay nodes '
             'with the same topics, rates and QoS that compute nothing):',
             f'  {"scenario":<14}{"layout":<11}{"msgs/s":>8}{"deliveries/s":>14}'
             f'{"real-time":>10}{"cores":>8}{"idle":>7}{"floor cores":>13}{"floor idle":>12}']
    for (scenario, mode), result in results.items():
        nodes, relays = result['nodes'], result['floor']
        factor = nodes['real_time_factor']
        published, delivered = traffic_rates(result['traffic'])
        lines.append(f'  {scenario:<14}{mode:<11}{published:8.0f}{delivered:14.0f}'
                     f'{"n/a" if factor is None else f"{factor:.2f}":>10}'
                     f'{sum(nodes["cores"].values()):8.2f}{nodes["idle"]:7.0%}' +
                     (f'{sum(relays["cores"].values()):13.2f}{relays["idle"]:12.0%}'
                      if relays else ''))
    lines.append('  cores per process, node / relay:')
    for (scenario, mode), result in results.items():
        relays = (result['floor'] or {}).get('cores', {})
        cells = [f'{name} {cores:.2f}' + (f'/{relays[name]:.2f}' if name in relays else '')
                 for name, cores in result['nodes']['cores'].items()]
        lines.append(f'    {scenario} {mode}: ' + ', '.join(cells))
    for (scenario, mode), result in results.items():
        probes = result.get('discovery') or []
        if probes:
            seen = sum(1 for found, _ in probes if found is not None and found < DISCOVERY_GOAL_S)
            answered = sum(1 for _, answer in probes
                           if answer is not None and answer < ANSWER_GOAL_S)
            slowest = max((found for found, _ in probes if found is not None), default=None)
            lines.append(f'  {scenario} {mode}, a new participant: every node seen within '
                         f'{DISCOVERY_GOAL_S:g} s in {seen} of {len(probes)} (slowest '
                         f'{"never" if slowest is None else f"{slowest:.1f} s"}), a parameter '
                         f'answer within {ANSWER_GOAL_S:g} s in {answered} of {len(probes)}')
    return '\n'.join(lines)


def main(args=None):
    """Spin the relay nodes named after ``TRAFFIC_JSON`` (:func:`relay_node`) until stopped."""
    keep_dds_local()                     # before rclpy is imported
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from hexapod_compliance.nodes.runner import process_executor, spin_until_stopped
    parser = argparse.ArgumentParser(description='Relay nodes of the graph-load floor.')
    parser.add_argument('traffic', help="the JSON file of Observer.capture_traffic's result")
    parser.add_argument('nodes', nargs='+', help='the nodes to relay')
    arguments = parser.parse_args(args)
    traffic = json.loads(Path(arguments.traffic).read_text(encoding='utf-8'))
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    relays = [_relay_class(name, traffic[name]) for name in arguments.nodes]
    spin_until_stopped(relays, lambda _: not stop.is_set(), executor_for=process_executor)


def _relay_class(name, traffic):
    """Return a node factory for :func:`~hexapod_compliance.nodes.runner.spin_until_stopped`."""
    def make(**node_options):
        node_options.pop('parameter_overrides', None)
        return relay_node(name, traffic, **node_options)
    return make


if __name__ == '__main__':
    main()
