"""Tests of the exact (visibility) and OMPL (PRM* roadmap) distance fields."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra
from shapely.geometry import Point

from dlmkit.cspace import build_cspace, free_geometry
from dlmkit.errors import ConfigError, PlanningError
from dlmkit.grid import Grid
from dlmkit.maps import map_from_dict
from dlmkit.planners import distance_field
from dlmkit.planners import exact as exact_planner
from dlmkit.planners import ompl as ompl_planner

from .conftest import polygon_map_dict


def _setup(data: dict, resolution: float, body: str = "object"):
    m = map_from_dict({"resolution": resolution, **data})
    fp = m.object if body == "object" else m.robot
    return m, build_cspace(m, Grid.covering(m.bounds, resolution), fp)


def _cell_xy(cs, rr, cc) -> np.ndarray:
    xs, ys = cs.grid.centers()
    return np.c_[xs[cc], ys[rr]]


def _around_disc(c: np.ndarray, goal: np.ndarray, centre: np.ndarray, rho: float) -> np.ndarray:
    """Shortest path length from points c (n, 2) to goal around a disc (centre, rho)."""
    out = np.linalg.norm(c - goal, axis=1)
    gc = goal - centre
    dg = math.hypot(*gc)
    for i, p in enumerate(c):
        pc = p - centre
        dp = math.hypot(*pc)
        seg = goal - p
        t = np.clip(np.dot(centre - p, seg) / np.dot(seg, seg), 0.0, 1.0)
        if np.linalg.norm(p + t * seg - centre) >= rho:
            continue  # the straight segment clears the disc
        angle = math.acos(np.clip(np.dot(pc, gc) / (dp * dg), -1.0, 1.0))
        arc = angle - math.acos(rho / dp) - math.acos(rho / dg)
        out[i] = math.sqrt(dp**2 - rho**2) + math.sqrt(dg**2 - rho**2) + rho * arc
    return out


def _reference(m, cs, rr, cc) -> np.ndarray:
    """Brute force: Dijkstra over the visibility graph of all vertices of the free component
    of the goal, then each cell's best visible vertex, all visibility tested with shapely."""
    fg = free_geometry(m, cs.footprint, cs.yaws)
    region = next(p for p in shapely.get_parts(fg) if p.buffer(1e-9).covers(Point(m.goal)))
    rings = [region.exterior, *region.interiors]
    pts = np.vstack([np.asarray(m.goal, float)] + [np.asarray(r.coords)[:-1] for r in rings])
    grown = region.buffer(1e-7)
    shapely.prepare(grown)
    i, j = np.triu_indices(len(pts), 1)
    vis = shapely.covers(grown, shapely.linestrings(np.stack([pts[i], pts[j]], axis=1)))
    i, j = i[vis], j[vis]
    w = np.linalg.norm(pts[i] - pts[j], axis=1)
    n = len(pts)
    dist = dijkstra(csr_matrix((np.r_[w, w], (np.r_[i, j], np.r_[j, i])), shape=(n, n)), indices=0)
    out = []
    for q in _cell_xy(cs, rr, cc):
        seen = shapely.covers(
            grown, shapely.linestrings(np.stack([np.broadcast_to(q, pts.shape), pts], axis=1))
        )
        out.append(np.min(np.where(seen, np.linalg.norm(pts - q, axis=1) + dist, np.inf)))
    return np.array(out)


ROOM = {"boundary": {"rect": [0, 0, 4, 3]}, "goal": [3.0, 1.5], "object": {"radius": 0.2}}

DISC_OBSTACLE = {
    "boundary": {"rect": [0, 0, 6, 4]},
    "goal": [5.5, 2.0],
    "obstacles": [{"circle": {"center": [3.0, 2.0], "radius": 0.5}}],
    "object": {"radius": 0.2},
}

# a U-shaped (non-convex) shelf, a box and a disc
CLUTTER = {
    "boundary": {"rect": [0, 0, 5, 4]},
    "goal": [4.5, 0.5],
    "obstacles": [
        {
            "polygon": [
                [1.0, 1.0],
                [3.0, 1.0],
                [3.0, 3.0],
                [2.6, 3.0],
                [2.6, 1.4],
                [1.4, 1.4],
                [1.4, 3.0],
                [1.0, 3.0],
            ]
        },
        {"rect": {"center": [4.0, 2.5], "size": [0.6, 0.4], "angle_deg": 30}},
        {"circle": {"center": [0.5, 0.5], "radius": 0.2}},
    ],
    "object": {"radius": 0.15},
}


# --------------------------------------------------------------------------- exact


