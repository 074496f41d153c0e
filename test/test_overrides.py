# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""The command line's ``--set [NODE:]NAME=VALUE``: parsed, typed, and given to ROS."""

import re

from hexapod_compliance.bringup import override_arguments
from hexapod_compliance.overrides import parse_overrides, ros_arguments
import pytest

DEFAULTS = {'sim_hardware': {'real_time_factor': 1.0, 'socketcand_port': 29536,
                             'funnel_offset_m': [0.02, 0.0, 0.0], 'gui': False},
            'leg_driver': {'socketcand_port': 29536, 'timeout_action': 'hold'}}


def test_integers_are_floats_where_the_default_is_not_an_integer_in_lists_too():
    changes = parse_overrides(['sim_hardware:real_time_factor=2', 'socketcand_port=1234',
                               'sim_hardware:funnel_offset_m=[0.03, 0, 1]', 'gui=true',
                               'leg_driver:timeout_action=disable'], DEFAULTS, None)
    assert changes == {'sim_hardware': {'real_time_factor': 2.0,
                                        'funnel_offset_m': [0.03, 0.0, 1.0]},
                       None: {'socketcand_port': 1234, 'gui': True},
                       'leg_driver': {'timeout_action': 'disable'}}
    assert isinstance(changes['sim_hardware']['real_time_factor'], float)
    assert isinstance(changes[None]['socketcand_port'], int)


def test_ros_arguments_are_node_by_node_in_yaml():
    assert ros_arguments({'sim_hardware': {'real_time_factor': 2.0, 'funnel_offset_m':
                                           [0.03, 0.0, 1.0], 'terrain': 'sand:0,hard:0.6'}}) == [
        '-p', 'sim_hardware:real_time_factor:=2.0',
        '-p', 'sim_hardware:funnel_offset_m:=[0.03, 0.0, 1.0]',
        '-p', 'sim_hardware:terrain:=sand:0,hard:0.6']


def test_a_bare_name_goes_to_every_node_of_the_graph_that_has_it():
    arguments = override_arguments(['socketcand_port=1234', 'impedance_controller:k_d=400'])
    assert arguments == ['-p', 'sim_hardware:socketcand_port:=1234',
                         '-p', 'leg_driver:socketcand_port:=1234',
                         '-p', 'impedance_controller:k_d:=400.0']


@pytest.mark.parametrize('entry, reason', [
    ('k_d', 'is not [node:]name=value'), ('=3', 'is not [node:]name=value'),
    ('nobody:k_d=1', "no node 'nobody'"),
    ('force_filter:k_d=1', 'not a parameter of force_filter'),
    ('no_such=1', 'not a parameter of any node')])
def test_a_bad_override_is_refused_with_its_reason(entry, reason):
    with pytest.raises(ValueError, match=re.escape(reason)):
        override_arguments([entry])
