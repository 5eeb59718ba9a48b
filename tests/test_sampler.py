"""StartSampler: poses in their band, collision-free by an independent shapely check, never in
unreachable cells or the wall band; seeding; errors; the robot pose helper; speed."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import Point, Polygon

from dlmkit.collision import CollisionChecker
from dlmkit.dlm import build_dlm
from dlmkit.errors import ConfigError, SamplingError
from dlmkit.maps import load_map, map_from_dict
from dlmkit.sampler import StartSampler, outline_distance

ROOT = Path(__file__).resolve().parents[1]

POLYGONS = {
    "name": "polygons",
    "resolution": 0.1,
    "boundary": {"rect": [0, 0, 6, 4]},
    "goal": [5.2, 2.0],
    "obstacles": [
        # non-convex L
        {"polygon": [[1.0, 0.5], [2.2, 0.5], [2.2, 1.0], [1.5, 1.0], [1.5, 2.0], [1.0, 2.0]]},
        {"rect": {"center": [3.5, 2.6], "size": [1.2, 0.4], "angle_deg": 30}},  # rotated
        {"circle": {"center": [4.0, 1.0], "radius": 0.35}},
    ],
    "robot": {"radius": 0.1},
    "object": {"rect": {"size": [0.6, 0.3]}},
}
# A non-rectangular boundary with a room on the right behind a 0.2 m neck: the 0.5 x 0.3 object
# fits in the room but cannot get through, so the room is free and unreachable.
POCKET = {
    "name": "pocket",
    "resolution": 0.1,
    "boundary": {
        "polygon": [
            [0, 0],
            [5, 0],
            [5, 1.0],
            [5.1, 1.0],
            [5.1, 0.2],
            [6.5, 0.2],
            [6.5, 1.8],
            [5.1, 1.8],
            [5.1, 1.2],
            [5, 1.2],
            [5, 3],
            [2, 4],
            [0, 3],
        ]
    },
    "goal": [1.0, 1.5],
    "obstacles": [{"circle": {"center": [3.0, 1.5], "radius": 0.4}}],
    "robot": {"radius": 0.1},
    "object": {"rect": {"size": [0.5, 0.3]}},
}
ROOM = Polygon([(5.1, 0.2), (6.5, 0.2), (6.5, 1.8), (5.1, 1.8)])


@pytest.fixture(scope="module", params=["polygons", "pocket"])
def world(request):
    m = map_from_dict(POLYGONS if request.param == "polygons" else POCKET)
    return m, build_dlm(m)


@pytest.fixture(scope="module")
def pocket():
    m = map_from_dict(POCKET)
    return m, build_dlm(m)


def _shapely_free(m, fp, poses):
    """Independent of FCL: footprint polygons inside the boundary, clear of every obstacle
    (circles by their exact distance)."""
    boundary = Polygon(m.boundary)
    polys = [
        Polygon(fp.vertices_at(*p)) if not fp.is_disc else Point(p[0], p[1]).buffer(fp.radius)
        for p in poses
    ]
    ok = np.array([boundary.contains(p) for p in polys])
    for o in m.obstacles:
        if o.is_circle:
            c = Point(o.center)
            ok &= np.array([p.distance(c) >= o.radius - 1e-9 for p in polys])
        else:
            ok &= ~shapely.intersects(np.array(polys), Polygon(o.vertices))
    return ok


def _cell_values(dlm, poses, layer):
    """The band value of each pose's cell, computed here from the grid formula."""
    (x0, y0), r, (h, w) = dlm.grid.origin, dlm.grid.resolution, dlm.grid.shape
    cols = np.floor((poses[:, 0] - x0) / r).astype(int)
    rows = h - 1 - np.floor((poses[:, 1] - y0) / r).astype(int)
    assert dlm.valid[rows, cols].all(), "a pose lies in a cell that is not a valid start"
    if layer == "euclidean":
        cx = x0 + (np.arange(w) + 0.5) * r
        cy = y0 + (h - np.arange(h) - 0.5) * r
        d = np.hypot(cx[None, :] - dlm.map.goal[0], cy[:, None] - dlm.map.goal[1])
        return (d / d[dlm.valid].max())[rows, cols], (rows, cols)
    return getattr(dlm, layer)[rows, cols], (rows, cols)


