"""Terrains: the simulated ground has the heights the terrain describes (ray tests)."""

import math

import numpy as np
import pytest
from hylos_sim_bridge.terrain import (
    TERRAIN_DEFAULTS,
    asymmetric_profile,
    load_heights,
    make_terrain,
)
from hylos_sim_bridge.world import HylosWorld


def _rays(terrain, x, y):
    world = HylosWorld(terrain=terrain)
    try:
        world.client.resetBasePositionAndOrientation(world.robot, [0, 0, 1e4], [0, 0, 0, 1])
        return world.ground_heights(x, y), world
    finally:
        world.close()


def test_heightmap_file_heights_match_ray_tests_at_sample_points(tmp_path):
    rng = np.random.default_rng(7)
    heights = rng.uniform(0.0, 0.3, (21, 31))       # rows along y, columns along x
    np.save(tmp_path / 'map.npy', heights)
    cell = 0.1
    terrain = make_terrain('heightmap', {'file': str(tmp_path / 'map.npy'), 'cell_size': cell,
                                         'origin_x': 0.5})
    rows, cols = np.meshgrid(np.arange(0, 21, 4), np.arange(0, 31, 5), indexing='ij')
    x = 0.5 + (cols.ravel() - 15) * cell
    y = (rows.ravel() - 10) * cell
    measured, _ = _rays(terrain, x, y)
    assert measured == pytest.approx(heights[rows.ravel(), cols.ravel()], abs=1e-5)


def test_png_heightmap_uses_the_height_scale(tmp_path):
    from PIL import Image
    pixels = np.zeros((8, 10), dtype=np.uint16)
    pixels[2, 7] = 65535
    pixels[5, 3] = 32768
    Image.fromarray(pixels).save(tmp_path / 'map.png')
    assert load_heights(tmp_path / 'map.png', 0.5)[2, 7] == pytest.approx(0.5)
    terrain = make_terrain('heightmap', {'file': str(tmp_path / 'map.png'), 'cell_size': 0.2,
                                         'height_scale': 0.5})
    x = np.array([(7 - 4.5) * 0.2, (3 - 4.5) * 0.2])
    y = np.array([(2 - 3.5) * 0.2, (5 - 3.5) * 0.2])
    measured, _ = _rays(terrain, x, y)
    assert measured == pytest.approx([0.5, 0.5 * 32768 / 65535], abs=1e-5)


@pytest.mark.parametrize('angle, direction', [(0.3, 0.0), (0.2, 2.0)])
def test_slope_terrain_has_the_requested_angle_and_direction(angle, direction):
    terrain = make_terrain('slope', {'angle': angle, 'direction': direction})
    rng = np.random.default_rng(1)
    x, y = rng.uniform(-3, 3, 20), rng.uniform(-3, 3, 20)
    z, _ = _rays(terrain, x, y)
    (b, c, a) = np.linalg.lstsq(np.column_stack((x, y, np.ones(20))), z, rcond=None)[0]
    assert math.atan(math.hypot(b, c)) == pytest.approx(angle, abs=1e-6)
    assert math.atan2(c, b) == pytest.approx(direction, abs=1e-6)
    assert terrain.height(x, y) == pytest.approx(z, abs=1e-6)


def test_asymmetric_terrain_raises_only_the_left_track():
    g = 0.15
    terrain = make_terrain('asymmetric')
    x = np.linspace(-1.0, 4.0, 400)
    right = terrain.height(x, np.full_like(x, -g))
    left = terrain.height(x, np.full_like(x, g))
    assert np.max(np.abs(right)) < 1e-12
    assert 0.15 <= np.max(left) <= 0.17
    # Smooth enough to climb: steepest left-track slope under 25 deg.
    assert math.degrees(math.atan(np.max(np.abs(np.gradient(left, x))))) < 25.0
    # Level before x = 0.4 and after the rear wheels pass 2.6 m: crossing ~36 s at 0.08.
    assert np.max(np.abs(asymmetric_profile(np.array([0.0, 0.39, 2.61, 3.0])))) < 1e-12
    # Both left wheels (0.62 m apart) stand above 0.14 m at once on the plateau.
    centre = np.linspace(1.3, 1.7, 20)
    assert np.all(np.minimum(asymmetric_profile(centre + 0.31),
                             asymmetric_profile(centre - 0.31)) > 0.14)


