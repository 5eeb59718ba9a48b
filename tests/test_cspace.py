"""The rasterised C-space against exact checks: FCL per cell, and FCL against shapely."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.ndimage import binary_dilation, binary_erosion

from dlmkit.collision import CollisionChecker
from dlmkit.cspace import build_cspace, rasterise, yaws_for
from dlmkit.grid import Grid
from dlmkit.maps import Footprint, map_from_dict

from .conftest import polygon_map_dict


def _interior(mask: np.ndarray) -> np.ndarray:
    """Cells whose 3 x 3 neighbourhood is all free or all blocked: farther than one cell from
    the C-space boundary."""
    k = np.ones((3, 3), bool)
    return binary_erosion(mask, k, border_value=0) | ~binary_dilation(mask, k)


def _fcl_raster(checker, grid, yaw):
    xs, ys = grid.centers()
    return np.array([[checker.is_free(x, y, yaw) for x in xs] for y in ys])


@pytest.mark.parametrize("which", ["warehouse", "polygons"])
def test_raster_agrees_with_fcl_away_from_boundaries(warehouse, which):
    m = warehouse if which == "warehouse" else map_from_dict(polygon_map_dict())
    grid = Grid.covering(m.bounds, 0.1)
    cs = build_cspace(m, grid, m.object, orientations=6)
    checker = CollisionChecker(m, m.object)
    interior_all = np.ones(grid.shape, bool)
    exact_any = np.zeros(grid.shape, bool)
    near = 0
    for k, yaw in enumerate(cs.yaws):
        exact = _fcl_raster(checker, grid, yaw)
        interior = _interior(cs.free_by_yaw[k])
        assert np.array_equal(exact[interior], cs.free_by_yaw[k][interior]), f"yaw {yaw}"
        near += int((exact != cs.free_by_yaw[k]).sum())
        interior_all &= interior
        exact_any |= exact
    assert np.array_equal(exact_any[interior_all], cs.free[interior_all])
    assert cs.free.sum() > 0.2 * grid.size
    assert near < 0.05 * grid.size * len(cs.yaws)  # disagreements are only edge cells


def test_disc_footprint_is_exact_buffering(polygon_map):
    grid = Grid.covering(polygon_map.bounds, 0.05)
    disc = Footprint.disc(0.25)
    cs = build_cspace(polygon_map, grid, disc)
    assert len(cs.yaws) == 1
    xs, ys = grid.centers()
    xx, yy = np.meshgrid(xs, ys)
    import shapely

    pts = shapely.points(xx.ravel(), yy.ravel())
    obstacles = polygon_map.obstacle_union()
    clearance_obs = shapely.distance(obstacles, pts)
    clearance_wall = shapely.distance(polygon_map.boundary_polygon.exterior, pts)
    inside = shapely.contains_xy(polygon_map.boundary_polygon, xx.ravel(), yy.ravel())
    exact = (inside & (clearance_obs > 0.25) & (clearance_wall > 0.25)).reshape(grid.shape)
    # shapely's circles are 64-gons, so allow a band of 1 mm around the exact boundary
    margin = np.minimum(np.abs(clearance_obs - 0.25), np.abs(clearance_wall - 0.25))
    sure = margin.reshape(grid.shape) > 1e-3
    assert np.array_equal(exact[sure], cs.free[sure])


def test_fcl_agrees_with_shapely_on_random_poses(polygon_map):
    rng = np.random.default_rng(3)
    checker = CollisionChecker(polygon_map, polygon_map.object)
    walls = polygon_map.boundary_polygon
    obstacles = polygon_map.obstacle_union()
    x0, y0, x1, y1 = polygon_map.bounds
    poses = np.c_[
        rng.uniform(x0 - 0.3, x1 + 0.3, 3000),
        rng.uniform(y0 - 0.3, y1 + 0.3, 3000),
        rng.uniform(-math.pi, math.pi, 3000),
    ]
    for x, y, yaw in poses:
        shape = polygon_map.object.geometry(x, y, yaw)
        expected = walls.contains(shape) and not shape.intersects(obstacles)
        # circles in shapely are 64-gons: skip poses within 2 mm of touching
        if abs(shape.distance(obstacles)) < 2e-3 or shape.exterior.distance(walls.exterior) < 2e-3:
            continue
        assert checker.is_free(x, y, yaw) == expected, (x, y, yaw)


def test_rasterise_tests_cell_centres_exactly():
    grid = Grid((0.0, 0.0), 1.0, (4, 4))  # centres at 0.5, 1.5, 2.5, 3.5
    mask = np.zeros((4, 4), np.uint8)
    rasterise(mask, [("convex", np.array([[0.5, 0.5], [2.4, 0.5], [2.4, 1.5], [0.5, 1.5]]))], grid)
    assert mask.tolist() == [[0, 0, 0, 0], [0, 0, 0, 0], [1, 1, 0, 0], [1, 1, 0, 0]]
    mask[:] = 0
    rasterise(mask, [("circle", (2.0, 2.0), 0.75)], grid)
    assert mask.sum() == 4 and mask[1:3, 1:3].all()
    mask[:] = 0  # a non-convex L covering exactly three centres
    rasterise(mask, [("poly", np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]]))], grid)
    assert mask.tolist() == [[0, 0, 0, 0], [0, 0, 0, 0], [1, 0, 0, 0], [1, 1, 0, 0]]


def test_yaws_respect_symmetry():
    assert yaws_for(Footprint.rect((1, 2)), 4).tolist() == pytest.approx(
        [0, math.pi / 4, math.pi / 2, 3 * math.pi / 4]
    )
    tri = Footprint.polygon([[0.5, 0], [-0.25, 0.4], [-0.25, -0.4]])
    assert yaws_for(tri, 4)[-1] == pytest.approx(3 * math.pi / 2)
    assert yaws_for(Footprint.disc(1.0), 16).tolist() == [0.0]


def test_wall_band_marks_cells_near_the_boundary():
    m = map_from_dict(
        {
            "resolution": 0.05,
            "boundary": {"rect": [0, 0, 3, 3]},
            "goal": [1.5, 1.5],
            "object": {"radius": 0.2},
        }
    )
    grid = Grid.covering(m.bounds, 0.05)
    cs = build_cspace(m, grid, m.object, wall_band=0.1)
    xs, ys = grid.centers()
    xx, yy = np.meshgrid(xs, ys)
    wall_gap = np.minimum.reduce([xx, 3 - xx, yy, 3 - yy]) - 0.2
    assert np.array_equal(cs.near_wall, (wall_gap > 0) & (wall_gap < 0.1 - 1e-9))
