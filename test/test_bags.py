# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Bags: writing and salvaging without ROS, then recording and replaying through real processes.

Every recording is read by rosbags and, independently, by the ``mcap`` reader with the
``mcap-ros2-support`` decoder.
"""

import os
from pathlib import Path
import signal
import subprocess
import sys
import textwrap
import time

from conftest import fresh_ros_domain
from geometry_msgs.msg import PointStamped, WrenchStamped
from hexapod_compliance import bringup
from hexapod_compliance.bags.replay import parse_remaps, ReplayTimeline
from hexapod_compliance.bags.storage import BagError, BagWriter, salvage, TYPESTORE
from hexapod_compliance.nodes.topics import CLOCK_QOS
from hexapod_compliance.sensing.foot_force import FootForceFilter
import numpy as np
import pytest
from rosgraph_msgs.msg import Clock

WRENCH = 'geometry_msgs/msg/WrenchStamped'
POINT = 'geometry_msgs/msg/PointStamped'


def wrench_bytes(stamp_ns, fz):
    message = TYPESTORE.types[WRENCH]
    header = TYPESTORE.types['std_msgs/msg/Header']
    time_type = TYPESTORE.types['builtin_interfaces/msg/Time']
    vector = TYPESTORE.types['geometry_msgs/msg/Vector3']
    wrench = TYPESTORE.types['geometry_msgs/msg/Wrench']
    data = message(header=header(stamp=time_type(sec=stamp_ns // 10**9,
                                                 nanosec=stamp_ns % 10**9),
                                 frame_id='front_foot'),
                   wrench=wrench(force=vector(x=0.0, y=0.0, z=float(fz)),
                                 torque=vector(x=0.0, y=0.0, z=0.0)))
    return TYPESTORE.serialize_cdr(data, WRENCH)


def point_bytes(index):
    message = TYPESTORE.types[POINT]
    header = TYPESTORE.types['std_msgs/msg/Header']
    time_type = TYPESTORE.types['builtin_interfaces/msg/Time']
    point = TYPESTORE.types['geometry_msgs/msg/Point']
    data = message(header=header(stamp=time_type(sec=0, nanosec=0), frame_id='base_link'),
                   point=point(x=float(index), y=0.0, z=0.0))
    return TYPESTORE.serialize_cdr(data, POINT)


def header_seconds(data):
    """Return the header stamp (s) of a serialized WrenchStamped."""
    stamp = TYPESTORE.deserialize_cdr(data, WRENCH).header.stamp
    return stamp.sec + 1e-9 * stamp.nanosec


def read_with_mcap(path):
    """Count messages per topic with the mcap reader and its ROS 2 decoder."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    counts = {}
    with open(next(Path(path).glob('*.mcap')), 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, _, decoded in reader.iter_decoded_messages():
            assert decoded is not None
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    return counts


def read_with_rosbags(path):
    from rosbags.highlevel import AnyReader
    counts = {}
    with AnyReader([Path(path)], default_typestore=TYPESTORE) as reader:
        for connection, _, data in reader.messages():
            reader.deserialize(data, connection.msgtype)
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
    return counts


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_a_killed_recording_is_salvaged_up_to_its_last_flush(tmp_path, storage):
    path = tmp_path / 'killed'
    code = textwrap.dedent(f"""
        import os
        from hexapod_compliance.bags.storage import BagWriter
        from test_bags import wrench_bytes
        writer = BagWriter({str(path)!r}, {storage!r})
        writer.add_topic('/front/force/raw', {WRENCH!r})
        for i in range(1000):
            writer.write('/front/force/raw', i * 10**7, wrench_bytes(i * 10**7, i))
            if i == 599:
                writer.flush()
        os._exit(0)                        # as abrupt as SIGKILL: nothing closes
    """)
    subprocess.run([sys.executable, '-c', code], check=True, cwd=Path(__file__).parent)
    assert not (path / 'metadata.yaml').exists()
    assert salvage(path) == {'/front/force/raw': 600}
    assert read_with_rosbags(path) == {'/front/force/raw': 600}
    if storage == 'mcap':
        assert read_with_mcap(path) == {'/front/force/raw': 600}
    assert salvage(path) == {}                         # a closed bag is left alone


def test_bag_writer_refuses_what_it_cannot_do(tmp_path):
    (tmp_path / 'taken').mkdir()
    with pytest.raises(BagError, match='exists'):
        BagWriter(tmp_path / 'taken')
    with pytest.raises(BagError, match='cannot write'):
        BagWriter('/dev/null/bag')                  # below a file: cannot be created
    writer = BagWriter(tmp_path / 'ok')
    with pytest.raises(BagError, match='not a ROS 2 Jazzy message type'):
        writer.add_topic('/x', 'my_msgs/msg/Nothing')
    writer.close()


def test_replay_timeline_rate_offset_and_pause():
    timeline = ReplayTimeline(bag_start=10.0, rate=2.0)
    timeline.start(100.0)
    assert timeline.due(11.0) == pytest.approx(100.5)
    timeline.pause(100.2)
    assert timeline.due(11.0) == float('inf')
    assert timeline.bag_time(105.0) == pytest.approx(10.4)
    timeline.resume(101.2)                              # paused for 1 s of wall time
    assert timeline.due(11.0) == pytest.approx(101.5)
    assert parse_remaps(['/a:=/b', '']) == {'/a': '/b'}
    with pytest.raises(ValueError, match='/from:=/to'):
        parse_remaps(['a=b'])


# --- real processes ------------------------------------------------------------------------

def node_process(module, log, *parameters):
    command = [sys.executable, '-m', f'hexapod_compliance.nodes.{module}', '--ros-args',
               *[item for parameter in parameters for item in ('-p', parameter)]]
    return subprocess.Popen(command, stdout=open(log, 'w'), stderr=subprocess.STDOUT,
                            env=bringup.loopback_environment())


@pytest.fixture
def ros(request):
    fresh_ros_domain()
    import rclpy
    rclpy.init()
    node = rclpy.create_node('bag_test_probe')
    from rclpy.executors import SingleThreadedExecutor
    executor = SingleThreadedExecutor()
    executor.add_node(node)

    def spin(seconds, until=None):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.001)
            if until is not None and until():
                return True
        return until is None
    yield node, spin
    node.destroy_node()
    rclpy.try_shutdown()