def test_rough_terrain_is_seeded_and_bounded():
    a = make_terrain('rough', {'seed': 4, 'amplitude': 0.05})
    b = make_terrain('rough', {'seed': 4, 'amplitude': 0.05})
    c = make_terrain('rough', {'seed': 5, 'amplitude': 0.05})
    assert np.array_equal(a.heights, b.heights)
    assert not np.array_equal(a.heights, c.heights)
    assert np.max(np.abs(a.heights)) == pytest.approx(0.05)


def test_make_terrain_rejects_unknown_names_and_parameters(tmp_path):
    assert set(TERRAIN_DEFAULTS) == {'flat', 'slope', 'asymmetric', 'rough', 'step', 'pothole',
                                     'heightmap', 'family'}
    with pytest.raises(ValueError, match='unknown terrain'):
        make_terrain('moon')
    with pytest.raises(ValueError, match='no parameter'):
        make_terrain('slope', {'height': 1.0})
    with pytest.raises(ValueError, match='angle'):
        make_terrain('slope', {'angle': -0.1})
    with pytest.raises(ValueError, match='file'):
        make_terrain('heightmap')
    (tmp_path / 'bad.npy').write_bytes(b'')
    with pytest.raises(ValueError):
        np.save(tmp_path / 'nan.npy', np.full((3, 3), np.nan))
        make_terrain('heightmap', {'file': str(tmp_path / 'nan.npy')})


@pytest.mark.parametrize('track, left, right', [('left', -0.12, 0.0), ('right', 0.0, -0.12),
                                                ('both', -0.12, -0.12)])
def test_step_terrain_drops_the_chosen_track_at_its_position(track, left, right):
    terrain = make_terrain('step', {'height': -0.12, 'position': 0.45, 'track': track})
    x = np.array([-1.0, 0.44, 0.48, 1.0, 3.0])
    for y, far in ((0.15, left), (-0.15, right)):
        z, _ = _rays(terrain, x, np.full_like(x, y))
        assert z[:2] == pytest.approx([0.0, 0.0], abs=1e-5)
        assert z[2:] == pytest.approx([far] * 3, abs=1e-5)


def test_step_edge_is_one_cell_for_a_cliff_and_a_ramp_when_wider():
    cliff = make_terrain('step', {'height': 0.03, 'position': 0.45})
    x = np.linspace(0.0, 1.0, 1001)
    left = cliff.height(x, np.full_like(x, 0.15))
    rising = x[(left > 1e-9) & (left < 0.03 - 1e-9)]
    assert rising.max() - rising.min() <= cliff.cell_size
    ramp = make_terrain('step', {'height': 0.03, 'position': 0.45, 'edge_width': 0.3})
    assert ramp.height(np.array([0.45, 0.6, 0.75]), np.full(3, 0.15)) == pytest.approx(
        [0.0, 0.015, 0.03], abs=1e-9)
    with pytest.raises(ValueError, match='edge_width'):
        make_terrain('step', {'edge_width': 0.01})
    with pytest.raises(ValueError, match='track'):
        make_terrain('step', {'track': 'middle'})


def test_pothole_is_a_round_hole_under_one_wheel():
    terrain = make_terrain('pothole', {'depth': 0.06, 'diameter': 0.2, 'x': 0.5, 'y': 0.15})
    x = np.array([0.5, 0.42, 0.5, 0.5, 0.5, 0.7])
    y = np.array([0.15, 0.15, 0.23, -0.15, 0.35, 0.15])
    z, _ = _rays(terrain, x, y)
    assert z == pytest.approx([-0.06, -0.06, -0.06, 0.0, 0.0, 0.0], abs=1e-5)
    with pytest.raises(ValueError, match='depth'):
        make_terrain('pothole', {'depth': 0.0})
