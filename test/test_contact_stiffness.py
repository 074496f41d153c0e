# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""The pressing and unloading stiffness observers and the impedance step that uses them."""

from hexapod_compliance.control.contact_stiffness import SecantStiffness, UNLOADING
from hexapod_compliance.control.impedance import ImpedanceFilter
from hexapod_compliance.sim.soil import PlasticSoil
from hypothesis import given, strategies as st
import numpy as np
import pytest


def feed(observer, xs, fs):
    return [observer.update(x, f) for x, f in zip(xs, fs)]


def test_ground_is_stiff_until_the_foot_has_travelled_into_it():
    observer = SecantStiffness(k_max=2e5, k_min=2e3, window=10, min_travel=1e-4)
    stiffness = feed(observer, np.full(20, 0.2), np.linspace(0.0, 5.0, 20))  # force, no travel
    assert all(k == 2e5 for k in stiffness)


@given(st.floats(3e3, 1.5e5))
def test_secant_of_a_spring_the_foot_presses_into(k_ground):
    observer = SecantStiffness(k_max=2e5, k_min=2e3, window=10, min_travel=1e-4)
    x = 0.2 + np.linspace(0.0, 2e-3, 30)
    stiffness = feed(observer, x, k_ground * (x - 0.2))
    assert stiffness[-1] == pytest.approx(k_ground, rel=1e-6)
    assert all(k == 2e5 for k in stiffness[:10])          # not enough samples yet


def test_travel_without_a_force_rise_is_soft_and_retreat_is_stiff():
    observer = SecantStiffness(k_max=2e5, k_min=2e3, window=5, min_travel=1e-4)
    x = 0.2 + np.linspace(0.0, 1e-3, 10)
    assert feed(observer, x, np.full(10, 12.0))[-1] == 2e3      # the body rises: no reaction
    assert feed(observer, x[::-1], np.full(10, 12.0))[-1] == 2e5  # retreating
    observer.reset()
    assert observer.stiffness == 2e5


@given(st.floats(3e3, 1.5e5))
def test_secant_of_a_spring_the_foot_unloads(k_ground):
    observer = SecantStiffness(k_max=2e5, k_min=2e3, window=10, min_travel=1e-4,
                               direction=UNLOADING)
    x = 0.202 - np.linspace(0.0, 2e-3, 30)                      # coming back out
    stiffness = feed(observer, x, k_ground * (x - 0.2))
    assert stiffness[-1] == pytest.approx(k_ground, rel=1e-6)
    assert all(k == 2e5 for k in stiffness[:10])


def test_unloading_sand_shows_its_stiff_elastic_branch_and_pressing_again_is_forgotten():
    sand = PlasticSoil()
    observer = SecantStiffness(k_max=2e5, k_min=2e3, window=5, min_travel=1e-4,
                               direction=UNLOADING)
    down = np.linspace(0.0, 0.03, 30)
    feed(observer, down, [sand.reaction(z) for z in down])
    assert observer.stiffness == 2e5                            # pressing: not unloading
    back = 0.03 - np.linspace(0.0, 5e-4, 10)
    assert feed(observer, back, [sand.reaction(z) for z in back])[-1] == pytest.approx(
        sand.unloading_stiffness, rel=1e-6)                     # the elastic branch
    observer.update(0.0301, sand.reaction(0.0301))              # pressed again: forgotten
    assert observer.stiffness == 2e5 and len(observer.history) == 1


def test_invalid_observer_settings_are_refused():
    with pytest.raises(ValueError):
        SecantStiffness(k_max=1e3, k_min=2e3)
    with pytest.raises(ValueError):
        SecantStiffness(window=0)
    with pytest.raises(ValueError):
        SecantStiffness(direction=0.5)


def test_a_retreating_step_meets_the_stiff_branch():
    soft, stiff, press_only = ImpedanceFilter(), ImpedanceFilter(), ImpedanceFilter()
    # Foot at 0.2 m pressing with 20 N where the reference asks for none: the step retreats.
    soft_command = soft.update(0.01, [20.0], [0.2], measured=[0.2], contact_stiffness=2e3,
                               retreat_stiffness=2e5)
    stiff_command = stiff.update(0.01, [20.0], [0.2], measured=[0.2], contact_stiffness=2e5)
    press_command = press_only.update(0.01, [20.0], [0.2], measured=[0.2], contact_stiffness=2e3)
    assert soft_command[0] == pytest.approx(stiff_command[0])   # retreat: stiff prediction
    assert press_command[0] < soft_command[0] < 0.2             # the soft one would go further


def test_a_pressing_step_uses_the_observed_stiffness():
    fast, slow = ImpedanceFilter(), ImpedanceFilter()
    # 5 N short of the reference's equilibrium: the step presses in.
    fast_command = fast.update(0.01, [0.0], [0.225], measured=[0.2], contact_stiffness=2e3,
                               retreat_stiffness=2e5)
    slow_command = slow.update(0.01, [0.0], [0.225], measured=[0.2], contact_stiffness=2e5)
    assert fast_command[0] > slow_command[0] > 0.2