def test_exact_empty_room_is_straight_line_distance():
    m, cs = _setup(ROOM, 0.05)
    d = exact_planner.distance_field(m, cs)
    rr, cc = np.nonzero(cs.free)
    straight = np.linalg.norm(_cell_xy(cs, rr, cc) - m.goal, axis=1)
    assert np.isnan(d[~cs.free]).all()
    np.testing.assert_allclose(d[rr, cc], straight, rtol=0, atol=1e-9)


def test_exact_disc_obstacle_matches_tangent_and_arc_geodesic():
    # The C-obstacle is a disc of radius rho = 0.7, drawn as the circumscribed 64-gon, which
    # lies between the discs of radius rho and rho / cos(pi / 64). A bigger obstacle only
    # makes paths longer, so the exact field lies between the two analytic geodesics. The
    # geodesic's derivative in the radius is the angle wrapped, so they differ by at most
    # pi rho (1 / cos(pi / 64) - 1) = 2.6 mm.
    m, cs = _setup(DISC_OBSTACLE, 0.05)
    d = exact_planner.distance_field(m, cs)
    rr, cc = np.nonzero(cs.free)
    xy = _cell_xy(cs, rr, cc)
    goal, centre, rho = np.asarray(m.goal), np.array([3.0, 2.0]), 0.7
    lower = _around_disc(xy, goal, centre, rho)
    upper = _around_disc(xy, goal, centre, rho / math.cos(math.pi / 64))
    got = d[rr, cc]
    assert np.isfinite(got).all()
    tol = 1e-9
    assert (got >= lower - tol).all() and (got <= upper + tol).all()
    behind = (np.abs(xy[:, 1] - 2.0) < 0.3) & (xy[:, 0] < 2.0)  # where the path wraps the disc
    assert behind.sum() > 50 and (upper[behind] - lower[behind]).max() < 2.7e-3
    assert (got[behind] - np.linalg.norm(xy[behind] - goal, axis=1)).min() > 0.05


def test_exact_matches_brute_force_on_nonconvex_map():
    m, cs = _setup(CLUTTER, 0.05)
    d = exact_planner.distance_field(m, cs)
    rr, cc = np.nonzero(np.isfinite(d))
    pick = np.random.default_rng(0).choice(len(rr), 150, replace=False)
    rr, cc = rr[pick], cc[pick]
    ref = _reference(m, cs, rr, cc)
    ok = np.isfinite(ref)  # a free raster cell may fall a hair outside the 64-gons
    assert ok.sum() >= 145
    err = np.abs(d[rr, cc][ok] - ref[ok])
    assert err.max() < 1e-9  # measured: below 1e-15
    # the cones only prune work: the same field as letting every source update every cell
    full = exact_planner.distance_field(m, cs, prune=False)
    both = np.isfinite(d)
    assert np.array_equal(both, np.isfinite(full))
    assert np.abs(d[both] - full[both]).max() < 1e-9


def test_exact_unreachable_pocket_is_nan():
    # a U whose 0.2 m mouth a disc of radius 0.2 (0.4 m across) cannot pass
    data = {
        "boundary": {"rect": [0, 0, 5, 4]},
        "goal": [4.5, 2.0],
        "object": {"radius": 0.2},
        "obstacles": [
            {
                "polygon": [
                    [1.0, 1.0],
                    [3.0, 1.0],
                    [3.0, 1.9],
                    [2.8, 1.9],
                    [2.8, 1.2],
                    [1.2, 1.2],
                    [1.2, 2.8],
                    [2.8, 2.8],
                    [2.8, 2.1],
                    [3.0, 2.1],
                    [3.0, 3.0],
                    [1.0, 3.0],
                ]
            }
        ],
    }
    m, cs = _setup(data, 0.05)
    d = exact_planner.distance_field(m, cs)
    xs, ys = cs.grid.centers()
    pocket = (xs[None, :] > 1.3) & (xs[None, :] < 2.7) & (ys[:, None] > 1.3) & (ys[:, None] < 2.7)
    assert (cs.free & pocket).sum() > 100  # the pocket is free space ...
    assert np.isnan(d[cs.free & pocket]).all()  # ... that the footprint cannot reach
    assert np.isfinite(d[cs.free & ~pocket]).all()


def test_exact_goal_not_free_raises():
    data = {**ROOM, "goal": [0.1, 1.5]}  # 0.1 m from the wall, the disc needs 0.2
    m, cs = _setup(data, 0.05)
    with pytest.raises(PlanningError, match="goal"):
        exact_planner.distance_field(m, cs)


