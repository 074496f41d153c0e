# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Fault campaign, processes: each node of the walking graph killed (SIGTERM, SIGKILL), restarted.

What must hold while it is down: the boards hold their position (the driver's watchdog, or the
boards' own when the driver is the one killed, or the controller's hold of its last command),
and /diagnostics says what is missing. After the restart the rig tracks and walks again. A
recorder killed mid-recording loses at most its flush period.
"""

import signal
import time

import campaign
from campaign import NODE_OF_LEG, record, walks_on
from geometry_msgs.msg import Twist
from hexapod_compliance import names
from hexapod_compliance.bags.replay import load_messages
from hexapod_compliance.bags.storage import salvage
from hexapod_compliance.hardware.protocol import BoardState, Command
from hexapod_compliance.nodes import topics
from hexapod_compliance.nodes.diagnostics_monitor import STALE
import pytest

pytestmark = [pytest.mark.graph, pytest.mark.slow]
rig_fixture, nothing_broke_fixture = campaign.fixtures()
FRONT = 'impedance_controller: front'
SEEN_AS = {   # what shows that the node is gone, in whose status: a node that misses it
    'force_filter': [(FRONT, 'no recent filtered force')],
    'impedance_controller': [('leg_driver: front board', 'command timeout'),
                             ('leg_driver: front board', 'no joint command')],
    'gait_generator': [(FRONT, 'no recent foot reference')],
    'body_accommodation': [('gait_generator: commands', 'accommodation velocity went stale')],
    'leg_driver': [(FRONT, 'joint states')],
}
RECOVERED = {    # what shows it is back: the front leg tracks, or the accommodation is fresh
    'body_accommodation': ('gait_generator: commands',
                           lambda s: 'accommodation' in s.values['fresh']),
}
HELD_BY = {
    'force_filter': 'the controller holds its last command',
    'impedance_controller': "the driver's watchdog: HOLD",
    'gait_generator': 'the controller holds its last command',
    'body_accommodation': 'nothing to hold: walks on without the accommodation',
    'leg_driver': "the boards' own setpoint timeout: HOLDING",
}


HOLD_SLACK_S = 0.1
"""The driver's HOLD may follow its command timeout by this much simulated time (its checks run
at 100 Hz, on the /clock it has taken in)."""


def seen_down(rig, name, killed):
    """
    Return ``diagnostics_monitor``'s report that ``name`` stopped reporting, or None.

    Where the node that misses a killed one was held up itself: Fast DDS's shared memory can
    stall a publisher to a killed process for a second or more (docs/faults.md), a likely cause of
    the controller's report of a killed driver coming 1.37 s after the kill, once.
    """
    return rig.wait_for_any(killed, [(f'diagnostics_monitor: {name}',
                                      lambda s: 'down?' in s.message)], 5.0)


def wait_for_hold(rig, name, killed):
    """Check that the boards hold as :data:`HELD_BY` says; return a figure for the table."""
    node = NODE_OF_LEG['front']
    monitor = rig.monitor
    if name == 'impedance_controller':
        def bus_story():
            before = [(round(t - killed.wall, 2), c.name) for t, _, c in monitor.commands
                      if killed.wall - 2.0 <= t < killed.wall]
            return (f'(the monitor gave up a connection at '
                    f'{[round(t - killed.wall, 2) for t in monitor.reopened]} s from the kill; '
                    f'board commands since the kill: '
                    f'{[c.name for t, _, c in monitor.commands if t >= killed.wall]}, in the 2 s '
                    f'before it: {before}): {rig.describe()}')
        assert rig.spin_until(lambda: any(t >= killed.wall and command is Command.HOLD
                                          for t, _, command in monitor.commands), 10.0), \
            f'no HOLD from the driver on the bus {bus_story()}'
        hold = next(t for t, _, command in monitor.commands
                    if t >= killed.wall and command is Command.HOLD)
        last = max(t for t in monitor.setpoint_times[node] if t < hold)
        after = rig.board_seconds_between(node, last, hold)
        timeout = rig.get_parameter('leg_driver', 'command_timeout_s')
        assert after <= timeout + HOLD_SLACK_S, \
            f"HOLD {after:.2f} s of the board's time after the last setpoint {bus_story()}"
        return f'HOLD ~{after:.2f} s after the last setpoint (wall: {hold - last:.2f} s)'
    if name == 'leg_driver':
        held = None

        def holding():
            nonlocal held
            held = monitor.first_heartbeat(node, killed.wall,
                                           lambda state, _: state is BoardState.HOLDING)
            return held is not None
        assert rig.spin_until(holding, 10.0), 'the boards did not hold on their own'
        last = max(t for t in monitor.setpoint_times[node] if t < held)
        after = rig.board_seconds_between(node, last, held)
        return f'boards HOLDING ~{after:.2f} s after the last setpoint'
    if name == 'body_accommodation':
        return 'walks on'
    start = killed.wall + 0.5          # its input gone, the controller still commands
    assert rig.spin_until(lambda: monitor.setpoints_between(node, start, start + 3.0) > 0 and
                          rig.watch.commands['front'][-1] > start + 1.0, 10.0), \
        (f'setpoints {monitor.setpoints_between(node, start, start + 3.0)}, last command '
         f'{rig.watch.commands["front"][-1] - start:.2f} s after start: {rig.describe()}')
    return 'last command repeated'


KILLS = [(name, sig) for name in SEEN_AS for sig in (signal.SIGKILL, signal.SIGTERM)]
"""Every node killed outright and stopped with SIGTERM (as a process manager stops it)."""


@pytest.mark.parametrize('name, sig', KILLS, ids=[f'{n}-{s.name}' for n, s in KILLS])
def test_a_killed_node_is_reported_the_boards_hold_and_a_restart_resumes(rig, name, sig):
    killed = rig.now()
    rig.expected_down.add(name)
    rig.processes[name].send_signal(sig)
    code = rig.processes[name].wait(timeout=15)
    assert code == (0 if sig == signal.SIGTERM else -signal.SIGKILL), f'{name} exit {code}'
    try:
        seen = rig.wait_for_any(killed, [(status, lambda s, text=text: text in s.message)
                                         for status, text in SEEN_AS[name]], 10.0)
        if seen is None or seen.stamp - killed.sim >= campaign.VISIBLE_WITHIN_S:
            seen = seen_down(rig, name, killed) or seen
        assert seen is not None, rig.describe()
        held = wait_for_hold(rig, name, killed)
    finally:        # restarted and waited for even when a check failed: the next tests need
        restarted = rig.now()                    # the graph walking (a HOLD asserted late once
        x_at_restart = rig.watch.odom[-1][2]     # left the next kill's controller not yet
        attempts = rig.restart(name)             # commanding: no HOLD to see)
        back = rig.wait_for_any(restarted, [RECOVERED.get(
            name, (FRONT, lambda s: s.message == 'tracking'))], 60.0)
    assert back is not None, f'{rig.describe()}; nodes: {rig.node.get_node_names()}'
    if name in ('impedance_controller', 'leg_driver'):
        enabled = rig.wait_for_status(restarted, 'leg_driver: front board',
                                      lambda s: s.message == 'ENABLED', 30.0)
        assert enabled is not None, rig.describe()
    retried = '' if attempts == 1 else f' (start-up hung, started again: {attempts} tries)'
    # The gait pauses while a leg's controller does not follow, so the held legs find their
    # references where they left them; a restarted gait goes on from where the feet stand,
    # not from the nominal stance (either would slide the body back); a landing foot's bounce
    # within CONTACT_GRACE_S does not restart its wait for every foot to stand.
    # `gait_generator: start` says so if it waits for its feet.
    walked = walks_on(rig, 3.0, 0.01)
    slid = x_at_restart - min(x for wall, _, x in rig.watch.odom if wall >= restarted.wall)
    record('process', f'{name} {sig.name}', killed, seen,
           f'{held}; restarted{retried}: {back.message} {back.time - restarted.wall:.1f} s '
           f'(wall) after; walked {walked * 1000:+.0f} mm in the next 3 s, slid back '
           f'{max(0.0, slid) * 1000:.0f} mm', 'its outputs while down')


def test_a_killed_recorder_loses_at_most_its_flush_period(rig, tmp_path):
    from hexapod_compliance.experiments.replay_timing import node_process
    bag = tmp_path / 'killed'
    readers = rig.node.count_subscribers('/feet/force/raw')
    recorder = node_process('bag_recorder', tmp_path / 'recorder.log', 'use_sim_time:=true',
                            f'output:={bag}', "topics:=['/feet/force/raw', '/joint_states']")
    try:
        assert rig.spin_until(lambda: rig.node.count_subscribers('/feet/force/raw') > readers,
                              30.0), 'the recorder did not subscribe'
        rig.graph.spin_for(3.0)
        killed = rig.now()
    finally:
        recorder.send_signal(signal.SIGKILL)
        recorder.wait(timeout=10)
    seen = rig.wait_for_status(killed, 'diagnostics_monitor: bag_recorder',
                               lambda s: s.level == STALE)
    assert seen is not None, rig.describe()
    counts = salvage(bag)
    _, messages = load_messages(bag, ['/feet/force/raw'])
    lost = killed.sim - messages[-1][0] * 1e-9
    assert counts['/feet/force/raw'] > 50 and lost <= 0.5, (counts, lost)
    record('process', 'bag_recorder SIGKILL', killed, seen,
           f'bag salvage: {counts["/feet/force/raw"]} force samples kept',
           f'the last {lost:.2f} s of the recording')


def test_a_teleop_killed_mid_command_is_followed_by_a_zero_command(rig):
    from test_insertion_teleop import Terminal
    status = 'gait_generator: commands'
    # A press moves the body for 5 s: killed as soon as the motion shows, it is mid-command.
    # (A key repeated every 0.1 s with 0.3 s nudges once ended its nudge, and sent the zero,
    # before the kill on a loaded machine: the test then saw no command stopped mid-way.)
    terminal = Terminal(nudge_s=5.0)
    try:
        def hold_w():                               # a held key repeats: body forward
            terminal.read()
            terminal.press('w')

        sent = []                                   # (wall time, x) of every /cmd_vel
        began = time.monotonic()

        def obeyed():
            """
            Return whether a forward command came just now and the gait's last report has it.

            The gait's process may discover the new teleop later than the test does: a
            command the gait never had cannot be the one it drops when the teleop is killed.
            """
            report = rig.watch.latest(status)
            return bool(sent) and sent[-1][1] > 0.0 and time.monotonic() - sent[-1][0] < 0.2 \
                and report is not None and report.time >= began and \
                'cmd_vel' in report.values['fresh']

        listener = rig.node.create_subscription(
            Twist, names.CMD_VEL, lambda m: sent.append((time.monotonic(), m.linear.x)),
            topics.COMMAND_QOS)
        assert rig.graph.spin_until(obeyed, 30.0, every=hold_w, period=0.1), \
            f'{terminal.screen}; {len(sent)} commands sent; {rig.describe()}'
        killed = rig.now()
        terminal.process.kill()
        terminal.process.wait()
        rig.graph.spin_for(0.2)
        rig.node.destroy_subscription(listener)
        last = [x for wall, x in sent if wall <= killed.wall]
        assert last and last[-1] > 0.0, f'the teleop was not mid-command when killed: {last[-3:]}'
        seen = rig.wait_for_status(killed, status,
                                   lambda s: 'stopped mid-command' in s.message)
        dropped = rig.wait_for_status(killed, status,
                                      lambda s: 'cmd_vel' not in s.values['fresh'])
        assert dropped is not None
        record('operator', 'insertion_teleop SIGKILL while a key is held', killed, seen,
               f'/cmd_vel dropped after {dropped.stamp - killed.sim:.2f} s (velocity_timeout_s):'
               ' zero from then on', 'nothing')
    finally:
        terminal.close()
    walks_on(rig)
