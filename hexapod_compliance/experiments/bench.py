# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Benchmarks measured side by side in one run: ratios and rates, never timed asserts."""

import itertools
import os
import statistics
import time

from hexapod_compliance.control.force_tracking import ForceTrackingController
from hexapod_compliance.control.fuzzy import CENTRES, FuzzyTuner, LABELS, RULES, SIGMA
from hexapod_compliance.hardware import protocol
from hexapod_compliance.hardware.bus import InProcessBus
from hexapod_compliance.hardware.driver import LegDriver
from hexapod_compliance.hardware.protocol import Command
from hexapod_compliance.locomotion.kinematics import JOINT_LIMITS
import numpy as np

_channels = (f'bench-{os.getpid()}-{i}' for i in itertools.count())


def time_per_call(function, arguments, repeat=5):
    """Return the median over rounds of the mean time per call (s) of ``function(*args)``."""
    rounds = []
    for _ in range(repeat):
        start = time.perf_counter()
        for args in arguments:
            function(*args)
        rounds.append((time.perf_counter() - start) / len(arguments))
    return statistics.median(rounds)


def scikit_fuzzy_step(tuner, input_resolution=201):
    """
    Build the tuner's rule system in scikit-fuzzy; return its step, or None if not installed.

    Same Gaussian sets, rule table, min/max and centroid; the inputs are sampled on
    ``input_resolution`` points (scikit-fuzzy interpolates memberships between them). Its
    result cache is off, so every call computes.
    """
    try:
        import skfuzzy
        from skfuzzy import control
    except ImportError:
        return None
    inputs = np.linspace(-1.0, 1.0, int(input_resolution))
    dev = control.Antecedent(inputs, 'dev')
    inc = control.Antecedent(inputs, 'inc')
    out = control.Consequent(tuner.universe, 'out', defuzzify_method='centroid')
    for variable in (dev, inc, out):
        for label, centre in zip(LABELS, CENTRES):
            variable[label] = skfuzzy.gaussmf(variable.universe, centre, SIGMA)
    rules = [control.Rule(inc[LABELS[i]] & dev[LABELS[j]], out[RULES[i][j]])
             for i in range(7) for j in range(7)]
    simulation = control.ControlSystemSimulation(control.ControlSystem(rules), cache=False)

    def step(dev_n, inc_n):
        simulation.input['dev'] = dev_n
        simulation.input['inc'] = inc_n
        simulation.compute()
        return simulation.output['out']
    return step


def bench_fuzzy(samples=200, seed=0):
    """Measure the time per fuzzy step (s): exact inference, surface, scikit-fuzzy."""
    tuner = FuzzyTuner()
    points = [tuple(p) for p in np.random.default_rng(seed).uniform(-1.0, 1.0, (samples, 2))]
    results = {'exact': time_per_call(tuner.infer, points),
               'surface': time_per_call(tuner.surface, points)}
    oracle = scikit_fuzzy_step(tuner)
    if oracle is not None:
        results['scikit_fuzzy'] = time_per_call(oracle, points[:40], repeat=3)
    return results


def bench_force_tracking(legs=6, cycles=2000):
    """Measure one force-tracking update (s) for one leg and for ``legs`` legs."""
    controllers = [ForceTrackingController() for _ in range(legs)]
    foot = np.array([0.0, 0.0, -0.2])
    rng = np.random.default_rng(0)
    forces = [np.array([0.0, 0.0, f]) for f in rng.uniform(5.0, 15.0, cycles)]

    def cycle(force):
        for controller in controllers:
            controller.update(0.01, force, True, foot, foot, 12.0)
    all_legs = time_per_call(cycle, [(f,) for f in forces], repeat=3)
    return {'one_leg': all_legs / legs, 'all_legs': all_legs, 'legs': legs}