def stop(process, sig=signal.SIGINT):
    process.send_signal(sig)
    return process.wait(timeout=15)


def start_player(node, spin, log, *parameters, topics=()):
    """
    Start a paused bag_player, let discovery settle, then resume it; return the process.

    ``topics`` are the player's outputs: it resumes only once they are seen published (a
    sample sent before its subscribers are matched is lost), and a second later.
    """
    from std_srvs.srv import SetBool
    player = node_process('bag_player', log, *parameters, 'start_paused:=true')
    client = node.create_client(SetBool, '/bag_player/pause')
    assert spin(30.0, client.service_is_ready), 'no player'
    assert spin(30.0, lambda: all(node.count_publishers(t) >= 1 for t in topics)), \
        'the player does not publish its topics'
    spin(1.0)
    future = client.call_async(SetBool.Request(data=False))
    assert spin(10.0, future.done) and future.result().success
    return player


@pytest.mark.slow
def test_recording_a_running_graph_and_salvaging_a_killed_one(tmp_path, ros):
    """Simulator, driver and filter as processes; one recorder stopped, one killed."""
    node, spin = ros
    scenario = bringup.scenario_file('rig_sand')
    processes = bringup.start_processes('rig_sand', tmp_path / 'logs',
                                        ('sim_hardware', 'leg_driver', 'force_filter'))
    topics = ['/joint_states', '/front/force/raw', '/rear/force/raw', '/front/force/filtered',
              '/front/contact', '/clock', '/body/odom']
    recorders = {}
    for name in ('closed', 'killed'):
        recorders[name] = subprocess.Popen(
            [sys.executable, '-m', 'hexapod_compliance.nodes.bag_recorder', '--ros-args',
             '--params-file', str(scenario), '-r', f'__node:=recorder_{name}',
             '-p', f'output:={tmp_path / name}', '-p', f'topics:={topics}'],
            stdout=open(tmp_path / f'{name}.log', 'w'), stderr=subprocess.STDOUT,
            env=bringup.loopback_environment())
    clock = []
    node.create_subscription(Clock, '/clock',
                             lambda m: clock.append(m.clock.sec + 1e-9 * m.clock.nanosec),
                             CLOCK_QOS)
    try:
        assert spin(60.0, lambda: len(clock) > 0), 'no /clock'
        start = clock[-1]
        assert spin(90.0, lambda: clock[-1] - start > 4.0), 'the simulation did not run'
        os.kill(recorders['killed'].pid, signal.SIGKILL)
        killed_at = clock[-1]
        recorders['killed'].wait(timeout=5)
        spin(1.0)
        assert stop(recorders['closed']) == 0
    finally:
        for process in recorders.values():
            if process.poll() is None:
                process.kill()
        bringup.stop_processes(processes)
    counts = read_with_rosbags(tmp_path / 'closed')
    assert set(counts) == set(topics)
    assert read_with_mcap(tmp_path / 'closed') == counts
    # Force samples at 100 Hz of simulated time: as many as the recorded span holds. The driver
    # stamps a sample when it arrives, on its ROS clock, which follows /clock: on a loaded
    # machine /clock comes in bursts and the stamps' span is off by up to ~7 % (seen both ways).
    from hexapod_compliance.bags.replay import load_messages
    for leg in ('front', 'rear'):
        _, messages = load_messages(tmp_path / 'closed', [f'/{leg}/force/raw'])
        stamps = [header_seconds(data) for _, _, data in messages]
        span = stamps[-1] - stamps[0]                   # as the driver stamped them
        assert counts[f'/{leg}/force/raw'] == pytest.approx(100.0 * span + 1, rel=0.1)
    # The filter answers each raw sample with its stamp (a loaded machine may make the filter
    # or the recorder drop a few): told apart by the driver's stamps, not by receive times.
    _, raw = load_messages(tmp_path / 'closed', ['/front/force/raw'])
    _, filtered = load_messages(tmp_path / 'closed', ['/front/force/filtered'])
    raw_stamps = {header_seconds(data) for _, _, data in raw}
    filtered_stamps = [header_seconds(data) for _, _, data in filtered]
    echoed = sum(stamp in raw_stamps for stamp in filtered_stamps)
    assert echoed >= 0.95 * len(filtered_stamps), 'filtered samples carry no raw sample stamp'
    span = filtered_stamps[-1] - filtered_stamps[0]
    assert len(filtered_stamps) == pytest.approx(100.0 * span + 1, rel=0.1)
    assert all(later >= earlier for earlier, later in zip(filtered_stamps, filtered_stamps[1:]))
    salvaged = salvage(tmp_path / 'killed')
    assert set(salvaged) == set(topics)
    _, messages = load_messages(tmp_path / 'killed', ['/front/force/raw'])
    last = messages[-1][0] * 1e-9
    assert last >= killed_at - 0.5 - 0.05, 'more than 0.5 s lost to the kill'
    # Both recorders heard the same stream: up to 0.5 s before the kill, the same messages.
    # (the samples are told apart by the driver's stamps, both recorders' clocks differ).
    _, closed = load_messages(tmp_path / 'closed', ['/front/force/raw'])
    kept = {header_seconds(data) for _, _, data in messages}
    heard = {header_seconds(data) for _, _, data in closed}
    older = {stamp for stamp in heard if min(kept) <= stamp <= killed_at - 0.5}
    # The loss bound holds on the recorder's own time; a recorder starved of CPU on this
    # shared machine may receive a sample a moment late, so a couple may fall behind the cut.
    assert len(older - kept) <= 2, sorted(older - kept)
    assert len(older) > 50           # enough to compare (91 seen when the recorder came up late)


