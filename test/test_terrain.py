# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Soil behaviours at the foot: plastic sand, elastic ground, patches and friction."""

from hexapod_compliance.sim.soil import ElasticSoil, PlasticSoil
from hexapod_compliance.sim.terrain import (
    Block, BLOCK_STIFFNESS, parse_obstacles, parse_terrain, Terrain)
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


def test_foam_sinks_a_hexapod_foot_by_centimetres_and_springs_back():
    contact = Terrain('foam').contact(foot_radius=0.015)
    load = 48.3 / 3                                              # a tripod's share
    depth = load / 4.0e2
    assert 0.03 < depth <= 0.05
    assert contact.force([0.0, 0.0, 0.015 - depth], [0.0, 0.0, 0.0])[2] == pytest.approx(load)
    assert contact.force([0.0, 0.0, 0.015 - depth / 2], [0.0, 0.0, 0.0])[2] == \
        pytest.approx(load / 2)


def test_a_block_is_ground_on_top_and_a_wall_in_front():
    terrain = Terrain('sand', '0.40:0.50:0.03')
    radius = 0.015
    assert terrain.surface_height(0.45) == 0.03 and terrain.surface_height(0.3) == 0.0
    assert terrain.kind_at(0.45) == 'hard' and terrain.kind_at(0.3) == 'sand'
    # A swing foot 1 mm into the front face is pushed back along -x; above the top, free.
    assert terrain.side_force(0.40 - radius + 0.001, 0.02, radius) == \
        pytest.approx((-100.0, 0.0))
    assert terrain.side_force(0.40 - radius + 0.001, 0.03 + radius + 0.001, radius) == (0.0, 0.0)
    assert terrain.side_force(0.50 + radius - 0.001, 0.02, radius) == pytest.approx((100.0, 0.0))
    contact = terrain.contact(radius)
    on_top = contact.force([0.45, 0.0, 0.03 + radius - 1e-4], [0.0, 0.0, 0.0])
    assert on_top[2] == pytest.approx(10.0) and on_top[0] == 0.0
    against = terrain.contact(radius).force([0.40 - radius + 0.002, 0.0, 0.02], [0.1, 0.0, 0.0])
    assert against[0] == pytest.approx(-200.0) and against[2] == 0.0


def test_obstacles_are_checked():
    assert parse_obstacles('') == []
    assert parse_obstacles('0.4:0.5:0.02, 1:1.2:0.01')[1].height == 0.01
    for bad, reason in (('0.4:0.5', 'x_start:x_end:height'), ('0.5:0.4:0.02', 'below x_end'),
                        ('0.4:0.5:0', 'height'), ('0.4:0.5:nan', 'height'),
                        ('a:b:c', 'x_start:x_end:height')):
        with pytest.raises(ValueError, match=reason):
            parse_obstacles(bad)


def test_a_foot_coming_down_past_a_blocks_edge_meets_a_force_that_rises_from_zero():
    """
    The edge pushes out along the line from it to the foot's centre, by the overlap.

    A face that started at full penetration pushed a foot landing a few millimetres past the
    edge with hundreds of newtons at once (the 147 N "swing spikes" of the obstacle runs: the
    force sensor clipped at 300 N, filtered).
    """
    terrain = Terrain('hard', '0.40:0.50:0.02')
    radius = 0.015
    x = 0.50 + 0.005                                     # 5 mm past the rear edge
    forces = [np.array(terrain.side_force(x, z, radius))
              for z in np.arange(0.02 + radius, 0.02 - 0.001, -1e-4)]
    magnitudes = np.linalg.norm(forces, axis=1)
    assert magnitudes[0] == 0.0 and magnitudes[-1] == pytest.approx(BLOCK_STIFFNESS * 0.01)
    assert np.abs(np.diff(magnitudes)).max() <= BLOCK_STIFFNESS * 1e-4 * (1 + 1e-6)  # no step
    # Above the top the edge pushes up and out; level with the top, out along x only.
    above = terrain.side_force(x, 0.02 + 0.01, radius)
    assert above[0] > 0.0 and above[1] > 0.0
    assert np.hypot(*above) == pytest.approx(BLOCK_STIFFNESS * (radius - np.hypot(0.005, 0.01)))
    assert terrain.side_force(x, 0.02, radius) == pytest.approx((BLOCK_STIFFNESS * 0.01, 0.0))
    # The contact passes the edge's upward push on to the foot's normal force.
    on_edge = terrain.contact(radius).force([x, 0.0, 0.03], [0.0, 0.0, 0.0])
    assert on_edge[0] == pytest.approx(above[0]) and on_edge[2] == pytest.approx(above[1])


@settings(max_examples=200, deadline=None)
@given(x=st.floats(0.35, 0.55), z=st.floats(-0.01, 0.06), dx=st.floats(-1e-4, 1e-4),
       dz=st.floats(-1e-4, 1e-4))
def test_a_blocks_side_force_is_continuous_and_never_pulls(x, z, dx, dz):
    """Its size is Lipschitz with the block's stiffness anywhere off the top; it pushes out."""
    block = Block(0.40, 0.50, 0.02)
    radius = 0.015
    if block.covers(x) or block.covers(x + dx):
        return
    here = np.array(block.side_force(x, z, radius))
    there = np.array(block.side_force(x + dx, z + dz, radius))
    assert abs(np.linalg.norm(there) - np.linalg.norm(here)) <= \
        BLOCK_STIFFNESS * np.hypot(dx, dz) * (1 + 1e-6) + 1e-9
    outward = -1.0 if x < block.x_start else 1.0
    assert here[0] * outward >= 0.0 and here[1] >= 0.0