def bench_force_distribution(repeat=5):
    """
    Measure one force distribution (s) as the gait asks for it, on each of its two paths.

    Inside the cones the closed form answers (six legs, a tripod, the rig's two legs without
    moments); the same six legs with a force limit below the closed form's largest force take
    the bounded solve (BVLS), what every cycle paid before.
    """
    from hexapod_compliance.control.force_distribution import ForceDistribution
    from hexapod_compliance.locomotion.body import hexapod_geometry
    geometry = hexapod_geometry()
    feet = {leg: geometry.nominal_foot(leg) for leg in geometry.leg_names}
    weight, moment = (0.0, 0.0, 48.3), (0.1, -0.2, 0.0)
    tripod = dict.fromkeys(('lf', 'rm', 'lr'), 1.0)
    cases = {
        'six legs, inside the cones': (ForceDistribution(0.5, 100.0),
                                       dict.fromkeys(geometry.leg_names, 1.0), weight),
        'tripod, inside the cones': (ForceDistribution(0.5, 100.0), tripod, weight),
        'rig, two legs, no moments': (ForceDistribution(0.5, 100.0, balance_moments=False),
                                      {'lf': 1.0, 'rf': 0.7}, (0.0, 0.0, 30.0)),
        'six legs, one at its limit': (ForceDistribution(0.5, 8.3),     # the closed form's
                                       dict.fromkeys(geometry.leg_names, 1.0), weight),  # 8.38 N
    }
    return {name: time_per_call(distribution.solve, [(feet, weights, force, moment)] * 200,
                                repeat)
            for name, (distribution, weights, force) in cases.items()}


def format_force_distribution(results):
    """Format the force distribution benchmark for people."""
    lines = ['force distribution, one solve (closed form inside the cones, BVLS at a limit):']
    for name, seconds in results.items():
        lines.append(f'  {name:<30} {seconds * 1e6:8.1f} us')
    return '\n'.join(lines)


def bench_simulation(robot, seconds=2.0):
    """
    Run the PyBullet stand-in with its boards on a virtual CAN bus for ``seconds``.

    A second bus object drains the boards' frames as the driver would. Returns physics steps
    per second, the real-time factor and the frames per second the boards sent.
    """
    from hexapod_compliance.sim.simulation import HardwareSimulation
    channel = next(_channels)
    driver_side, board_side = InProcessBus(channel=channel), InProcessBus(channel=channel)
    sim = HardwareSimulation(robot, 'sand', bus=board_side)
    try:
        states = sim.joint_states()
        for leg, board in sim.boards.items():
            board.receive(protocol.CommandMessage(board.node, Command.ENABLE), 0.0,
                          states[leg][0])
        steps = int(seconds / sim.dt)
        start = time.perf_counter()
        for _ in range(steps):
            sim.step()
            while driver_side.recv(timeout=0.0) is not None:
                pass
        wall = time.perf_counter() - start
    finally:
        sim.close()
        driver_side.shutdown()
        board_side.shutdown()
    return {'steps_per_s': steps / wall, 'real_time_factor': steps * sim.dt / wall,
            'frames_per_s': sim.frames_sent / wall}


