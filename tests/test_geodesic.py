"""The path-length field as the learner's guide: the field itself (core), and the geodesic and
sparse rewards and the geodesic observation of the pusher env, on the hall (a wall that the
shortest path must go round)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dlmkit.dlm import build_dlm
from dlmkit.field import PathField, fill_distance
from dlmkit.maps import load_map

from .conftest import ROOT

HALL = ROOT / "examples" / "maps" / "hall.yaml"


@pytest.fixture(scope="module")
def hall_dlm():
    return build_dlm(load_map(HALL), wall_band=0.3)


@pytest.fixture(scope="module")
def hall_field(hall_dlm):
    return PathField.from_dlm(hall_dlm)


# ----------------------------------------------------------------------------- the field


def test_field_equals_the_dlm_distance_at_cell_centres(hall_dlm, hall_field):
    d = hall_dlm.distance
    xs, ys = hall_dlm.grid.centers()
    rows, cols = np.nonzero(np.isfinite(d))
    got = np.array([hall_field.length(xs[j], ys[i]) for i, j in zip(rows, cols, strict=True)])
    np.testing.assert_allclose(got, d[rows, cols], rtol=0, atol=1e-9)
    # the wall band is not a valid start but the object can stand there: it has a value
    band = hall_dlm.cspace.near_wall & ~hall_dlm.valid
    assert band.any() and np.isfinite(d[band]).all()


def test_field_is_finite_everywhere_and_grows_away_from_reachable_cells(hall_dlm, hall_field):
    x0, y0, x1, y1 = hall_dlm.map.bounds
    rng = np.random.default_rng(0)
    pts = rng.uniform([x0 - 1, y0 - 1], [x1 + 1, y1 + 1], size=(3000, 2))
    for x, y in pts:
        length, ux, uy = hall_field.at(x, y)
        assert math.isfinite(length) and length >= 0
        assert ux * ux + uy * uy == pytest.approx(1.0) or ux == uy == 0.0
    # blocked cells: the nearest reachable value plus the distance to it, so never below it
    d, filled = hall_dlm.distance, hall_field.filled
    blocked = ~np.isfinite(d)
    assert blocked.any()
    assert filled[blocked].min() >= np.nanmin(d)
    # against a brute-force nearest-reachable-cell search on a few blocked cells
    ri, ci = np.nonzero(np.isfinite(d))
    for i, j in list(zip(*np.nonzero(blocked), strict=True))[::997]:
        gap = np.hypot(ri - i, ci - j)
        k = np.argmin(gap)
        expect = d[ri[k], ci[k]] + gap[k] * hall_dlm.resolution
        # ties between equally near cells may pick either value
        ties = np.isclose(gap, gap[k])
        lo = (d[ri[ties], ci[ties]] + gap[k] * hall_dlm.resolution).min()
        hi = (d[ri[ties], ci[ties]] + gap[k] * hall_dlm.resolution).max()
        assert lo - 1e-9 <= filled[i, j] <= hi + 1e-9, (i, j, filled[i, j], expect)


def test_field_direction_goes_round_the_wall(hall_field):
    # below the wall (which spans x 0..4 at y = 3) the path leads right, to the wall's end,
    # although the goal (1.2, 4.6) lies up and to the left
    ux, uy = hall_field.direction(1.5, 1.5)
    assert ux > 0.8
    # past the wall's end it turns up and back left towards the goal
    ux, uy = hall_field.direction(4.8, 3.5)
    assert ux < 0 and uy > 0
    # above the wall it points at the goal
    ux, uy = hall_field.direction(3.0, 4.6)
    assert ux < -0.95


def test_fill_distance_needs_one_reachable_cell():
    from dlmkit.errors import ConfigError

    with pytest.raises(ConfigError, match="no reachable cell"):
        fill_distance(np.full((3, 3), np.nan), 0.1)


# ----------------------------------------------------------------------------- the env

gymnasium = pytest.importorskip("gymnasium")
pytest.importorskip("pymunk")

from dlmkit.envs import PusherEnv  # noqa: E402

GOAL = (1.2, 4.6)


def _hall_env(hall_dlm, **kw):
    kw.setdefault("control_period", 1.0)
    return PusherEnv(hall_dlm.map, dlm=hall_dlm, **kw)


def _push(env, obj, robot, steps=4):
    """Total reward of driving straight ahead (action F) from the given start."""
    env.reset(seed=0, options={"object_pose": obj, "robot_pose": robot})
    total = 0.0
    for _ in range(steps):
        _, r, terminated, truncated, info = env.step(0)
        total += r
        assert not (terminated or truncated)
    return total, info


def test_geodesic_reward_prefers_the_push_round_the_wall(hall_dlm):
    obj = (3.0, 1.5, 0.0)
    # round: pushed right, towards the wall's end; into: pushed up, at the wall, which the
    # goal lies straight behind
    round_ = (obj, (2.23, 1.5, 0.0))
    into = (obj, (3.0, 0.93, math.pi / 2))
    geo = _hall_env(hall_dlm, reward="geodesic")
    euc = _hall_env(hall_dlm, reward="euclidean")
    g_round, info_round = _push(geo, *round_)
    g_into, info_into = _push(geo, *into)
    e_round, _ = _push(euc, *round_)
    e_into, _ = _push(euc, *into)
    assert info_round["object_pose"][0] > 3.6  # the pushes did move the object
    assert info_into["object_pose"][1] > 1.9
    assert g_round > g_into
    assert e_round < e_into
    assert g_round > 0 > e_round  # the Euclidean reward punishes the push that solves it


def test_potential_based_shaping_sums_to_the_potential_change(hall_dlm):
    env = _hall_env(hall_dlm, reward="geodesic", shaping_discount=1.0, contact_mode="add")
    obs, info = env.reset(seed=2)
    phi0, total, contacts = info["potential"], 0.0, 0
    rng = np.random.default_rng(2)
    for _ in range(60):
        _, r, terminated, truncated, info = env.step(int(rng.integers(6)))
        total += r
        contacts += info["collision"]
        assert not terminated
        if truncated:
            break
    assert total + contacts * env.reward.contact_penalty == pytest.approx(
        info["potential"] - phi0, abs=1e-9
    )
    # with gamma < 1 each step is gamma * phi(s') - phi(s)
    env = _hall_env(hall_dlm, reward="geodesic", shaping_discount=0.9, contact_mode="add")
    phi = env.reset(seed=3)[1]["potential"]
    for _ in range(20):
        _, r, terminated, _, info = env.step(int(rng.integers(6)))
        expect = 0.9 * info["potential"] - phi - env.reward.contact_penalty * info["collision"]
        assert r == pytest.approx(expect, abs=1e-12)
        phi = info["potential"]
    # the potential reads the path length, not the straight distance
    assert info["potential"] == pytest.approx(
        -(0.1 * info["d_robot_object"] + 0.5 * info["path_object_goal"])
    )


def test_sparse_reward_is_success_and_contact_penalty_only(hall_dlm):
    env = _hall_env(hall_dlm, reward="sparse", contact_penalty=0.05)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    seen = set()
    for _ in range(400):
        _, r, terminated, truncated, info = env.step(int(rng.integers(6)))
        if info["is_success"]:
            assert r == 1.0
        elif info["collision"]:
            assert r == -0.05
        else:
            assert r == 0.0
        seen.add(r)
        if terminated or truncated:
            env.reset()
    assert {0.0, -0.05} <= seen
    # a start on the goal succeeds at once and earns the success reward alone
    env.reset(options={"object_pose": (1.2, 4.5, 0.0), "robot_pose": (0.4, 4.5, 0.0)})
    _, r, terminated, *_ = env.step(0)
    assert terminated and r == 1.0


def test_geodesic_observation(hall_dlm):
    env = _hall_env(hall_dlm, observation="geodesic")
    assert env.observation_space.shape == (27,)
    a = {"object_pose": (2.0, 1.8, 0.0), "robot_pose": (2.0, 1.0, math.pi / 2)}
    obs, info = env.reset(seed=0, options=a)
    assert env.observation_space.contains(obs)
    assert obs[6] == pytest.approx(info["path_object_goal"], rel=1e-6)
    np.testing.assert_array_equal(obs[:9], obs[9:18])
    # the direction in the robot's frame: world direction rotated by -heading
    ux, uy = env.path_field.direction(2.0, 1.8)
    c, s = math.cos(math.pi / 2), math.sin(math.pi / 2)
    np.testing.assert_allclose(obs[7:9], [ux * c + uy * s, uy * c - ux * s], atol=1e-6)
    # turning the robot on the spot rotates the bearing by minus the turn
    b = {**a, "robot_pose": (2.0, 1.0, math.pi / 2 + 0.7)}
    obs_b = env.reset(seed=0, options=b)[0]
    ang_a = math.atan2(obs[8], obs[7])
    ang_b = math.atan2(obs_b[8], obs_b[7])
    assert math.remainder(ang_b - ang_a + 0.7, math.tau) == pytest.approx(0, abs=1e-5)
    assert obs_b[6] == pytest.approx(obs[6])
    # robot and object turned together about the goal: the paper's six floats are the same,
    # but one start is below the wall and the other above it
    r = math.hypot(2.0 - GOAL[0], 1.8 - GOAL[1])
    angle = math.atan2(0.0, r) - math.atan2(1.8 - GOAL[1], 2.0 - GOAL[0])
    rot = {k: _rotated(v, GOAL, angle) for k, v in a.items()}
    obs_r = env.reset(seed=0, options=rot)[0]
    np.testing.assert_allclose(obs[:6], obs_r[:6], atol=1e-5)
    assert obs[6] - obs_r[6] > 2.0  # the push below the wall is more than 2 m longer
    paper = _hall_env(hall_dlm)
    np.testing.assert_allclose(
        paper.reset(seed=0, options=a)[0], paper.reset(seed=0, options=rot)[0], atol=1e-5
    )
    obs, *_ = env.step(0)
    assert env.observation_space.contains(obs)


def _rotated(pose, centre, angle):
    c, s = math.cos(angle), math.sin(angle)
    dx, dy = pose[0] - centre[0], pose[1] - centre[1]
    return (centre[0] + c * dx - s * dy, centre[1] + s * dx + c * dy, pose[2] + angle)


def test_unknown_reward_is_refused(hall_dlm):
    from dlmkit.errors import ConfigError

    with pytest.raises(ConfigError, match="reward"):
        _hall_env(hall_dlm, reward="shaped")
    with pytest.raises(ConfigError, match="discount"):
        _hall_env(hall_dlm, shaping_discount=1.5)


def test_the_run_config_chooses_reward_observation_and_shaping_form():
    from dlmkit.errors import ConfigError
    from dlmkit.rl.config import env_kwargs
    from dlmkit.rl.settings import setting
    from dlmkit.rl.starts import PusherTask

    cfg = setting(
        "tuned",
        map=str(HALL),
        reward="geodesic",
        observation="geodesic",
        shaping="potential",
    )
    env = PusherTask(cfg).env_factory(cfg, 0)
    assert env.reward.kind == "geodesic" and env.reward.discount == cfg.gamma
    assert env.observation_space.shape == (27,)
    assert env_kwargs(cfg.replace(shaping="difference"))["shaping_discount"] is None
    for field, bad in (("reward", "dense"), ("observation", "image"), ("shaping", "ng")):
        with pytest.raises(ConfigError, match=field):
            cfg.replace(**{field: bad})


def test_the_path_field_example_in_the_env_docs_runs(monkeypatch):
    import re

    text = (ROOT / "docs" / "env.md").read_text()
    section = text.split("## The path-length field in your own env", 1)[1].split("\n## ", 1)[0]
    (block,) = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    monkeypatch.chdir(ROOT)
    namespace: dict = {"__name__": "docs"}
    exec(compile(block, "docs/env.md", "exec"), namespace)
    assert namespace["length"] > 7
