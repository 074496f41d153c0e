# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""The tube on the simulated hexapod: its sensor on the bus, and the insertion in lockstep."""

from dataclasses import replace
import os

import can
from hexapod_compliance.analysis.metrics import insertion_measures
from hexapod_compliance.analysis.timeseries import Series, TOOL_CHANNELS
from hexapod_compliance.control.insertion import Phase
from hexapod_compliance.experiments.lockstep import LockstepExperiment
from hexapod_compliance.experiments.report import run_many, write_plots
from hexapod_compliance.experiments.scenarios import scenario
from hexapod_compliance.hardware.driver import LegDriver
from hexapod_compliance.hardware.protocol import Frame
from hexapod_compliance.locomotion.body import hexapod_geometry
from hexapod_compliance.sim.boards import TOOL_NODE
from hexapod_compliance.sim.simulation import HardwareSimulation
import numpy as np
import pytest


def test_the_tube_pressed_into_the_cone_is_read_by_the_driver_from_the_bus():
    """The robot on its stand with the tube 3 cm inside the cone, 4.5 cm off its axis."""
    channel = f'tube-{os.getpid()}'
    board_bus = can.Bus(interface='virtual', channel=channel)
    driver_bus = can.Bus(interface='virtual', channel=channel)
    simulation = HardwareSimulation('hexapod', 'hard', board_bus,
                                    funnel_offset=(-0.03, 0.045, 0.0))
    geometry = hexapod_geometry()
    driver = LegDriver({leg: (i + 1, geometry.leg(leg).kinematics.limits)
                        for i, leg in enumerate(geometry.leg_names)}, tool_node=TOOL_NODE)
    try:
        simulation.run(0.05)
        while (message := driver_bus.recv(timeout=0.0)) is not None:
            driver.handle_frame(Frame(message.arbitration_id, bytes(message.data)), 0.0)
        assert driver.new_tool_wrench
        force, torque = driver.tool_wrench[:3], driver.tool_wrench[3:]
        np.testing.assert_allclose(force, simulation.tool_wrench[:3], atol=0.3)  # noise, LSB
        assert force[0] < -5.0 and force[1] > 10.0     # back, and towards the hole's axis (+y)
        lever = np.array([0.2, -0.03, 0.0])              # sensor -> the rim's far side
        np.testing.assert_allclose(torque, np.cross(lever, simulation.tool_wrench[:3]),
                                   atol=0.05)
    finally:
        simulation.close()
        board_bus.shutdown()
        driver_bus.shutdown()


def test_the_rig_has_no_tube():
    with pytest.raises(ValueError, match='hexapod'):
        HardwareSimulation('rig', funnel_offset=(0.02, 0.0, 0.0))


def test_insertion_measures_count_the_contact_lost_on_the_funnel_only():
    tool = Series(TOOL_CHANNELS)
    samples = [(Phase.IDLE, 0, 0.0), (Phase.APPROACH, 0, 0.0), (Phase.FOLLOWING, 1, 4.0),
               (Phase.FOLLOWING, 0, 0.0), (Phase.FOLLOWING, 1, 6.0), (Phase.ENTRY, 0, 0.0),
               (Phase.DONE, 0, 0.0)]
    for index, (phase, contact, normal_force) in enumerate(samples):
        tool.append(0.1 * index, (0.0, 0.0, 0.0, normal_force, contact, phase.index))
    measures = insertion_measures(tool, 5.0)
    assert measures['contact_lost_s'] == pytest.approx(0.1)
    assert measures['normal_force_rms_error_n'] == pytest.approx(np.sqrt((1 + 25 + 1) / 3))
    assert measures['inserted'] is True
    assert measures['insertion_time_s'] == pytest.approx(0.5)


LAWS = ('normal_tangent', 'linear')


@pytest.fixture(scope='module')
def insertions():
    """``{law: (record, trace)}`` of the insertion scenario, the laws run side by side."""
    return dict(zip(LAWS, run_many({'name': 'insertion', 'controller': law} for law in LAWS)))


@pytest.mark.slow
@pytest.mark.parametrize('law', LAWS)
def test_the_hexapod_inserts_the_tube_by_moving_its_body(law, insertions, tmp_path):
    """Hole 4 cm left of and 1.5 cm above the tube: each law gets it in, in simulation."""
    record, trace = insertions[law]
    assert record['inserted'] and trace.metadata['tube_in_bore']
    assert record['insertion_time_s'] < scenario('insertion').duration_s
    tool = trace.tool
    force = np.linalg.norm(np.column_stack([tool['fx'], tool['fy'], tool['fz']]), axis=1)
    assert force.max() < 40.0                              # never the abort force
    assert record['contact_lost_s'] < 0.5
    assert record['normal_force_rms_error_n'] < 3.5
    final = trace.body.window(trace.body['time'][-1] - 0.5)
    assert abs(trace.body['y'][final].mean() - 0.04) < 0.01   # the body moved to the hole
    files = write_plots('insertion', {law: (record, trace)}, tmp_path)
    assert 'insertion_fig8.png' in files


@pytest.mark.slow
def test_a_tube_that_meets_the_plate_holds_the_programmed_force_until_aborted():
    """The hole 12 cm off the tube's axis: the plate's face stops the tube, no way along it."""
    with LockstepExperiment(scenario('insertion'), 'normal_tangent') as experiment:
        funnel = experiment.simulation.funnel
        experiment.simulation.funnel = replace(funnel, mouth=funnel.mouth + [0.0, 0.08, 0.0])
        trace = experiment.run(9.0)
        tool = trace.tool
        pressing = tool.window(trace.tool['time'][-1] - 2.0)
        assert experiment.insertion.phase is Phase.FOLLOWING
        touching = pressing & (tool['contact'] > 0.5)
        assert np.mean(touching[pressing]) > 0.7
        programmed = experiment.insertion.parameters.normal_force_n
        assert abs(np.median(tool['normal_force'][touching]) - programmed) < 1.0  # F_p on it
        # Square to the face: across it only friction (mu 0.2) and the sensor's noise.
        friction = 0.2 * np.abs(tool['fx'][pressing]) + 0.3
        assert np.all(np.abs(tool['fy'][pressing]) <= friction)
        at_the_plate = trace.body['x'][-1]
        experiment.insertion.abort('operator')
        experiment.run(2.5)
    assert experiment.insertion.phase is Phase.ABORTED
    assert trace.body['x'][-1] < at_the_plate - 0.02                         # backed off


def test_the_command_line_refuses_a_leg_mode_for_the_insertion_and_a_law_elsewhere(capsys):
    from hexapod_compliance.cli import main
    assert main(['experiment', '--scenario', 'insertion', '--controller',
                 'fuzzy_adaptive']) == 2
    assert main(['experiment', '--scenario', 'rig_sand', '--controller', 'linear']) == 2
    assert main(['compare', '--scenario', 'rig_sand', '--study']) == 2
    assert main(['compare', '--scenario', 'insertion', '--study', '--block-height', '0.03']) == 2
    errors = capsys.readouterr().err
    assert 'an insertion takes normal_tangent, linear' in errors
    assert 'hexapod_obstacle, which alone takes --block-height' in errors
