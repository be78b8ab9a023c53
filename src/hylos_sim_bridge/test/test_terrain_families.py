"""Terrain families: flat at level 0, seeded, as hard as their parameters say."""

import math

import numpy as np
import pytest
from hylos_sim_bridge.terrain import make_terrain
from hylos_sim_bridge.terrain_families import (
    FAMILIES,
    RUN_IN,
    family_parameters,
    family_terrain,
)
from hylos_sim_bridge.world import HylosWorld


@pytest.mark.parametrize('family', sorted(FAMILIES))
def test_level_zero_is_flat_and_level_one_is_not(family):
    assert np.all(family_terrain(family, 0.0, seed=4).heights == 0.0)
    assert np.ptp(family_terrain(family, 1.0, seed=4).heights) > 0.02


@pytest.mark.parametrize('family', sorted(FAMILIES))
def test_same_seed_same_ground_other_seed_other_ground(family):
    a = family_terrain(family, 0.7, seed=11).heights
    assert np.array_equal(a, family_terrain(family, 0.7, seed=11).heights)
    assert not np.array_equal(a, family_terrain(family, 0.7, seed=12).heights)


@pytest.mark.parametrize('family', sorted(set(FAMILIES) - {'cross_slope', 'mixed'}))
def test_the_rover_spawns_on_level_ground(family):
    terrain = family_terrain(family, 1.0, seed=2)
    x = np.linspace(-0.5, RUN_IN, 12)
    y = np.linspace(-0.3, 0.3, 7)
    gx, gy = np.meshgrid(x, y)
    assert np.max(np.abs(terrain.height(gx, gy))) < 1e-9


def test_features_are_as_large_as_their_parameters():
    level = 0.8
    ridges = family_parameters('ridges', level)
    assert np.max(family_terrain('ridges', level, 1).heights) == pytest.approx(
        ridges['height'], rel=0.02)
    potholes = family_parameters('potholes', level)
    assert np.min(family_terrain('potholes', level, 1).heights) == pytest.approx(
        -potholes['depth'], rel=1e-6)
    slope = family_terrain('cross_slope', level, 1)
    gradient = np.gradient(slope.heights, slope.cell_size, axis=0)
    angle = math.degrees(math.atan(abs(np.median(gradient))))
    assert angle == pytest.approx(family_parameters('cross_slope', level)['angle_deg'],
                                  abs=0.5)
    steps = family_parameters('steps', level)
    heights = family_terrain('steps', level, 1).heights
    assert np.min(heights) >= -2 * steps['down_height'] - 1e-12
    assert np.max(heights) <= 2 * steps['up_height'] + 1e-12


@pytest.mark.parametrize('family', sorted(set(FAMILIES) - {'mixed'}))
def test_difficulty_parameters_grow_with_the_level(family):
    low, high = family_parameters(family, 0.3), family_parameters(family, 0.9)
    grows = [key for key in low if isinstance(low[key], float) and high[key] > low[key]]
    assert grows, f'{family}: no parameter grows with the level ({low} -> {high})'


def test_bad_level_or_family_is_refused():
    with pytest.raises(ValueError, match='level'):
        family_terrain('rough', 1.5)
    with pytest.raises(ValueError, match='unknown terrain family'):
        make_terrain('family', {'family': 'lava'})


def test_the_simulated_ground_has_the_family_heights():
    terrain = make_terrain('family', {'family': 'mixed', 'level': 1.0, 'seed': 5})
    world = HylosWorld(terrain=terrain)
    try:
        world.client.resetBasePositionAndOrientation(world.robot, [0, 0, 1e4], [0, 0, 0, 1])
        rng = np.random.default_rng(0)
        x, y = rng.uniform(0.0, 3.0, 40), rng.uniform(-0.5, 0.5, 40)
        # Bullet splits each cell into two triangles; the bilinear height is within a
        # fraction of the cell's curvature of it.
        assert world.ground_heights(x, y) == pytest.approx(terrain.height(x, y), abs=0.01)
    finally:
        world.close()