@pytest.mark.parametrize("layer", ["total", "ddlm", "euclidean"])
@pytest.mark.parametrize("band", [(0.0, 0.3), (0.3, 0.7), (0.7, 1.0)])
def test_poses_lie_in_their_band_and_are_collision_free(world, layer, band):
    m, dlm = world
    s = StartSampler(dlm, m, layer=layer, seed=1)
    poses = s.sample(*band, n=300)
    assert poses.shape == (300, 3)
    values, _ = _cell_values(dlm, poses, layer)
    lo, hi = band
    assert np.all(values >= lo) and np.all((values < hi) | ((hi == 1.0) & (values <= 1.0)))
    assert _shapely_free(m, m.object, poses).all()
    assert np.all(np.abs(poses[:, 2]) <= math.pi)


def test_value_mode_band_covers_exactly_its_cells(world):
    m, dlm = world
    s = StartSampler(dlm, m, seed=0)
    rows, cols = s.cells(0.2, 0.6)
    v = dlm.total
    expect = dlm.valid & (v >= 0.2) & (v < 0.6)
    got = np.zeros_like(expect)
    got[rows, cols] = True
    assert np.array_equal(got, expect)
    # the hardest cell, whose value is exactly 1, belongs to [x, 1)
    rows, cols = s.cells(0.5, 1.0)
    assert np.nanmax(v[rows, cols]) == 1.0


def test_quantile_bands_have_equal_area(world):
    m, dlm = world
    s = StartSampler(dlm, m, mode="quantile", seed=0)
    n = int(dlm.valid.sum())
    parts = [s.cells(k / 4, (k + 1) / 4) for k in range(4)]
    sizes = [len(r) for r, _ in parts]
    assert sum(sizes) == n and max(sizes) - min(sizes) <= 1
    # bands are ordered: every value of one band is <= every value of the next
    vals = [dlm.total[r, c] for r, c in parts]
    assert all(a.max() <= b.min() for a, b in zip(vals, vals[1:], strict=False))
    poses = s.sample(0.75, 1.0, n=100)
    assert np.all(_cell_values(dlm, poses, "total")[0] >= vals[3].min())


def test_unreachable_pocket_is_never_sampled(pocket):
    m, dlm = pocket
    xs, _ = dlm.grid.centers()
    room_cells = dlm.cspace.free & (xs[None, :] > 5.2)
    assert room_cells.sum() > 50 and not (dlm.valid & room_cells).any()  # the fixture is right
    s = StartSampler(dlm, m, seed=2)
    for layer in ("total", "euclidean"):
        poses = s.sample(0.0, 1.0, n=2000, layer=layer)
        assert not shapely.contains_xy(ROOM, poses[:, 0], poses[:, 1]).any()


def test_wall_band_is_never_sampled(world):
    m, dlm = world
    assert (dlm.cspace.near_wall & dlm.valid).sum() == 0
    poses = StartSampler(dlm, m, seed=3).sample(0.0, 1.0, n=2000)
    _, (rows, cols) = _cell_values(dlm, poses, "total")
    assert not dlm.cspace.near_wall[rows, cols].any()


def _wall_gap(m, poses):
    """Shapely distance from the object's footprint at each pose to the map boundary."""
    wall = Polygon(m.boundary).exterior
    return np.array([wall.distance(m.object.geometry(*p)) for p in poses])


@pytest.mark.parametrize("band", [0.05, 0.3])
def test_sampled_footprints_keep_the_wall_band_at_their_own_yaw(world, band):
    """A cell outside the band may hold yaws that reach into it; the sampler must not draw
    them (shapely distance, independent of FCL)."""
    m, _ = world
    dlm = build_dlm(m, wall_band=band)
    poses = StartSampler(dlm, m, seed=5).sample(0.0, 1.0, n=1500)
    gap = _wall_gap(m, poses)
    assert gap.min() >= band - 1e-6
    # and the band is a margin, not a ban: poses just outside it are drawn
    assert gap.min() < band + 0.1
    assert _shapely_free(m, m.object, poses).all()


