# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Fault campaign, the operator: an emergency stop in the middle of an insertion.

The hexapod's insertion graph (``bringup --scenario insertion``) as processes; the insertion is
started as ``insertion_teleop`` starts it, and ``/emergency_stop`` is called once the tube
slides along the funnel. The boards must stop at once and stay stopped (no setpoint on the
bus), the insertion must end where it is (no back-off that would move the body when power
returns), and both must show in /diagnostics. Enabling again powers the legs; the insertion
stays aborted until the operator starts a new one.
"""

from campaign import check_stopped, record, report_path, ROWS, RunningGraph, write_table
from hexapod_compliance import names
from hexapod_compliance.hardware.protocol import BoardState
import pytest
from std_msgs.msg import String
from std_srvs.srv import SetBool, Trigger

pytestmark = [pytest.mark.graph, pytest.mark.slow]
INSERTION = 'body_accommodation: insertion'


def call(rig, service_type, name, request):
    client = rig.node.create_client(service_type, name)
    assert rig.spin_until(client.service_is_ready, 30.0), f'no {name}'
    future = client.call_async(request)
    assert rig.spin_until(future.done, 10.0), f'{name} did not answer'
    return future.result()


def test_an_emergency_stop_during_an_insertion_stops_the_boards_and_ends_the_insertion(
        tmp_path):
    rig = RunningGraph(tmp_path / 'logs', 'insertion', robot='hexapod', port=29537)
    phases = []
    try:
        rig.start()
        rig.node.create_subscription(String, names.INSERTION_PHASE,
                                     lambda m: phases.append(m.data), 10)
        answer = call(rig, Trigger, names.INSERTION_START_SERVICE, Trigger.Request())
        assert answer.success, answer.message
        assert rig.spin_until(lambda: phases and phases[-1] == 'following', 120.0), \
            f'{phases[-1:]}: {rig.describe()}'
        stopped = rig.now()
        assert call(rig, Trigger, names.EMERGENCY_STOP_SERVICE, Trigger.Request()).success
        seen = rig.wait_for_status(stopped, f'leg_driver: {rig.legs[0]} board',
                                   lambda s: 'EMERGENCY_STOP' in s.message)
        ended = rig.wait_for_status(stopped, INSERTION,
                                    lambda s: s.message == 'aborted: emergency stop')
        assert ended is not None, rig.describe()
        rig.graph.spin_for(2.0)
        boards = range(1, len(rig.legs) + 1)
        for node in boards:
            state = rig.monitor.board_state(node)
            assert state is not None and state[1] is BoardState.EMERGENCY_STOP, (node, state)
            assert rig.monitor.setpoints_between(node, stopped.wall + 0.2, stopped.wall + 2.0) \
                == 0, f'setpoints to board {node} after the emergency stop'
        enabled = rig.now()
        assert call(rig, SetBool, names.ENABLE_SERVICE, SetBool.Request(data=True)).success
        back = rig.wait_for_status(enabled, f'leg_driver: {rig.legs[0]} board',
                                   lambda s: s.message == 'ENABLED', 30.0)
        assert back is not None, rig.describe()
        rig.graph.spin_for(1.0)
        assert phases[-1] == 'aborted', phases[-1]              # nothing resumes by itself
        record('operator', '/emergency_stop while the tube slides along the funnel', stopped,
               seen, f'insertion {ended.message} ({ended.stamp - stopped.sim:.2f} s); after '
               f'/leg_driver/enable: ENABLED {back.stamp - enabled.sim:.1f} s later, the '
               'insertion stays aborted', 'the insertion (to be started again)')
        assert not rig.dead(), rig.dead()
        assert not rig.monitor.violations, rig.monitor.violations[:5]
    finally:
        codes = rig.close()
        check_stopped(rig, codes)
        write_table(ROWS, report_path())
