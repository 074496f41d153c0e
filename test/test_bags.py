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

from builtin_interfaces.msg import Time
from conftest import fresh_ros_domain
from hexapod_compliance import bringup, names
from hexapod_compliance.bags.gaps import GapWatch
from hexapod_compliance.bags.replay import parse_remaps, ReplayTimeline
from hexapod_compliance.bags.storage import BagError, BagWriter, salvage, TYPESTORE
from hexapod_compliance.dds_environment import local_environment
from hexapod_compliance.experiments import replay_timing
from hexapod_compliance.nodes.messages import feet_wrench_message, stamp_seconds
from hexapod_compliance.nodes.topics import CLOCK_QOS
from hexapod_compliance.robot_messages import feet_wrenches
from hexapod_compliance.sensing.foot_force import FootForceFilter
import numpy as np
import pytest
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import MultiDOFJointState

pytestmark = pytest.mark.graph

WRENCH = 'geometry_msgs/msg/WrenchStamped'
FEET = 'sensor_msgs/msg/MultiDOFJointState'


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


def feet_bytes(stamp_ns, fz):
    """Return a serialized ``/feet/force/*`` message with the front foot's force ``fz``."""
    stamp = Time(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
    return serialize_message(feet_wrench_message(stamp, {'front': ((0.0, 0.0, fz),
                                                                   (0.0, 0.0, 0.0))}))


def header_seconds(data, message_type=WRENCH):
    """Return the header stamp (s) of a serialized message (WrenchStamped by default)."""
    stamp = TYPESTORE.deserialize_cdr(data, message_type).header.stamp
    return stamp_seconds(stamp)


def read_with_mcap(path):
    """Count messages per topic with the mcap reader and its ROS 2 decoder, file by file."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    counts = {}
    files = sorted(Path(path).glob('*.mcap'))
    assert files, f'no .mcap file in {path}'
    for file in files:
        with open(file, 'rb') as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for _, channel, _, decoded in reader.iter_decoded_messages():
                assert decoded is not None
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
    return counts


def recorded_gaps(path):
    """Return ``[(topic, {key: value})]`` of the gaps the recorder wrote into the bag ``path``."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    gaps = []
    for file in sorted(Path(path).glob('*.mcap')):
        with open(file, 'rb') as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for _, _, _, decoded in reader.iter_decoded_messages(topics=[names.BAG_GAPS]):
                gaps += [(status.hardware_id, {v.key: v.value for v in status.values})
                         for status in decoded.status]
    return gaps


def bag_information(path):
    import yaml
    text = (Path(path) / 'metadata.yaml').read_text(encoding='utf-8')
    return yaml.safe_load(text)['rosbag2_bagfile_information']


def read_with_rosbags(path):
    from rosbags.highlevel import AnyReader
    counts = {}
    with AnyReader([Path(path)], default_typestore=TYPESTORE) as reader:
        for connection, _, data in reader.messages():
            reader.deserialize(data, connection.msgtype)
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
    return counts


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
@pytest.mark.parametrize('split_s, kept', [(0, 600), (2, 800)])
def test_a_killed_recording_is_salvaged_up_to_its_last_flush(tmp_path, storage, split_s, kept):
    """100 Hz for 10 s, flushed at 6 s, killed at 10 s; split every 2 s, 8 s are in files."""
    path = tmp_path / 'killed'
    code = textwrap.dedent(f"""
        import os
        from hexapod_compliance.bags.storage import BagWriter
        from test_bags import wrench_bytes
        writer = BagWriter({str(path)!r}, {storage!r}, max_file_duration_ns={split_s} * 10**9)
        writer.add_topic('/tool/wrench', {WRENCH!r})
        for i in range(1000):
            writer.write('/tool/wrench', i * 10**7, wrench_bytes(i * 10**7, i))
            if i == 599:
                writer.flush()
        os._exit(0)                        # as abrupt as SIGKILL: nothing closes
    """)
    subprocess.run([sys.executable, '-c', code], check=True, cwd=Path(__file__).parent)
    assert (path / 'metadata.yaml').exists() == bool(split_s)    # lists the finished files
    assert salvage(path) == {'/tool/wrench': kept}
    assert read_with_rosbags(path) == {'/tool/wrench': kept}
    if storage == 'mcap':
        assert read_with_mcap(path) == {'/tool/wrench': kept}
    information = bag_information(path)
    assert information['message_count'] == kept
    assert len(information['relative_file_paths']) == (5 if split_s else 1)
    assert all((path / name).exists() for name in information['relative_file_paths'])
    assert salvage(path) == {}                         # a closed bag is left alone


SPLIT_STEPS = [('Writer', 'close'), ('Path', 'rename'), ('Path', 'unlink'), ('Path', 'rmdir'),
               ('storage', 'write_metadata'), ('BagWriter', '_open_file')]


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
@pytest.mark.parametrize('owner, step', SPLIT_STEPS)
def test_a_recording_killed_in_the_middle_of_a_split_loses_nothing(tmp_path, storage, owner, step):
    """
    File 0 is finished (200 messages), file 1 holds 100 when its split is killed after ``step``.

    Each step leaves the disk in another state: the file closed in its sub-directory, moved up
    but not listed in ``metadata.yaml``, listed but the next file not yet begun, and so on.
    """
    path = tmp_path / 'killed'
    code = textwrap.dedent(f"""
        import os
        from pathlib import Path
        from rosbags.rosbag2 import Writer
        from hexapod_compliance.bags import storage
        from hexapod_compliance.bags.storage import BagWriter
        from test_bags import wrench_bytes
        owner = {owner}
        original = getattr(owner, {step!r})
        armed = False

        def killed_after(*args, **kwargs):
            result = original(*args, **kwargs)
            if armed:
                os._exit(0)                # as abrupt as SIGKILL: nothing closes
            return result

        setattr(owner, {step!r}, killed_after)
        writer = BagWriter({str(path)!r}, {storage!r})
        writer.add_topic('/tool/wrench', {WRENCH!r})
        for i in range(300):
            if i == 200:
                writer.split()
            writer.write('/tool/wrench', i * 10**7, wrench_bytes(i * 10**7, i))
        writer.flush()
        armed = True
        writer.split()
        raise SystemExit('the split was not killed')
    """)
    subprocess.run([sys.executable, '-c', code], check=True, cwd=Path(__file__).parent)
    listed = step == 'write_metadata'                  # both files listed: a valid bag already
    assert salvage(path) == ({} if listed else {'/tool/wrench': 300})
    assert read_with_rosbags(path) == {'/tool/wrench': 300}
    from hexapod_compliance.bags.replay import load_messages
    _, messages = load_messages(path, ['/tool/wrench'])
    assert [header_seconds(data) for _, _, data in messages] == \
        pytest.approx([i * 0.01 for i in range(300)])   # each once, in order
    information = bag_information(path)
    suffix = '.mcap' if storage == 'mcap' else '.db3'
    assert information['relative_file_paths'][:2] == [f'killed_{i}{suffix}' for i in range(2)]
    assert all((path / name).exists() for name in information['relative_file_paths'])
    assert not [item for item in path.iterdir() if item.is_dir()]
    assert salvage(path) == {}                         # mended: left alone from now on


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_a_bag_is_split_by_duration_into_files_that_read_as_one(tmp_path, storage):
    writer = BagWriter(tmp_path / 'split', storage, max_file_duration_ns=2 * 10**9)
    writer.add_topic('/tool/wrench', WRENCH)
    for i in range(500):                               # 5 s at 100 Hz
        if i == 250:
            writer.add_topic('/spare/wrench', WRENCH)  # a topic that appears later
        stamp = i * 10**7
        writer.write('/tool/wrench', stamp, wrench_bytes(stamp, i))
        if i >= 250:
            writer.write('/spare/wrench', stamp, wrench_bytes(stamp, -i))
    writer.close()
    information = bag_information(tmp_path / 'split')
    suffix = '.mcap' if storage == 'mcap' else '.db3'
    assert information['relative_file_paths'] == [f'split_{i}{suffix}' for i in range(3)]
    assert [f['message_count'] for f in information['files']] == [200, 350, 200]
    assert all(f['duration']['nanoseconds'] < 2 * 10**9 for f in information['files'])
    assert information['duration']['nanoseconds'] == 499 * 10**7
    expected = {'/tool/wrench': 500, '/spare/wrench': 250}
    assert read_with_rosbags(tmp_path / 'split') == expected
    if storage == 'mcap':
        assert read_with_mcap(tmp_path / 'split') == expected
    from hexapod_compliance.bags.replay import load_messages
    _, messages = load_messages(tmp_path / 'split', ['/tool/wrench'])
    assert [header_seconds(data) for _, _, data in messages] == \
        pytest.approx([i * 0.01 for i in range(500)])   # in order across the files


def test_a_bag_is_split_by_size_at_its_flushes(tmp_path):
    limit = 20_000
    writer = BagWriter(tmp_path / 'split', max_file_bytes=limit)
    writer.add_topic('/tool/wrench', WRENCH)
    for i in range(2000):
        writer.write('/tool/wrench', i * 10**7, wrench_bytes(i * 10**7, i))
        if i % 50 == 49:
            writer.flush()
    writer.close()
    information = bag_information(tmp_path / 'split')
    sizes = [(tmp_path / 'split' / name).stat().st_size
             for name in information['relative_file_paths']]
    assert len(sizes) > 3
    assert all(limit <= size < 2 * limit for size in sizes[:-1]), sizes
    assert read_with_mcap(tmp_path / 'split') == {'/tool/wrench': 2000}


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
    with pytest.raises(BagError, match='>= 0'):
        BagWriter(tmp_path / 'negative', max_file_bytes=-1)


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

def test_a_steady_topic_that_falls_silent_is_a_gap_and_a_slow_one_is_not():
    watch = GapWatch(gap_s=1.0)
    arrivals = [0.01 * k for k in range(100)] + [3.0 + 0.01 * k for k in range(10)]
    gaps = [watch.arrived('/body/odom', t, int(t * 1e9)) for t in arrivals]
    found = [gap for gap in gaps if gap is not None]
    assert len(found) == 1 and found[0].topic == '/body/odom'
    assert found[0].length_s == pytest.approx(3.0 - 0.99)
    assert found[0].start_stamp_ns == int(0.99 * 1e9) and watch.found == found
    for t in (0.0, 5.0, 12.0, 30.0, 31.0, 60.0):        # a topic sent on change, seconds apart
        assert watch.arrived('/emergency_stopped', t, int(t * 1e9)) is None
    assert [gap.topic for gap in watch.open_gaps(3.09 + 1.5)] == ['/body/odom']
    assert watch.open_gaps(3.09 + 0.5) == [], 'not yet over gap_s'


@pytest.fixture
def ros(request):
    fresh_ros_domain()
    import rclpy
    rclpy.init()
    node = rclpy.create_node('bag_test_probe')
    from rclpy.executors import SingleThreadedExecutor
    executor = SingleThreadedExecutor()
    executor.add_node(node)

    yield node, lambda seconds, until=None: replay_timing.spin_until(executor, seconds, until)
    node.destroy_node()
    rclpy.try_shutdown()


def stop(process, sig=signal.SIGINT):
    process.send_signal(sig)
    return process.wait(timeout=15)


@pytest.mark.slow
def test_recording_a_running_graph_and_salvaging_a_killed_one(tmp_path, ros):
    """Simulator, driver and filter as processes; one recorder stopped, one killed."""
    node, spin = ros
    scenario = bringup.scenario_file('rig_sand')
    processes = bringup.start_processes('rig_sand', tmp_path / 'logs', bringup.each_alone(
        ('sim_hardware', 'leg_driver', 'force_filter')))
    topics = ['/joint_states', '/feet/force/raw', '/feet/force/filtered', '/front/contact',
              '/clock', '/body/odom']
    recorders = {}
    for name, split_s in (('closed', 0.0), ('killed', 1.5)):    # the killed one split in files
        recorders[name] = subprocess.Popen(
            [sys.executable, '-m', 'hexapod_compliance.nodes.bag_recorder', '--ros-args',
             '--params-file', str(scenario), '-r', f'__node:=recorder_{name}',
             '-p', f'output:={tmp_path / name}', '-p', f'topics:={topics}',
             '-p', f'max_bag_duration_s:={split_s}'],
            stdout=open(tmp_path / f'{name}.log', 'w'), stderr=subprocess.STDOUT,
            env=local_environment())
    clock = []
    node.create_subscription(Clock, '/clock',
                             lambda m: clock.append(stamp_seconds(m.clock)),
                             CLOCK_QOS)
    try:
        assert spin(60.0, lambda: len(clock) > 0), 'no /clock'
        start = clock[-1]
        assert spin(90.0, lambda: clock[-1] - start > 4.0), 'the simulation did not run'

        def finished_files():             # metadata.yaml is rewritten at each split
            import yaml
            try:
                return len(bag_information(tmp_path / 'killed')['files'])
            except (OSError, KeyError, TypeError, yaml.YAMLError):
                return 0
        # Two files finished before the kill (a recorder that subscribed late on a loaded
        # machine had finished only one after 4 s of simulated time: seen in CI).
        assert spin(60.0, lambda: finished_files() >= 2), 'the killed recorder never split'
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
    # A publisher to the SIGKILLed recorder can stall a second or more (Fast DDS's shared
    # memory, docs/faults.md): the closed bag, stopped a second after the kill, may then hold
    # gaps, none before the kill.
    assert set(counts) - {names.BAG_GAPS} == set(topics)
    for topic, gap in recorded_gaps(tmp_path / 'closed'):
        assert int(gap['from_ns']) * 1e-9 >= killed_at - 0.5, \
            f'a gap in {topic} before the kill at {killed_at:.2f} s: {gap}'
    assert read_with_mcap(tmp_path / 'closed') == counts
    # Force samples at 100 Hz of simulated time: as many as the recorded span holds. The driver
    # stamps a sample when it arrives, on its ROS clock, which follows /clock: on a loaded
    # machine /clock comes in bursts and the stamps' span is off by up to ~7 % (seen both ways).
    from hexapod_compliance.bags.replay import load_messages
    _, messages = load_messages(tmp_path / 'closed', ['/feet/force/raw'])
    stamps = [header_seconds(data, FEET) for _, _, data in messages]
    span = stamps[-1] - stamps[0]                       # as the driver stamped them
    assert counts['/feet/force/raw'] == pytest.approx(100.0 * span + 1, rel=0.1)
    feet = [TYPESTORE.deserialize_cdr(data, FEET).joint_names for _, _, data in messages]
    assert sum(sorted(names) == ['front_foot', 'rear_foot'] for names in feet) >= \
        0.95 * len(feet), 'the feet of a cycle go out in one message'
    # The filter answers each raw sample with its stamp (a loaded machine may make the filter
    # or the recorder drop a few): told apart by the driver's stamps, not by receive times.
    _, filtered = load_messages(tmp_path / 'closed', ['/feet/force/filtered'])
    raw_stamps = stamps
    filtered_stamps = [header_seconds(data, FEET) for _, _, data in filtered]
    # Within the stamps both topics were recorded for (the recorder subscribes to one topic
    # after the other: 0.28 s of filtered samples came before the first raw one once), before
    # the other recorder's SIGKILL: Fast DDS's shared memory can then stall a publisher to it
    # for a second or more (docs/faults.md), the filter's input queue overflows.
    first = max(raw_stamps[0], filtered_stamps[0])
    last = min(raw_stamps[-1], filtered_stamps[-1], killed_at)
    answered = [stamp for stamp in filtered_stamps if first <= stamp <= last]
    recorded = [stamp for stamp in raw_stamps if first <= stamp <= last]
    recorded_stamps = set(recorded)
    echoed = sum(stamp in recorded_stamps for stamp in answered)
    assert echoed >= 0.95 * len(answered), 'filtered samples carry no raw sample stamp'
    # As many as the raw samples there. Not 100 Hz times their span: the stamps come from a
    # /clock that arrives in bursts on a loaded machine, so samples share stamps and their
    # density per stamped second varies (308 and 406 filtered samples against 355 and 365 so
    # expected, in two runs of the suite, the raw ones within 10 %).
    assert len(answered) == pytest.approx(len(recorded), rel=0.05)
    assert all(later >= earlier for earlier, later in zip(filtered_stamps, filtered_stamps[1:]))
    assert len(bag_information(tmp_path / 'killed')['files']) >= 2, 'finished files listed'
    salvaged = salvage(tmp_path / 'killed')
    assert set(salvaged) == set(topics)
    assert read_with_mcap(tmp_path / 'killed') == read_with_rosbags(tmp_path / 'killed')
    _, messages = load_messages(tmp_path / 'killed', ['/feet/force/raw'])
    last = messages[-1][0] * 1e-9
    assert last >= killed_at - 0.5 - 0.05, 'more than 0.5 s lost to the kill'
    # Both recorders heard the same stream: up to 0.5 s before the kill, the same messages.
    # (the samples are told apart by the driver's stamps, both recorders' clocks differ).
    kept = {header_seconds(data, FEET) for _, _, data in messages}
    heard = set(raw_stamps)
    older = {stamp for stamp in heard if min(kept) <= stamp <= killed_at - 0.5}
    # The loss bound holds on the recorder's own time; a recorder starved of CPU on this
    # shared machine may receive a sample a moment late, so a couple may fall behind the cut.
    assert len(older - kept) <= 2, sorted(older - kept)
    assert len(older) > 50           # enough to compare (91 seen when the recorder came up late)


@pytest.mark.slow
def test_the_recorder_keeps_every_message_of_a_500_hz_topic_while_the_hexapod_graph_runs(
        tmp_path, ros):
    """Counted against the publisher's sequence numbers (std_msgs/UInt64 0, 1, 2, ...)."""
    node, spin = ros
    from hexapod_compliance.bags.replay import load_messages
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import UInt64
    processes = bringup.start_processes('hexapod_flat', tmp_path / 'logs')
    publisher = node.create_publisher(
        UInt64, '/sequence', QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    recorder = replay_timing.node_process('bag_recorder', tmp_path / 'recorder.log',
                                          f'output:={tmp_path / "sequence"}',
                                          "topics:=['/sequence']")
    clock = []
    node.create_subscription(Clock, '/clock', lambda m: clock.append(stamp_seconds(m.clock)),
                             CLOCK_QOS)
    sent, period, rates = 0, 1.0 / 500.0, []
    try:
        assert spin(60.0, lambda: publisher.get_subscription_count() >= 1), 'no recorder'
        assert spin(60.0, lambda: len(clock) > 1 and clock[-1] > 3.0), 'the hexapod did not run'
        start = time.monotonic()
        due = start
        while time.monotonic() < start + 10.0:
            if time.monotonic() >= due:
                publisher.publish(UInt64(data=sent))
                sent += 1
                due += period
            spin(max(0.0, min(period, due - time.monotonic())))
        rates.append(sent / (time.monotonic() - start))
        spin(1.0)                                         # the last ones reach the recorder
    finally:
        recorder_code = stop(recorder)
        bringup.stop_processes(processes)
    assert recorder_code == 0
    assert rates[0] == pytest.approx(500.0, rel=0.05), rates
    _, messages = load_messages(tmp_path / 'sequence', ['/sequence'])
    numbers = [TYPESTORE.deserialize_cdr(data, 'std_msgs/msg/UInt64').data
               for _, _, data in messages]
    assert numbers == list(range(sent)), f'{sent - len(numbers)} of {sent} lost'


@pytest.mark.slow
@pytest.mark.parametrize('rate', [1.0, 2.0])
def test_replay_reproduces_the_timing(tmp_path, ros, rate, record_property):
    node, spin = ros
    gaps = np.random.default_rng(3).uniform(0.002, 0.03, 150)
    figures = replay_timing.measure_replay(node, spin, tmp_path, gaps, rate)
    assert figures['received'] == list(range(len(gaps))), 'lost or out of order'
    late = figures['player_late_ms']
    error = figures['receiver_error_s']
    for key, value in late.items():
        record_property(f'player_late_{key}_ms', value)
    record_property('receiver_gap_error_p99_ms', float(1000 * np.percentile(error, 99)))
    # Goal: 1 ms p99. `hexapod-compliance bench` prints the player's own lateness and the
    # receiver's gap error side by side (docs/design.md, Bags); on this shared 2-core machine
    # under test load the receiver's p99 has been 0.6-8 ms. The asserts catch a player that
    # misses its deadlines or drifts, not the machine's load.
    assert late['p50'] < 1.0, late
    assert np.median(error) < 3e-3
    assert np.mean(figures['arrival_gaps_s']) == pytest.approx(np.mean(gaps[1:]) / rate,
                                                               rel=0.02)


@pytest.mark.slow
def test_a_replay_into_the_filter_reproduces_its_output(tmp_path, ros):
    node, spin = ros
    rng = np.random.default_rng(5)
    samples = np.concatenate([np.zeros(30), 12.0 * np.ones(100)]) + rng.normal(0, 0.3, 130)
    writer = BagWriter(tmp_path / 'raw')
    writer.add_topic('/feet/force/raw', FEET)
    for index, value in enumerate(samples):
        stamp = 10**9 + index * 10**7
        writer.write('/feet/force/raw', stamp, feet_bytes(stamp, value))
    writer.close()
    offline = FootForceFilter(2, 20.0, 100.0)
    expected = [offline.step([0, 0, v, 0, 0, 0])[0][2] for v in samples]
    received = []
    filtered = node.create_subscription(
        MultiDOFJointState, '/feet/force/filtered',
        lambda m: received.append(feet_wrenches(m)['front'][2]), 200)
    force_filter = replay_timing.node_process('force_filter', tmp_path / 'filter.log',
                                              'robot:=rig', "legs:=['front']")
    player = None
    try:
        # Matched, not only seen in the graph: a CI run once received nothing of the replay.
        assert spin(60.0, lambda: filtered.get_publisher_count() >= 1), 'no force_filter'
        player = replay_timing.start_player(
            node, spin, tmp_path / 'player.log', f'bag:={tmp_path / "raw"}',
            'publish_clock:=false', topics=['/feet/force/raw'])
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
    recorder = replay_timing.node_process('bag_recorder', tmp_path / 'recorder.log',
                                          'output:=/dev/null/bag')   # below a file: refused
    try:
        assert spin(60.0, lambda: 'bag_recorder' in statuses), 'no diagnostics'
        status = statuses['bag_recorder']
        assert status.level == b'\x02' and 'cannot write' in status.message
        assert recorder.poll() is None, 'the recorder must stay up'
    finally:
        assert stop(recorder) == 0


@pytest.mark.slow
def test_a_topic_that_stops_and_comes_back_leaves_its_gap_in_the_bag(tmp_path, ros):
    """The publisher pauses 2 s: the recorder goes on, and the bag has the gap, read by mcap."""
    node, spin = ros
    from std_msgs.msg import Header
    publisher = node.create_publisher(Header, '/station/beat', 10)
    recorder = replay_timing.node_process(
        'bag_recorder', tmp_path / 'recorder.log', f'output:={tmp_path / "bag"}',
        'topic_regex:=/station/beat', 'discovery_period_s:=0.1')
    try:
        assert spin(30.0, lambda: publisher.get_subscription_count() > 0), 'no recorder'
        sent = 0
        for pause_after in (100, 100):
            for _ in range(pause_after):
                publisher.publish(Header(frame_id=str(sent)))
                sent += 1
                spin(0.01)
            spin(2.0)
    finally:
        assert stop(recorder) == 0
    counts = read_with_mcap(tmp_path / 'bag')
    assert counts['/station/beat'] == sent, 'the recorder lost messages around the gap'
    gaps = recorded_gaps(tmp_path / 'bag')
    # The first pause ends with the second burst; the second lasts until the bag is closed.
    assert [topic for topic, _ in gaps] == ['/station/beat', '/station/beat']
    assert 1.8 < float(gaps[0][1]['length_s']) < 3.0, gaps
    assert int(gaps[0][1]['from_ns']) < int(gaps[0][1]['to_ns'])


FILLED_DISK = textwrap.dedent("""
    import resource, runpy, sys
    limit = int(sys.argv[1])             # files may not grow past this: writes fail with EFBIG
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    sys.argv = ['bag_recorder'] + sys.argv[2:]
    runpy.run_module('hexapod_compliance.nodes.bag_recorder', run_name='__main__')
""")


@pytest.mark.slow
def test_a_disk_that_fills_up_stops_the_recording_with_an_error_and_keeps_what_was_written(
        tmp_path, ros):
    """The recorder's files may not exceed 64 kB (RLIMIT_FSIZE): a full disk, for one process."""
    node, spin = ros
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import WrenchStamped
    from hexapod_compliance.nodes.messages import wrench_message
    statuses = []
    node.create_subscription(DiagnosticArray, '/diagnostics', lambda m: statuses.extend(
        s for s in m.status if s.name == 'bag_recorder'), 10)
    publisher = node.create_publisher(WrenchStamped, '/tool/wrench', 100)
    recorder = subprocess.Popen(
        [sys.executable, '-c', FILLED_DISK, '65536', '--ros-args', '-p',
         f'output:={tmp_path / "full"}', '-p', "topics:=['/tool/wrench']"],
        stdout=open(tmp_path / 'recorder.log', 'w'), stderr=subprocess.STDOUT,
        env=local_environment())
    try:
        assert spin(60.0, lambda: node.count_subscribers('/tool/wrench') >= 1), 'no recorder'
        sent = 0
        while not any(s.level == b'\x02' for s in statuses) and sent < 20000:
            publisher.publish(wrench_message(node.get_clock().now().to_msg(), 'tool',
                                             (0.0, 0.0, float(sent)), (0.0, 0.0, 0.0)))
            sent += 1
            spin(0.001)
        errors = [s for s in statuses if s.level == b'\x02']
        assert errors, f'no error reported after {sent} messages'
        assert 'cannot write' in errors[0].message and 'too large' in errors[0].message
        reported = len(statuses)
        assert spin(5.0, lambda: len(statuses) > reported + 1), 'the recorder stopped reporting'
        assert recorder.poll() is None, 'the recorder must stay up'
    finally:
        assert stop(recorder) == 0
    assert 'bag salvage' in (tmp_path / 'recorder.log').read_text()
    salvage(tmp_path / 'full')
    kept = read_with_rosbags(tmp_path / 'full')['/tool/wrench']
    assert 0 < kept < sent
    assert read_with_mcap(tmp_path / 'full') == {'/tool/wrench': kept}
