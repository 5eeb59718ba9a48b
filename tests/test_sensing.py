"""Range readings, the route look-ahead and the sensing features, against shapely's exact
geometry and a plain re-tracing of the path field."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point, box

from dlmkit.dlm import build_dlm
from dlmkit.errors import ConfigError
from dlmkit.field import PathField
from dlmkit.lookahead import Lookahead
from dlmkit.maps import Footprint, map_from_dict
from dlmkit.sensing import (
    MapSensing,
    RangeSensor,
    SensingOptions,
    blocked_cells,
    footprint_extent,
)


def _solid(m):
    """Obstacles and the outside of the boundary, exactly (shapely)."""
    x0, y0, x1, y1 = m.bounds
    outside = box(x0 - 5, y0 - 5, x1 + 5, y1 + 5).difference(m.boundary_polygon)
    return shapely.union_all([o.geometry for o in m.obstacles] + [outside])


def _free_points(solid, bounds, rng, n, margin=0.05):
    x0, y0, x1, y1 = bounds
    out = []
    while len(out) < n:
        p = Point(rng.uniform(x0, x1), rng.uniform(y0, y1))
        if not solid.contains(p) and solid.distance(p) > margin:
            out.append((p.x, p.y))
    return out


def test_blocked_cells_are_the_cells_whose_centre_is_in_an_obstacle_or_outside(polygon_map):
    blocked, grid = blocked_cells(polygon_map)
    solid = _solid(polygon_map)
    xs, ys = grid.centers()
    centres = shapely.points(np.tile(xs, len(ys)), np.repeat(ys, len(xs)))
    inside = shapely.contains(solid, centres).reshape(grid.shape)
    # cell centres on an edge may go either way
    on_edge = (shapely.distance(solid.boundary, centres) < 1e-9).reshape(grid.shape)
    assert blocked.shape == grid.shape and blocked.any() and not blocked.all()
    assert np.array_equal(blocked[~on_edge], inside[~on_edge])


def test_ranges_agree_with_exact_ray_casting_on_polygons(polygon_map):
    """Rays from random free points: the raster reading is within one cell of shapely's exact
    hit for all but grazing rays, and never stops in open space or passes through an
    obstacle's interior by more than a cell."""
    m = polygon_map
    blocked, grid = blocked_cells(m)
    res = grid.resolution
    solid = _solid(m)
    core = solid.buffer(-res)
    rays, max_range = 16, 2.0
    sensor = RangeSensor(blocked, grid, Footprint.disc(0.01), rays=rays, max_range=max_range)
    reach = 0.01 + max_range
    rng = np.random.default_rng(7)
    errors, stops_in_open, passes_through = [], 0, 0
    for x, y in _free_points(solid, m.bounds, rng, 150):
        heading = rng.uniform(-math.pi, math.pi)
        for k, hit in enumerate(sensor.hits(x, y, heading).tolist()):
            a = heading + 2 * math.pi * k / rays
            u = (math.cos(a), math.sin(a))
            far = LineString([(x, y), (x + (reach + 0.5) * u[0], y + (reach + 0.5) * u[1])])
            cut = far.intersection(solid)
            exact = Point(x, y).distance(cut) if not cut.is_empty else math.inf
            end = (x + min(hit, reach) * u[0], y + min(hit, reach) * u[1])
            if hit < math.inf and Point(end).distance(solid) > res:
                stops_in_open += 1
            if LineString([(x, y), end]).intersects(core):
                passes_through += 1
            if exact < reach - res:
                errors.append(abs(hit - exact))
    errors = np.array(errors)
    assert len(errors) > 1000
    assert stops_in_open == 0 and passes_through == 0
    assert np.mean(errors <= res) >= 0.98, np.percentile(errors, [50, 95, 99])
    assert np.median(errors) <= 0.25 * res


