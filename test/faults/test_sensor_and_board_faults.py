# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Fault campaign, sensors and boards: injected into the simulated boards of the walking rig.

Each fault goes in through ``sim_hardware``'s ``fault`` parameter while the graph runs; the
test measures how soon ``/diagnostics`` shows it, checks that it is over afterwards and that
the rig walks on. After every test: no node died, no setpoint outside the joint limits.
"""

import campaign
from campaign import record, walked_in, walks_on
import numpy as np
import pytest

pytestmark = [pytest.mark.graph, pytest.mark.slow]
rig_fixture, nothing_broke_fixture = campaign.fixtures()


def test_an_invalid_force_reading_is_refused_held_and_reported(rig):
    injected = rig.inject('front:invalid:0.5')
    seen = rig.wait_for_status(injected, 'leg_driver: front board',
                               lambda s: 'SENSOR' in s.message)
    held = rig.wait_for_status(injected, 'impedance_controller: front',
                               lambda s: 'no recent filtered force' in s.message)
    assert held is not None, rig.describe()
    back = rig.wait_for_status(injected.wall + 0.6, 'impedance_controller: front',
                               lambda s: s.message == 'tracking', 10.0)
    assert back is not None, rig.describe()
    rejected = rig.watch.latest('leg_driver: CAN bus').values
    assert int(rejected['rejected_malformed']) > 0
    record('sensor', 'invalid reading (NaN on the board), 0.5 s', injected, seen,
           f'tracking again {back.stamp - injected.sim:.1f} s after', '0.5 s of force samples')
    walks_on(rig)


def test_a_force_spike_is_reported(rig):
    # A reading replaced by 35 N is a jump above jump_threshold_n (20 N) only on a foot that
    # carries less than 15 N: the rig's ~24 N are shared, so one of the two feet always does
    # (a 35 N reading on a foot that carries 24 N is an 11 N step, as walking makes them).
    injected = rig.inject('front:spike:0.03:35')
    rig.inject('rear:spike:0.03:35')
    seen = rig.wait_for_any(injected, [(f'force_filter: {leg}', lambda s: 'jumps' in s.message)
                                       for leg in ('front', 'rear')])
    assert seen is not None, rig.describe()
    back = rig.wait_for_status(injected.wall + 0.1, seen.name, lambda s: s.message == 'ok', 5.0)
    assert back is not None
    record('sensor', 'spike to 35 N, 30 ms, on both feet', injected, seen,
           f'ok again {back.stamp - injected.sim:.1f} s after (passed to the filter)')


def test_a_frozen_sensor_is_reported_and_its_return_seen(rig):
    injected = rig.inject('rear:freeze:1.5')
    seen = rig.wait_for_status(injected, 'force_filter: rear', lambda s: 'frozen' in s.message)
    back = rig.wait_for_status(injected.wall + 1.5, 'force_filter: rear',
                               lambda s: s.message == 'ok', 5.0)
    assert back is not None
    record('sensor', 'frozen reading, 1.5 s', injected, seen,
           f'ok again {back.stamp - injected.sim:.1f} s after')
    walks_on(rig)


# The shortest is 0.15 s: a gap is judged by the samples' stamps, which move in /clock's 10 ms
# steps and with the graph's delays, so a dropout near max_sample_gap_s (0.08 s) can go unseen.
@pytest.mark.parametrize('seconds', [0.15, 0.5, 2.0])
def test_a_force_dropout_holds_the_leg_and_it_tracks_again_when_the_sensor_returns(
        rig, seconds):
    injected = rig.inject(f'front:dropout:{seconds}')
    seen = rig.wait_for_any(injected, [
        ('force_filter: front', lambda s: 'samples missing' in s.message),
        ('impedance_controller: front', lambda s: 'no recent filtered force' in s.message)],
        10.0)
    back = rig.wait_for_status(injected.wall + seconds + 0.1, 'impedance_controller: front',
                               lambda s: s.message == 'tracking', 10.0)
    assert back is not None, rig.describe()
    # The gait pauses while the leg holds (before that pause the rig slid back 46 mm once
    # after 2 s: the held leg caught up with a gait that had gone on).
    walked = walked_in(rig, 1.5)
    record('sensor', f'dropout {seconds:g} s', injected, seen,
           f'tracking again {back.stamp - injected.sim:.1f} s after; walked '
           f'{walked * 1000:+.0f} mm in the next 1.5 s', f'{seconds:g} s of samples')
    assert walked > 0.005, f'walked {walked * 1000:.1f} mm: {rig.describe()}'


def test_a_stopped_heartbeat_stops_the_commands_to_that_board_until_it_returns(rig):
    from hexapod_compliance.hardware.protocol import BoardState
    node = 2
    # Longer than the driver's heartbeat timeout plus the board's setpoint timeout (0.5 + 0.5 s)
    # and the latency of the last setpoint: with 1 s the board held only ~0.1 s before its
    # heartbeat came back, and a slow setpoint made the first heartbeat ENABLED (seen).
    silent_s = 1.5
    injected = rig.inject(f'rear:heartbeat:{silent_s}')
    seen = rig.wait_for_status(injected, 'leg_driver: rear board',
                               lambda s: 'no heartbeat' in s.message)
    assert seen is not None, rig.describe()
    back = rig.wait_for_status(injected.wall + silent_s, 'leg_driver: rear board',
                               lambda s: s.message == 'ENABLED', 10.0)
    assert back is not None, rig.describe()
    returned = None

    def heard_again():                  # the monitor's thread may lag behind the diagnostics
        nonlocal returned
        returned = rig.monitor.first_heartbeat(node, seen.time, lambda state, faults: True)
        return returned is not None
    assert rig.spin_until(heard_again, 10.0), 'the bus monitor never heard the board again'
    # Blind: on the monitor's own clock, from the driver's heartbeat timeout (simulated time,
    # mapped to the monitor's through the odometry's arrivals: the pace varies under load)
    # after the last heartbeat before the gap, with 0.2 s for its check and the bus clients'
    # jitter (a setpoint can follow the timeout by over 0.1 s), to the return. Not from the
    # diagnostics' arrival: the monitor's client lags them, and setpoints sent before the
    # timeout would count as blind.
    from hexapod_compliance.nodes.leg_driver import TUNABLE
    timeout_s = next(spec.default for spec in TUNABLE if spec.name == 'heartbeat_timeout_s')
    silent_from = max(t for t, _, _ in rig.monitor.heartbeats[node] if t < returned)
    walls, sims = np.array([(wall, sim) for wall, sim, _ in rig.watch.odom
                            if wall >= silent_from - 1.0]).T
    blind_from = float(np.interp(np.interp(silent_from, walls, sims) + timeout_s + 0.2,
                                 sims, walls))
    assert returned - blind_from > 0.3, 'the heartbeat stop was not seen on the bus'
    assert rig.monitor.setpoints_between(node, blind_from, returned) == 0, \
        ('commanded blind', [round(t - blind_from, 3) for t in rig.monitor.setpoint_times[node]
                             if blind_from <= t < returned])
    # Within a second of the monitor's time from its first heartbeat (the monitor's client
    # may lag the driver's diagnostics by a second or more on a loaded machine).
    assert rig.spin_until(lambda: rig.monitor.setpoints_between(
        node, returned, returned + 1.0) > 0, 10.0), 'not commanded again'
    held = rig.monitor.first_heartbeat(node, seen.time,
                                       lambda state, faults: state is BoardState.HOLDING)
    assert held is not None and held - returned < 0.05, 'the board did not hold on its own'
    record('board', f'heartbeat stops, {silent_s:g} s', injected, seen,
           f'ENABLED again {back.stamp - injected.sim:.1f} s after',
           'no setpoints to it while silent; it held on its own timeout')
    walks_on(rig)


def test_a_board_that_resets_is_reported_and_enabled_again_by_the_operator(rig):
    from std_srvs.srv import SetBool
    injected = rig.inject('rear:reset:0')
    seen = rig.wait_for_status(injected, 'leg_driver: rear board',
                               lambda s: 'WATCHDOG_RESET' in s.message)
    assert seen is not None, rig.describe()
    client = rig.node.create_client(SetBool, '/leg_driver/enable')
    assert rig.spin_until(client.service_is_ready, 10.0)
    future = client.call_async(SetBool.Request(data=True))
    assert rig.spin_until(future.done, 10.0) and future.result().success
    enabled = rig.now()
    back = rig.wait_for_status(enabled, 'leg_driver: rear board',
                               lambda s: s.message == 'ENABLED', 10.0)
    assert back is not None, rig.describe()
    tracking = rig.wait_for_status(back.time, 'impedance_controller: rear',
                                   lambda s: s.message == 'tracking', 10.0)
    assert tracking is not None, rig.describe()
    # Not asserted: where the rig goes next. The enable resets every board (RESET, ENABLE),
    # and a leg that hung unpowered meanwhile may have let the rig slip: measured, shown.
    walked = walked_in(rig, 4.0)
    record('board', 'board reset', injected, seen,
           f'after /leg_driver/enable: ENABLED {back.stamp - enabled.sim:.1f} s later, '
           f'tracking; walked {walked * 1000:+.0f} mm in the next 4 s',
           'the leg was unpowered until enabled')
