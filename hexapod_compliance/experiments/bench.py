# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Benchmarks of the control core, measured side by side in one run (ratios, not timed asserts)."""

import statistics
import time

from hexapod_compliance.control.force_tracking import ForceTrackingController
from hexapod_compliance.control.fuzzy import CENTRES, FuzzyTuner, LABELS, RULES, SIGMA
import numpy as np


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
            controller.update(force, True, foot, foot, 12.0, 0.01)
    all_legs = time_per_call(cycle, [(f,) for f in forces], repeat=3)
    return {'one_leg': all_legs / legs, 'all_legs': all_legs, 'legs': legs}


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