def test_footprint_extent_is_the_last_crossing_of_the_outline():
    """Against shapely: the farthest point of the footprint on each ray from its centre, for
    a non-convex polygon (an L that does not hold its centre) and a rectangle."""
    ell = Footprint.polygon([[-0.3, -0.3], [0.5, -0.3], [0.5, -0.1], [-0.1, -0.1], [-0.1, 0.4],
                             [-0.3, 0.4]])  # fmt: skip
    for fp in (ell, Footprint.rect((1.2, 0.8))):
        angles = np.random.default_rng(3).uniform(0, 2 * math.pi, 200)
        got = footprint_extent(fp, angles)
        poly = fp.geometry()
        for a, g in zip(angles, got, strict=True):
            ray = LineString([(0, 0), (3 * math.cos(a), 3 * math.sin(a))])
            pts = shapely.get_coordinates(ray.intersection(poly))
            farthest = np.hypot(pts[:, 0], pts[:, 1]).max() if len(pts) else 0.0  # a miss: 0
            assert g == pytest.approx(farthest, abs=1e-9)
    assert footprint_extent(Footprint.disc(0.15), np.zeros(3)).tolist() == [0.15] * 3


def test_gaps_are_measured_from_the_footprint_and_turn_with_the_heading():
    """A pallet 1 m in front of a wall (its centre 1.6 m away): the forward gap is 1.0 m long
    side on and 1.2 m end on; turning the heading by one ray shifts a disc's readings by one."""
    m = map_from_dict(
        {
            "resolution": 0.05,
            "boundary": {"rect": [0, 0, 6, 4]},
            "goal": [1, 2],
            "object": {"rect": {"size": [1.2, 0.8]}},
        }
    )
    blocked, grid = blocked_cells(m)
    s = RangeSensor(blocked, grid, m.object, rays=4, max_range=1.5)
    step = grid.resolution / 2
    side_on = s.read((4.4, 3.0, 0.0), 0.0)  # long axis along x: 0.6 m to the front edge
    end_on = s.read((4.4, 3.0, math.pi / 2), 0.0)  # turned: 0.4 m to the front edge
    assert side_on[0] == pytest.approx(1.0 / 1.5, abs=step / 1.5)
    assert end_on[0] == pytest.approx(1.2 / 1.5, abs=step / 1.5)
    assert side_on[1] == pytest.approx((1.0 - 0.4) / 1.5, abs=step / 1.5)  # left: y = 4
    assert end_on[1] == pytest.approx((1.0 - 0.6) / 1.5, abs=step / 1.5)
    assert s.read((5.5, 2.0, 0.0), 0.0)[0] == 0.0  # overlapping the wall reads 0
    disc = RangeSensor(blocked, grid, Footprint.disc(0.2), rays=8, max_range=1.5)
    pose = (4.9, 3.3, 0.0)
    turned = disc.read(pose, 0.3 + 2 * math.pi / 8)
    assert turned == pytest.approx(np.roll(disc.read(pose, 0.3), -1), abs=step / 1.5)


def test_gaps_of_a_turned_pallet_match_exact_geometry(polygon_map):
    """Each gap is the exact hit of the ray from the pallet's centre (shapely) less the exact
    reach of the placed pallet along it, within a cell, at yaws and headings of no symmetry
    (rays that graze an edge before their hit left out: there no raster is within a cell)."""
    m = polygon_map.replace(object=Footprint.rect((1.2, 0.8)))
    blocked, grid = blocked_cells(m)
    res = grid.resolution
    rays, max_range = 8, 2.5
    s = RangeSensor(blocked, grid, m.object, rays=rays, max_range=max_range)
    solid = _solid(m)
    rng = np.random.default_rng(5)
    checked = 0
    for x, y in _free_points(solid, m.bounds, rng, 40, margin=0.75):
        yaw, heading = rng.uniform(-math.pi, math.pi, 2)
        body = m.object.geometry(x, y, yaw)
        for k, gap in enumerate(s.read((x, y, yaw), heading).tolist()):
            a = heading + 2 * math.pi * k / rays
            ray = LineString([(x, y), (x + 6 * math.cos(a), y + 6 * math.sin(a))])
            hit = Point(x, y).distance(ray.intersection(solid))
            reach = Point(x, y).hausdorff_distance(ray.intersection(body))  # its far end
            want = min(max((hit - reach) / max_range, 0.0), 1.0)
            u = (math.cos(a), math.sin(a))
            before = LineString([(x, y), (x + (hit - 3 * res) * u[0], y + (hit - 3 * res) * u[1])])
            grazing = before.distance(solid) < res  # near an edge before the hit (or along it)
            if 0.0 < want < 1.0 and not grazing:
                checked += 1
                assert gap == pytest.approx(want, abs=res / max_range), (x, y, k)
    assert checked > 100