def test_checker_wall_margin_matches_shapely_distance():
    m = map_from_dict(POLYGONS)
    checker = CollisionChecker(m, m.object, wall_margin=0.25)
    plain = CollisionChecker(m, m.object)
    rng = np.random.default_rng(7)
    poses = np.column_stack(
        [rng.uniform(0, 6, 3000), rng.uniform(0, 4, 3000), rng.uniform(-math.pi, math.pi, 3000)]
    )
    gap = _wall_gap(m, poses)
    ref = _shapely_free(m, m.object, poses) & (gap >= 0.25)
    got = checker.free(poses)
    near = np.abs(gap - 0.25) < 1e-3
    assert (got == ref)[~near].all()
    assert got.sum() < plain.free(poses).sum()  # the margin removed poses


def test_poses_are_spread_inside_the_cell_not_at_its_centre(world):
    m, dlm = world
    s = StartSampler(dlm, m, seed=4)
    poses = s.sample(0.0, 1.0, n=3000)
    xs, ys = dlm.grid.centers()
    _, (rows, cols) = _cell_values(dlm, poses, "total")
    off = np.column_stack((poses[:, 0] - xs[cols], poses[:, 1] - ys[rows])) / dlm.resolution
    assert np.all(np.abs(off) < 0.5)
    assert np.allclose(off.std(axis=0), 1 / math.sqrt(12), atol=0.03)  # uniform on the cell


def test_yaw_modes(world):
    m, dlm = world
    fixed = StartSampler(dlm, m, yaw=0.0, seed=5).sample(0.0, 1.0, n=200)
    assert np.all(fixed[:, 2] == 0.0) and _shapely_free(m, m.object, fixed).all()
    facing = StartSampler(dlm, m, yaw="goal", seed=5).sample(0.0, 1.0, n=200)
    gx, gy = m.goal
    assert np.allclose(facing[:, 2], np.arctan2(gy - facing[:, 1], gx - facing[:, 0]))
    uniform = StartSampler(dlm, m, seed=5).sample(0.0, 1.0, n=2000)
    assert np.histogram(uniform[:, 2], bins=4, range=(-math.pi, math.pi))[0].min() > 300


def test_same_seed_same_poses_and_own_rng(world):
    m, dlm = world
    a = StartSampler(dlm, m, seed=9).sample(0.2, 0.8, n=50)
    b = StartSampler(dlm, m, seed=9).sample(0.2, 0.8, n=50)
    c = StartSampler(dlm, m, seed=10).sample(0.2, 0.8, n=50)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    s = StartSampler(dlm, m, seed=9)
    one = [s.sample(0.2, 0.8) for _ in range(5)]
    s.reseed(9)
    assert np.array_equal(one, [s.sample(0.2, 0.8) for _ in range(5)])
    # an explicit Generator leaves the sampler's own stream alone
    s.reseed(9)
    s.sample(0.2, 0.8, n=5, rng=np.random.default_rng(0))
    assert np.array_equal(s.sample(0.2, 0.8, n=50), a)