def test_exact_pallet_at_many_yaws_matches_brute_force():
    data = {**CLUTTER, "object": {"rect": {"size": [0.6, 0.3]}}, "goal": [4.4, 0.5]}
    m = map_from_dict({"resolution": 0.05, **data})
    cs = build_cspace(m, Grid.covering(m.bounds, 0.05), m.object, orientations=8)
    d = distance_field("exact", m, cs)  # through the registry
    rr, cc = np.nonzero(np.isfinite(d))
    pick = np.random.default_rng(1).choice(len(rr), 80, replace=False)
    ref = _reference(m, cs, rr[pick], cc[pick])
    ok = np.isfinite(ref)
    assert np.abs(d[rr[pick], cc[pick]][ok] - ref[ok]).max() < 1e-9


def test_exact_matches_brute_force_with_polygon_boundary_and_pocket():
    # the shared fixture: a non-rectangular boundary and a pocket the pallet cannot enter
    m = map_from_dict(polygon_map_dict())
    cs = build_cspace(m, Grid.covering(m.bounds, 0.05), m.object)
    d = exact_planner.distance_field(m, cs)
    rr, cc = np.nonzero(cs.free)
    pick = np.random.default_rng(2).choice(len(rr), 150, replace=False)
    ref = _reference(m, cs, rr[pick], cc[pick])
    got = d[rr[pick], cc[pick]]
    assert np.array_equal(np.isfinite(got), np.isfinite(ref))  # NaN exactly in the pocket
    assert (~np.isfinite(ref)).sum() > 0
    assert np.abs(got[np.isfinite(ref)] - ref[np.isfinite(ref)]).max() < 1e-9


# --------------------------------------------------------------------------- OMPL


def test_ompl_disc_close_to_exact():
    m, cs = _setup(CLUTTER, 0.05)
    e = exact_planner.distance_field(m, cs)
    d = ompl_planner.distance_field(m, cs, milestones=400, seed=0)
    assert np.array_equal(np.isfinite(d), np.isfinite(e))
    far = np.isfinite(e) & (e > 0.5)
    rel = (d[far] - e[far]) / e[far]
    # measured with 400 milestones, seeds 0, 1, 2: mean 2.6 / 1.8 / 2.4 %, max 23 / 21 / 32 %
    # (a few cells whose nearest vertices lead round the long way), min -1e-16: a roadmap
    # path is a real path, and FCL's discs fit inside the 64-gons of the exact planner
    assert rel.mean() < 0.05
    assert rel.max() < 0.5
    assert rel.min() > -0.01


def test_ompl_is_reproducible_under_a_seed():
    m, cs = _setup(ROOM, 0.1)
    a = ompl_planner.distance_field(m, cs, milestones=60, seed=3)
    b = ompl_planner.distance_field(m, cs, milestones=60, seed=3)
    c = ompl_planner.distance_field(m, cs, milestones=60, seed=4)
    assert np.array_equal(a, b, equal_nan=True)
    assert not np.array_equal(a, c, equal_nan=True)
    assert np.isfinite(a[cs.free]).all() and np.isnan(a[~cs.free]).all()


def test_ompl_se2_pallet_reachable_and_not_shorter_than_exact():
    data = {
        "boundary": {"rect": [0, 0, 4, 3]},
        "goal": [3.2, 1.5],
        "obstacles": [{"rect": {"center": [2.0, 1.0], "size": [0.4, 2.0]}}],
        "object": {"rect": {"size": [0.6, 0.3]}},
    }
    m = map_from_dict({"resolution": 0.1, **data})
    cs = build_cspace(m, Grid.covering(m.bounds, 0.1), m.object, orientations=8)
    e = exact_planner.distance_field(m, cs)
    d = ompl_planner.distance_field(m, cs, milestones=250, seed=0)
    reach = np.isfinite(e)
    assert reach.sum() > 300 and np.isfinite(d[reach]).all()
    # a roadmap path is a real path of the turning pallet; the exact field is the geodesic of
    # the union over 8 yaws, which continuous yaws can beat only by a little. Measured with
    # seeds 0, 1, 2: d - e >= 0 on every cell, mean excess 5.3 / 4.1 / 4.6 % of max(e, 0.5 m)
    assert (d[reach] >= e[reach] - 0.05).all()
    assert np.mean((d[reach] - e[reach]) / np.maximum(e[reach], 0.5)) < 0.15


def test_ompl_rejects_bad_options_and_blocked_goal():
    m, cs = _setup(ROOM, 0.1)
    with pytest.raises(ConfigError, match="milestones"):
        ompl_planner.distance_field(m, cs, milestones=0)
    with pytest.raises(ConfigError, match="k"):
        ompl_planner.distance_field(m, cs, k=0)
    m2, cs2 = _setup({**ROOM, "goal": [0.1, 1.5]}, 0.1)
    with pytest.raises(PlanningError, match="goal"):
        ompl_planner.distance_field(m2, cs2, milestones=20)