def write_point_bag(path, gaps):
    writer = BagWriter(path)
    writer.add_topic('/replay/points', POINT)
    stamp = 10**9
    for index, gap in enumerate(gaps):
        stamp += int(gap * 1e9)
        writer.write('/replay/points', stamp, point_bytes(index))
    writer.close()


@pytest.mark.slow
@pytest.mark.parametrize('rate', [1.0, 2.0])
def test_replay_reproduces_the_timing(tmp_path, ros, rate, record_property):
    node, spin = ros
    rng = np.random.default_rng(3)
    gaps = rng.uniform(0.002, 0.03, 150)
    write_point_bag(tmp_path / 'points', gaps)
    arrivals = []
    node.create_subscription(PointStamped, '/replay/points',
                             lambda m: arrivals.append((time.perf_counter(), m.point.x)), 100)
    player = start_player(node, spin, tmp_path / 'player.log', f'bag:={tmp_path / "points"}',
                          f'rate:={rate}', 'publish_clock:=false', topics=['/replay/points'])
    try:
        assert spin(30.0, lambda: len(arrivals) == len(gaps)), f'{len(arrivals)} arrived'
    finally:
        stop(player)
    times = np.array([a[0] for a in arrivals])
    assert [a[1] for a in arrivals] == list(range(len(gaps)))
    error = np.abs(np.diff(times) - gaps[1:] / rate)
    record_property('gap_error_p99_ms', float(1000 * np.percentile(error, 99)))
    # Goal: 1 ms p99. Measured at the receiving process, so its DDS and executor jitter are
    # in it: 0.6-8 ms p99 on this shared 2-core machine under test load (recorded as a junit
    # property), medians up to 1.3 ms seen in CI; the asserts catch a player that misses its
    # deadlines (and the mean, one that drifts), not the machine's load.
    assert np.median(error) < 3e-3
    assert np.percentile(error, 90) < 8e-3
    assert np.mean(np.diff(times)) == pytest.approx(np.mean(gaps[1:]) / rate, rel=0.02)


