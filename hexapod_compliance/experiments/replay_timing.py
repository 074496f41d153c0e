# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Replay timing: how faithfully ``bag_player`` reproduces the gaps between a bag's messages.

A bag of numbered points with random gaps (2-30 ms) is replayed by a ``bag_player`` process at
a ``rate``; two figures are measured side by side in the same run:

* at the player: how late each message was handed to its publisher after it was due (the
  player's own scheduling, reported in its ``/diagnostics``);
* at a receiver in another process: | gap received - gap recorded / rate |, which adds both
  processes' DDS and executor delays.

Figures from a shared machine are what they are: the benchmark prints them, tests assert only
what a working player must do (order, count, the mean gap scaled by the rate).
"""

from pathlib import Path
import subprocess
import sys
import time

from hexapod_compliance.dds_environment import keep_dds_local, local_environment
from hexapod_compliance.names import BAG_PLAYER_PAUSE_SERVICE, DIAGNOSTICS
import numpy as np

TOPIC = '/replay/points'
POINT = 'geometry_msgs/msg/PointStamped'


def point_bytes(index):
    """Serialize a PointStamped whose x is ``index`` (CDR, as a recorder would write it)."""
    from hexapod_compliance.bags.storage import TYPESTORE
    types = TYPESTORE.types
    message = types[POINT](
        header=types['std_msgs/msg/Header'](
            stamp=types['builtin_interfaces/msg/Time'](sec=0, nanosec=0), frame_id='base_link'),
        point=types['geometry_msgs/msg/Point'](x=float(index), y=0.0, z=0.0))
    return TYPESTORE.serialize_cdr(message, POINT)


def write_gap_bag(path, gaps):
    """Write a bag of points on :data:`TOPIC`, point ``i`` ``gaps[i]`` s after the one before."""
    from hexapod_compliance.bags.storage import BagWriter
    writer = BagWriter(path)
    writer.add_topic(TOPIC, POINT)
    stamp = 10**9
    for index, gap in enumerate(gaps):
        stamp += int(gap * 1e9)
        writer.write(TOPIC, stamp, point_bytes(index))
    writer.close()


def spin_until(executor, seconds, until=None):
    """Spin ``executor`` up to ``seconds``; True once ``until()`` is (without one: at the end)."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.001)
        if until is not None and until():
            return True
    return until is None


def node_process(module, log, *parameters):
    """Start node ``module`` in its own process with loopback discovery, output to ``log``."""
    command = [sys.executable, '-m', f'hexapod_compliance.nodes.{module}', '--ros-args',
               *[item for parameter in parameters for item in ('-p', parameter)]]
    return subprocess.Popen(command, stdout=open(log, 'w'), stderr=subprocess.STDOUT,
                            env=local_environment())


def start_player(node, spin, log, *parameters, topics=()):
    """
    Start a paused bag_player, let discovery settle, then resume it; return the process.

    ``topics`` are the player's outputs: it resumes only once its ``/diagnostics`` say that each
    has matched a subscriber (a sample sent before its subscribers are matched is lost: the
    graph seen from here can be ahead of the player's own discovery on a loaded machine), and
    a second later. ``spin`` is ``spin(seconds, until)`` of the caller's executor.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from std_srvs.srv import SetBool
    matched = {}

    def on_diagnostics(message):
        for status in message.status:
            if status.name == 'bag_player':
                matched.update({v.key.removeprefix('subscribers '): int(v.value)
                                for v in status.values if v.key.startswith('subscribers ')})
    listener = node.create_subscription(DiagnosticArray, DIAGNOSTICS, on_diagnostics, 10)
    player = node_process('bag_player', log, *parameters, 'start_paused:=true')
    client = node.create_client(SetBool, BAG_PLAYER_PAUSE_SERVICE)
    try:
        if not spin(30.0, client.service_is_ready):
            raise RuntimeError('no bag_player came up')
        if not spin(30.0, lambda: all(matched.get(t, 0) >= 1 for t in topics)):
            raise RuntimeError(f'the bag_player has no subscriber on some of {topics}: '
                               f'{matched}')
    finally:
        node.destroy_subscription(listener)
    spin(1.0)
    future = client.call_async(SetBool.Request(data=False))
    if not (spin(10.0, future.done) and future.result().success):
        raise RuntimeError('the bag_player did not resume')
    return player


def measure_replay(node, spin, directory, gaps, rate):
    """
    Replay a gap bag at ``rate`` and measure it; return a dict of the two figures.

    ``sent``, ``received`` (the points' indices in arrival order), ``receiver_error_s``,
    ``arrival_gaps_s`` and the player's ``player_late_ms`` statistics (p50, p99, max).
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PointStamped
    directory = Path(directory)
    write_gap_bag(directory / 'points', gaps)
    arrivals, player_status = [], {}
    node.create_subscription(  # the middleware's reception time: no executor delay in it
        PointStamped, TOPIC,
        lambda m, info: arrivals.append((info['received_timestamp'] * 1e-9, m.point.x)), 100)

    def on_diagnostics(message):
        for status in message.status:
            if status.name == 'bag_player':
                player_status.update({v.key: v.value for v in status.values})
    node.create_subscription(DiagnosticArray, DIAGNOSTICS, on_diagnostics, 10)
    player = start_player(node, spin, directory / 'player.log',
                          f'bag:={directory / "points"}', f'rate:={rate}',
                          'publish_clock:=false', topics=[TOPIC])
    try:
        spin(30.0 + 2 * sum(gaps) / rate, lambda: len(arrivals) == len(gaps))
        spin(5.0, lambda: player_status.get('published') == str(len(gaps)))
    finally:
        player.send_signal(2)
        player.wait(timeout=15)
    times = np.array([a[0] for a in arrivals])
    return {'sent': len(gaps), 'received': [int(a[1]) for a in arrivals],
            'arrival_gaps_s': np.diff(times),
            'receiver_error_s': np.abs(np.diff(times) - np.asarray(gaps[1:len(times)]) / rate),
            'player_late_ms': {key.removeprefix('late_').removesuffix('_ms'): float(value)
                               for key, value in player_status.items()
                               if key.startswith('late_')}}


def bench_replay(directory, rates=(1.0, 2.0), count=300, seed=3):
    """Measure the replay timing at each rate, in one run; return ``{rate: figures}``."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    keep_dds_local()
    gaps = np.random.default_rng(seed).uniform(0.002, 0.03, count)
    results = {}
    rclpy.init()
    try:
        for rate in rates:
            node = rclpy.create_node('replay_timing_probe')
            executor = SingleThreadedExecutor()
            executor.add_node(node)
            run_directory = Path(directory) / f'rate_{rate:g}'
            run_directory.mkdir(parents=True)
            results[rate] = measure_replay(
                node, lambda s, until=None: spin_until(executor, s, until), run_directory,
                gaps, rate)
            node.destroy_node()
    finally:
        rclpy.try_shutdown()
    return results


def format_replay(results, goal_ms=1.0):
    """Format the replay timing figures for people."""
    lines = [f'bag_player replay timing (goal: gaps within {goal_ms:g} ms p99):']
    for rate, figures in results.items():
        error = figures['receiver_error_s'] * 1e3
        late = figures['player_late_ms']
        received = figures['received']
        lost = 'none lost, in order' if received == list(range(figures['sent'])) else \
            f'{len(received)} of {figures["sent"]} received'
        player = (f'player late p50 {late["p50"]:.3f} p99 {late["p99"]:.3f} max '
                  f'{late["max"]:.3f} ms') if late else 'player figures missing'
        receiver = (f'receiver gap error p50 {np.percentile(error, 50):.3f} p99 '
                    f'{np.percentile(error, 99):.3f} ms') if len(error) else 'nothing received'
        lines.append(f'  rate {rate:g}: {player};  {receiver}  ({lost})')
    return '\n'.join(lines)