@pytest.fixture(scope="module")
def walled():
    """A 4 m room, a wall from the left side to x = 2.8 at y = 2, the goal above it."""
    m = map_from_dict(
        {
            "resolution": 0.05,
            "boundary": {"rect": [0, 0, 4, 4]},
            "obstacles": [{"rect": {"center": [1.4, 2.0], "size": [2.8, 0.1]}}],
            "goal": [1.0, 3.2],
            "object": {"circle": {"radius": 0.15}},
            "robot": {"radius": 0.1},
        }
    )
    return m, PathField.from_dlm(build_dlm(m))


def _retrace(field, x, y, d, h=0.005):
    """The route followed in small Euler steps with :meth:`PathField.at` (the reference)."""
    done = 0.0
    while done < d - 1e-12:
        length, ux, uy = field.at(x, y)
        s = min(h, d - done, length)
        if (ux == 0 and uy == 0) or s <= 0:
            break
        x, y, done = x + s * ux, y + s * uy, done + h
    return x, y


def test_lookahead_bends_round_the_wall(walled):
    m, field = walled
    ahead = Lookahead(field, m.goal, (0.5, 1.5))
    x, y = 1.0, 1.0  # below the wall, the goal straight above it
    (near, far) = ahead.points(x, y)
    straight = math.atan2(m.goal[1] - y, m.goal[0] - x)
    for p, d in ((near, 0.5), (far, 1.5)):
        assert field.length(*p) == pytest.approx(field.length(x, y) - d, abs=0.05)
        assert np.hypot(*(p - _retrace(field, x, y, d))) < 0.05
        bearing = math.atan2(p[1] - y, p[0] - x)
        assert abs(math.remainder(bearing - straight, math.tau)) > math.radians(60)
        assert p[0] > x and p[1] < 2.0 - 0.05  # toward the wall's open end, still below it
    # in the robot's frame: facing +x the route is ahead and a little to the left
    (c0, s0), (c1, s1) = ahead.directions(x, y, 0.0)
    assert c0 > 0.8 and 0 < s0 < 0.6 and c1 > 0.8 and 0 < s1 < 0.6
    (c, s), _ = ahead.directions(x, y, math.pi / 2)  # facing +y: to the right
    assert c == pytest.approx(s0, abs=1e-6) and s == pytest.approx(-c0, abs=1e-6)


def test_lookahead_matches_a_plain_retrace_everywhere_and_ends_at_the_goal(walled):
    m, field = walled
    ahead = Lookahead(field, m.goal, (0.5, 1.5))
    for x, y in [(0.5, 0.5), (3.0, 1.0), (3.4, 2.0), (2.5, 3.0), (3.6, 3.6)]:
        for p, d in zip(ahead.points(x, y), ahead.distances, strict=True):
            assert np.hypot(*(p - _retrace(field, x, y, d))) < 0.06, (x, y, d)
    # within a step of the end of the route the look-ahead is the goal itself
    assert ahead.points(1.1, 3.1) == pytest.approx(np.array([m.goal, m.goal]), abs=1e-6)
    assert ahead.directions(*m.goal, 0.0).tolist() == [[0.0, 0.0], [0.0, 0.0]]
    c, s = ahead.directions(1.3, 3.2, 0.0)[0]
    assert (c, s) == pytest.approx((-1.0, 0.0), abs=1e-6)