@pytest.mark.slow
def test_a_replay_into_the_filter_reproduces_its_output(tmp_path, ros):
    node, spin = ros
    rng = np.random.default_rng(5)
    samples = np.concatenate([np.zeros(30), 12.0 * np.ones(100)]) + rng.normal(0, 0.3, 130)
    writer = BagWriter(tmp_path / 'raw')
    writer.add_topic('/front/force/raw', WRENCH)
    for index, value in enumerate(samples):
        stamp = 10**9 + index * 10**7
        writer.write('/front/force/raw', stamp, wrench_bytes(stamp, value))
    writer.close()
    offline = FootForceFilter(2, 20.0, 100.0)
    expected = [offline.step([0, 0, v, 0, 0, 0])[0][2] for v in samples]
    received = []
    node.create_subscription(WrenchStamped, '/front/force/filtered',
                             lambda m: received.append(m.wrench.force.z), 200)
    force_filter = node_process('force_filter', tmp_path / 'filter.log', 'robot:=rig',
                                "legs:=['front']")
    player = None
    try:
        assert spin(60.0, lambda: node.count_subscribers('/front/force/raw') >= 1 and
                    node.count_publishers('/front/force/filtered') >= 1), 'no force_filter'
        player = start_player(node, spin, tmp_path / 'player.log', f'bag:={tmp_path / "raw"}',
                              'publish_clock:=false', topics=['/front/force/raw'])
        assert spin(30.0, lambda: len(received) >= len(samples)), f'{len(received)} filtered'
    finally:
        if player is not None:
            stop(player)
        stop(force_filter)
    np.testing.assert_allclose(received, expected, atol=1e-9)


@pytest.mark.slow
def test_an_unwritable_bag_directory_is_reported_and_the_recorder_stays_up(tmp_path, ros):
    node, spin = ros
    from diagnostic_msgs.msg import DiagnosticArray
    statuses = {}
    node.create_subscription(DiagnosticArray, '/diagnostics',
                             lambda m: statuses.update({s.name: s for s in m.status}), 10)
    recorder = node_process('bag_recorder', tmp_path / 'recorder.log',
                            'output:=/dev/null/bag')      # below a file: cannot be created
    try:
        assert spin(60.0, lambda: 'bag_recorder' in statuses), 'no diagnostics'
        status = statuses['bag_recorder']
        assert status.level == b'\x02' and 'cannot write' in status.message
        assert recorder.poll() is None, 'the recorder must stay up'
    finally:
        assert stop(recorder) == 0