def bench_driver_frames(count=20000):
    """Measure frames per second the driver decodes: from memory, and through a virtual bus."""
    import can
    legs = {f'leg{n}': (n, JOINT_LIMITS) for n in range(1, 7)}
    frames = [protocol.JointPositions(1 + k % 6, (0.0, 2.0, 1.5), (k // 6) & 0xFF, 1).encode()
              for k in range(count)]
    driver = LegDriver(legs)
    start = time.perf_counter()
    for k, frame in enumerate(frames):
        driver.handle_frame(frame, k * 1e-4)
    decode_rate = count / (time.perf_counter() - start)
    channel = next(_channels)
    sender, receiver = InProcessBus(channel=channel), InProcessBus(channel=channel)
    driver = LegDriver(legs)
    try:
        start = time.perf_counter()
        for k, frame in enumerate(frames):
            sender.send(can.Message(arbitration_id=frame.arbitration_id, data=frame.data,
                                    is_extended_id=False))
            message = receiver.recv(timeout=1.0)
            driver.handle_frame(protocol.Frame(message.arbitration_id, bytes(message.data)),
                                k * 1e-4)
        bus_rate = count / (time.perf_counter() - start)
    finally:
        sender.shutdown()
        receiver.shutdown()
    return {'decode_per_s': decode_rate, 'virtual_bus_per_s': bus_rate}


def format_hardware_bench(simulations, frames):
    """Format the simulation and CAN benchmarks for people."""
    lines = ['simulation with the boards on a virtual CAN bus (1 kHz physics, sand):']
    for robot, result in simulations.items():
        lines.append(f'  {robot:<8} {result["steps_per_s"]:9.0f} steps/s   real-time factor '
                     f'{result["real_time_factor"]:5.1f}   {result["frames_per_s"]:7.0f} '
                     'frames/s sent')
    lines.append('leg driver, frames handled per second:')
    lines.append(f'  decode only   {frames["decode_per_s"]:10.0f}')
    lines.append(f'  virtual bus   {frames["virtual_bus_per_s"]:10.0f}   (a 1 Mbit/s CAN bus '
                 'carries at most about 9000)')
    return '\n'.join(lines)


def format_bench(fuzzy, tracking):
    """Format the benchmark results for people."""
    lines = ['fuzzy step (median of rounds, per call):']
    for name, seconds in fuzzy.items():
        lines.append(f'  {name:<13} {seconds * 1e6:10.2f} us')
    if 'scikit_fuzzy' in fuzzy:
        lines.append(f'  surface is {fuzzy["scikit_fuzzy"] / fuzzy["surface"]:.0f}x faster than '
                     f'scikit-fuzzy, exact is {fuzzy["scikit_fuzzy"] / fuzzy["exact"]:.0f}x '
                     '(goal for the hot path: >= 500x)')
    else:
        lines.append('  scikit-fuzzy not installed: no side-by-side ratio')
    lines.append('force tracking update:')
    lines.append(f'  one leg       {tracking["one_leg"] * 1e6:10.2f} us')
    lines.append(f'  {tracking["legs"]} legs        {tracking["all_legs"] * 1e6:10.2f} us '
                 '(goal: well under 1 ms)')
    return '\n'.join(lines)


def bench_lockstep(name, seconds=4.0):
    """Return the real-time factor of a lockstep experiment (simulation + every core class)."""
    from hexapod_compliance.experiments.lockstep import LockstepExperiment
    from hexapod_compliance.experiments.scenarios import scenario
    with LockstepExperiment(scenario(name), 'fuzzy_adaptive') as experiment:
        experiment.start()
        start = time.perf_counter()
        experiment.run(seconds)
        wall = time.perf_counter() - start
    return {'scenario': name, 'real_time_factor': seconds / wall}


def bench_graph_force_error(directory, name='rig_sand', controller='fuzzy_adaptive'):
    """
    Run ``name`` in lockstep and through the graph (its bag in ``directory``): force errors.

    Returns ``{runner: record}`` for ``lockstep`` and ``graph``: the measured leg's measures,
    the graph's from its recorded bag.
    """
    from pathlib import Path

    from hexapod_compliance.experiments.graph_run import run_graph_experiment
    from hexapod_compliance.experiments.report import run_experiment
    lockstep, _, _ = run_experiment(name, controller)
    graph = run_graph_experiment(name, controller, bag_directory=Path(directory) / name,
                                 log=lambda _: None)
    return {'lockstep': lockstep, 'graph': graph}


def format_graph_force_error(records, goal=1.5):
    """Format the graph's force errors beside lockstep's, and their ratio against ``goal``."""
    lockstep, graph = records['lockstep'], records['graph']
    lines = [f'force error of {graph["scenario"]} ({graph["controller"]}, the '
             f'{graph["measured_leg"]} leg) through the graph (a process per node, from its bag) '
             'against lockstep:']
    for name, unit in (('steady_state_error_pct', '%'), ('force_rms_error_n', 'N')):
        ratio = graph[name] / lockstep[name]
        lines.append(f'  {name:<23} graph {graph[name]:6.2f} {unit}, lockstep '
                     f'{lockstep[name]:6.2f} {unit}: {ratio:4.2f} times'
                     + (f' (goal {goal:g})' if name == 'steady_state_error_pct' else ''))
    return '\n'.join(lines)


def format_lockstep_bench(results, goals=(('rig_sand', 20.0), ('hexapod_flat', 5.0))):
    """Format lockstep real-time factors against their goals."""
    lines = ['lockstep experiments (1 kHz physics, CAN protocol, driver, filter, control, gait):']
    for result, (_, goal) in zip(results, goals):
        lines.append(f'  {result["scenario"]:<13} real-time factor '
                     f'{result["real_time_factor"]:5.1f}   (goal {goal:g})')
    return '\n'.join(lines)