def test_empty_band_error_names_band_layer_and_range(world):
    m, dlm = world
    s = StartSampler(dlm, m, layer="ddlm", seed=0)
    lo = float(np.nanmin(dlm.ddlm))
    assert lo > 0  # no valid cell sits exactly on the goal at this resolution
    with pytest.raises(SamplingError, match=r"band \[0, 1e-06\) of layer 'ddlm'.*values in \["):
        s.sample(0.0, 1e-6)
    n = int(dlm.valid.sum())  # cell of rank p has quantile p / n: none lies in this band
    with pytest.raises(SamplingError, match="quantile band"):
        s.sample((n // 2 + 0.25) / n, (n // 2 + 0.5) / n, mode="quantile")
    with pytest.raises(ConfigError, match="low < high"):
        s.sample(0.5, 0.2)
    with pytest.raises(ConfigError, match="layer"):
        s.sample(0.0, 1.0, layer="odlm")


def test_exhausted_attempts_raise_a_clear_error():
    # A corridor 0.5 m wide: the 1.0 x 0.3 object fits lengthwise only.
    m = map_from_dict(
        {
            "resolution": 0.05,
            "boundary": {"rect": [0, 0, 6, 0.5]},
            "goal": [5.0, 0.25],
            "object": {"rect": {"size": [1.0, 0.3]}},
        }
    )
    dlm = build_dlm(m)
    s = StartSampler(dlm, m, yaw=math.pi / 2, seed=0, attempts=20)
    # no pose at all after `attempts` tries: the band is given up on, whatever n asks for
    with pytest.raises(SamplingError, match=r"only 0 of 3 collision-free poses in 20 tries"):
        s.sample(0.0, 1.0, n=3)
    assert _shapely_free(m, m.object, StartSampler(dlm, m, yaw=0.0).sample(0, 1, n=50)).all()


def test_a_band_where_few_poses_fit_never_runs_out(warehouse):
    """The warehouse's 22 cells nearest the goal (Euclidean ratio < 1/16, the first band of
    the paper's CVU2) hold the pallet at few yaws: about 6 % of the drawn poses are free, so 100
    checks per pose failed about one draw in 800 and stopped a training run."""
    from dlmkit.rl.settings import setting

    dlm = build_dlm(warehouse, wall_band=setting("tuned").wall_band)
    s = StartSampler(dlm, warehouse, layer="euclidean", seed=0)
    assert s.cells(0.0, 0.0625)[0].size == 22
    poses = np.array([s.sample(0.0, 0.0625) for _ in range(3000)])  # old budget: ~4 failures
    assert _shapely_free(warehouse, warehouse.object, poses).all()
    assert (s.value_of(poses, "euclidean") < 0.0625).all()


@pytest.mark.parametrize("side", ["any", "behind"])
def test_robot_pose_near_the_object(world, side):
    m, dlm = world
    s = StartSampler(dlm, m, seed=6)
    boundary = Polygon(m.boundary)
    spread = math.pi / 4
    placed = 0
    for obj in s.sample(0.0, 1.0, n=60):
        try:
            robot = s.sample_robot(obj, distance=(0.2, 0.8), side=side, spread=spread)
        except SamplingError:
            continue  # e.g. "behind" an object whose back faces a wall
        placed += 1
        disc = Point(robot[0], robot[1]).buffer(m.robot.radius)
        body = Polygon(m.object.vertices_at(*obj))
        gap = body.exterior.distance(Point(robot[0], robot[1]))
        assert not body.contains(Point(robot[0], robot[1]))
        assert 0.2 - 1e-9 <= gap <= 0.8 + 1e-9
        assert not disc.intersects(body) and boundary.contains(disc)
        assert all(disc.distance(o.geometry) > 0 for o in m.obstacles)
        # heading faces the object's centre
        assert math.isclose(robot[2], math.atan2(obj[1] - robot[1], obj[0] - robot[0]))
        if side == "behind":
            away = math.atan2(obj[1] - m.goal[1], obj[0] - m.goal[0])
            seen = math.atan2(robot[1] - obj[1], robot[0] - obj[0])
            assert abs(math.remainder(seen - away, math.tau)) <= spread + 1e-9
    assert placed >= 40


def test_robot_pose_errors(world):
    m, dlm = world
    s = StartSampler(dlm, m, seed=0)
    obj = s.sample(0.0, 1.0)
    with pytest.raises(ConfigError, match="distance"):
        s.sample_robot(obj, distance=(1.0, 0.5))
    with pytest.raises(ConfigError, match="side"):
        s.sample_robot(obj, side="front")
    with pytest.raises(SamplingError, match="no collision-free robot pose"):
        s.sample_robot(obj, distance=(50.0, 51.0), attempts=50)  # all outside the map


def test_outline_distance_matches_shapely():
    from dlmkit.maps import Footprint

    fp = Footprint.polygon([[-0.5, -0.3], [0.6, -0.3], [0.6, 0.4], [0.0, 0.0], [-0.5, 0.4]])
    pose = (1.0, 2.0, 0.7)
    rng = np.random.default_rng(0)
    pts = rng.uniform(-1, 1, (200, 2)) + pose[:2]
    poly = Polygon(fp.vertices_at(*pose))
    want = np.array(
        [poly.exterior.distance(Point(p)) * (-1 if poly.contains(Point(p)) else 1) for p in pts]
    )
    assert np.allclose(outline_distance(pts, fp, pose), want)


def test_sampler_pickles_without_fcl_objects(world):
    import pickle

    m, dlm = world
    s = StartSampler(dlm, m, seed=1)
    s.sample(0.0, 1.0)  # builds the FCL checkers
    t = pickle.loads(pickle.dumps(s))
    s.reseed(3)
    t.reseed(3)
    assert np.array_equal(s.sample(0, 1, n=20), t.sample(0, 1, n=20))


def test_ten_thousand_warehouse_poses_are_valid_and_in_band():
    # the speed is measured by benchmarks/sampler.py, beside a plain per-pose loop
    m = load_map(ROOT / "examples" / "maps" / "warehouse.yaml")
    s = StartSampler(build_dlm(m), m, seed=0)
    poses = s.sample(0.0, 0.5, n=10_000)
    assert poses.shape == (10_000, 3)
    v = s.value_of(poses)
    assert ((v >= 0.0) & (v < 0.5)).all()
    checker = CollisionChecker(m, m.object)
    assert all(checker.is_free(*p) for p in poses[::50])


# ------------------------------------------------------------------------------ CLI and docs


def test_cli_sample_writes_csv_and_plot(tmp_path):
    from dlmkit.cli import main

    path = tmp_path / "polygons.yaml"
    import yaml

    path.write_text(yaml.safe_dump(POLYGONS))
    csv_path, png = tmp_path / "poses.csv", tmp_path / "poses.png"
    rc = main(
        [
            "sample",
            str(path),
            "--band",
            "0.2",
            "0.6",
            "-n",
            "40",
            "--seed",
            "3",
            "-o",
            str(csv_path),
            "--plot",
            str(png),
            "--robot",
            "any",
            "-q",
        ]
    )
    assert rc == 0
    rows = np.genfromtxt(csv_path, delimiter=",", names=True)
    assert rows.dtype.names == ("x", "y", "yaw", "value", "robot_x", "robot_y", "robot_yaw")
    assert len(rows) == 40 and np.all((rows["value"] >= 0.2) & (rows["value"] < 0.6))
    m = map_from_dict(POLYGONS)
    poses = np.column_stack((rows["x"], rows["y"], rows["yaw"]))
    # the CSV keeps 6 decimals, which moves a pose by under 1e-6 m: far below any clearance
    assert _shapely_free(m, m.object, poses).all()
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # same seed, same file
    again = tmp_path / "again.csv"
    main(
        [
            "sample",
            str(path),
            "--band",
            "0.2",
            "0.6",
            "-n",
            "40",
            "--seed",
            "3",
            "-o",
            str(again),
            "--robot",
            "any",
            "-q",
        ]
    )
    assert again.read_text() == csv_path.read_text()


def test_cli_sample_errors_exit_2_and_leave_no_file(tmp_path, capsys):
    from dlmkit.cli import main

    path = tmp_path / "polygons.yaml"
    import yaml

    path.write_text(yaml.safe_dump(POLYGONS))
    out = tmp_path / "poses.csv"
    rc = main(["sample", str(path), "--band", "0", "1e-9", "--layer", "ddlm", "-o", str(out)])
    assert rc == 2 and not out.exists() and list(tmp_path.iterdir()) == [path]
    assert "holds no valid start cell" in capsys.readouterr().err
    assert main(["sample", str(path), "--yaw", "north"]) == 2


def test_docs_sampler_md_code_runs(monkeypatch):
    """Every ```python block of docs/sampler.md, in order, in one namespace."""
    import re

    text = (ROOT / "docs" / "sampler.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) >= 3
    monkeypatch.chdir(ROOT)
    namespace: dict = {"__name__": "docs_sampler"}
    for block in blocks:
        exec(compile(block, "docs/sampler.md", "exec"), namespace)
    assert namespace["resumed"].episode >= 1000  # PP1 ran through both stages
