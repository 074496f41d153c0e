# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Soil behaviours at the foot: plastic sand, elastic ground, patches and friction."""

from hexapod_compliance.sim.soil import ElasticSoil, PlasticSoil
from hexapod_compliance.sim.terrain import parse_terrain, Terrain
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest


def test_sand_unloading_below_its_largest_load_meets_a_near_rigid_support():
    sand = PlasticSoil()
    depth_at_max = sand.sinkage_at_load(24.0)
    assert sand.reaction(depth_at_max) == pytest.approx(24.0)
    # Back off by 0.1 mm: the force drops by ~k_u * 0.1 mm, far steeper than the loading curve.
    unloading = (24.0 - sand.reaction(depth_at_max - 1e-4)) / 1e-4
    loading = 1.1 * 24.0 / depth_at_max
    assert unloading > 20 * loading
    assert sand.sinkage == pytest.approx(depth_at_max - 24.0 / sand.unloading_stiffness)


def test_sand_reloading_sinks_only_past_the_previous_maximum():
    sand = PlasticSoil()
    first = sand.sinkage_at_load(20.0)
    sand.reaction(first)
    permanent = sand.sinkage
    for load_depth in np.linspace(permanent, first, 20):      # reload up to the old maximum
        sand.reaction(load_depth)
    assert sand.sinkage == pytest.approx(permanent)
    sand.reaction(sand.sinkage_at_load(30.0))                  # a new maximum
    assert sand.sinkage > permanent + 1e-4


def test_bekker_sand_matches_the_field_note():
    """A 30 cm^2 foot at 120 N sinks about 36 mm in dry sand."""
    assert PlasticSoil().sinkage_at_load(120.0) == pytest.approx(0.036, abs=0.002)


@settings(max_examples=50)
@given(st.lists(st.floats(0.0, 0.02), min_size=1, max_size=30))
def test_elastic_ground_returns_the_same_force_at_the_same_depth(depths):
    ground = ElasticSoil(3.0e3)
    forces = [ground.reaction(d) for d in depths]
    again = [ground.reaction(d) for d in depths]
    assert forces == again
    assert all(f == pytest.approx(3.0e3 * d) for f, d in zip(forces, depths))


def test_terrain_patches_along_x():
    terrain = Terrain('sand:0,hard:0.6,soft:1.2')
    assert [terrain.kind_at(x) for x in (-5.0, 0.3, 0.6, 1.0, 7.0)] == \
        ['sand', 'sand', 'hard', 'hard', 'soft']
    for bad, reason in (('mud', 'unknown terrain'), ('sand,hard', 'start position'),
                        ('sand:0,hard:x', 'bad start'), ('sand:1,hard:0.5', 'increasing')):
        with pytest.raises(ValueError, match=reason):
            parse_terrain(bad)


def test_foot_slips_once_the_tangential_force_reaches_the_friction_cone():
    contact = Terrain('hard').contact(foot_radius=0.015)
    z = 0.015 - 1.2e-4                                   # 12 N on 100 kN/m
    normal = contact.force([0.0, 0.0, z], [0.0, 0.0, 0.0])[2]
    small = contact.force([0.0002, 0.0, z], [0.0, 0.0, 0.0])
    assert contact.slip == 0.0 and small[0] < 0.0         # sticks: spring back to the anchor
    dragged = contact.force([0.05, 0.0, z], [0.0, 0.0, 0.0])
    assert abs(dragged[0]) == pytest.approx(0.8 * normal, rel=0.02)
    assert contact.slip > 0.04


def test_a_foot_landing_elsewhere_meets_fresh_sand():
    contact = Terrain('sand').contact(foot_radius=0.015)
    contact.force([0.0, 0.0, 0.015 - 0.01], [0.0, 0.0, 0.0])
    assert contact.soil.sinkage > 0.0
    contact.force([0.0, 0.0, 0.05], [0.0, 0.0, 0.0])              # lift
    contact.force([0.1, 0.0, 0.05], [0.0, 0.0, 0.0])              # move
    contact.force([0.1, 0.0, 0.015 - 0.001], [0.0, 0.0, 0.0])     # land
    assert contact.soil.sinkage < 0.001