def test_features_have_the_size_and_bounds_of_the_options_on_any_map(walled, polygon_map):
    m, field = walled
    options = SensingOptions(object_rays=8, robot_rays=4, max_range=1.0, lookahead=(0.5, 1.5))
    s = MapSensing(m, field, options)
    low, high = s.bounds()
    assert s.size == len(low) == len(high) == 8 + 4 + 4 == len(options.names())
    rng = np.random.default_rng(0)
    for _ in range(100):
        robot = (rng.uniform(0, 4), rng.uniform(0, 4), rng.uniform(-4, 4))
        obj = (rng.uniform(0, 4), rng.uniform(0, 4), rng.uniform(-4, 4))
        f = s.features(robot, obj)
        assert len(f) == s.size and all(
            lo <= v <= hi for v, lo, hi in zip(f, low, high, strict=True)
        )
    # another map, no field needed without the look-ahead: the same options give one size
    ranges_only = SensingOptions(object_rays=8, robot_rays=4, max_range=1.0, lookahead=())
    other = MapSensing(polygon_map, options=ranges_only)
    assert len(other.features((1.5, 1.5, 0.0), (2.5, 2.2, 0.0))) == ranges_only.size == 12


def test_features_see_the_wall_in_front_of_the_object(walled):
    m, field = walled
    s = MapSensing(m, field, SensingOptions(object_rays=4, robot_rays=4, max_range=1.0))
    # object just below the wall, robot behind it facing +y (the wall is straight ahead)
    f = s.features((2.0, 1.0, math.pi / 2), (2.0, 1.6, 0.0))
    obj, robot = f[:4], f[4:8]
    assert obj[0] == pytest.approx((1.95 - 1.6 - 0.15) / 1.0, abs=0.03)  # ahead: the wall
    assert obj[2] == 1.0  # behind: open
    assert robot[2] == pytest.approx((1.0 - 0.1) / 1.0, abs=0.03)  # behind the robot: y = 0


@pytest.mark.parametrize(
    "options, match",
    [
        ({"object_rays": -1}, "object_rays"),
        ({"robot_rays": 2.5}, "robot_rays"),
        ({"max_range": 0.0}, "max_range"),
        ({"max_range": math.inf}, "max_range"),
        ({"lookahead": (1.5, 0.5)}, "lookahead"),
        ({"lookahead": (0.0,)}, "lookahead"),
        ({"lookahead": "far"}, "lookahead"),
    ],
)
def test_bad_options_are_one_clear_error(options, match):
    with pytest.raises(ConfigError, match=match):
        SensingOptions(**options)


def test_the_lookahead_without_a_field_is_one_clear_error(polygon_map):
    with pytest.raises(ConfigError, match="path field"):
        MapSensing(polygon_map)


def test_the_sensing_observation_is_the_geodesic_nine_then_what_map_sensing_reads():
    pytest.importorskip("pymunk")
    pytest.importorskip("gymnasium")
    from dlmkit.envs import PusherEnv
    from dlmkit.field import PathField
    from dlmkit.observations import OBSERVATIONS

    for kind, size in (("ranges", 25), ("ahead", 13), ("sensing", 29)):
        env = PusherEnv("examples/maps/hall.yaml", observation=kind)
        geo = PusherEnv("examples/maps/hall.yaml", observation="geodesic")
        assert env.observation_space.shape == (3 * size,) == (3 * OBSERVATIONS[kind].size,)
        ref = MapSensing(env.map, PathField.from_dlm(env.dlm), OBSERVATIONS[kind].sensing)
        obs, info = env.reset(seed=3)
        g, _ = geo.reset(seed=3)
        for step in range(6):
            assert obs[:9] == pytest.approx(g[:9], abs=1e-5)
            want = ref.features(info["robot_pose"], info["object_pose"])
            assert obs[9:size] == pytest.approx(want, abs=1e-5)
            assert env.observation_space.contains(obs)
            obs, _, _, _, info = env.step(step % 6)
            g, *_ = geo.step(step % 6)
