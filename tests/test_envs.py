"""The pymunk pusher env: Gymnasium conformance, determinism, vector envs, the physics of
pushing, rewards and episode ends, start poses, rendering, the CLI, and a long physics soak."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")
pytest.importorskip("pymunk")

import shapely  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402
from gymnasium.vector import AsyncVectorEnv, SyncVectorEnv  # noqa: E402
from shapely.geometry import Polygon  # noqa: E402

import dlmkit.envs  # noqa: E402,F401  (registers dlmkit/Pusher-v0)
from dlmkit.commands import render as render_command  # noqa: E402
from dlmkit.envs import PhysicsConfig, PusherEnv  # noqa: E402
from dlmkit.envs.physics import convex_pieces, friction_points, wall_pieces  # noqa: E402
from dlmkit.envs.render import Renderer, push_policy, record_episode, write_video  # noqa: E402
from dlmkit.errors import ConfigError, DlmkitError  # noqa: E402
from dlmkit.maps import Footprint, map_from_dict  # noqa: E402

from .conftest import WAREHOUSE  # noqa: E402

#: Non-rectangular boundary, a non-convex (L) obstacle, a rotated rectangle, a circle, and a
#: non-convex (T) object whose centre of mass is not its origin.
POLYGON_MAP = {
    "version": 1,
    "name": "polygons",
    "resolution": 0.05,
    "boundary": {"polygon": [[0, 0], [6, 0], [6, 2.5], [4, 4.5], [0, 4.5]]},
    "obstacles": [
        {"polygon": [[1.5, 1.0], [3.0, 1.0], [3.0, 1.4], [2.0, 1.4], [2.0, 2.6], [1.5, 2.6]]},
        {"rect": {"center": [4.3, 2.6], "size": [1.0, 0.4], "angle_deg": 35}},
        {"circle": {"center": [1.0, 3.6], "radius": 0.3}},
    ],
    "goal": [5.0, 1.0],
    "robot": {"radius": 0.15, "mass": 1.8},
    "object": {
        "polygon": [
            [-0.1, -0.3],
            [0.1, -0.3],
            [0.1, 0.1],
            [0.45, 0.1],
            [0.45, 0.3],
            [-0.45, 0.3],
            [-0.45, 0.1],
            [-0.1, 0.1],
        ],
        "mass": 0.3,
    },
}
FREE = {"object_start": "free"}  # no DLM needed: fast to build
BEHIND = {"object_pose": (2.5, 0.0, 0.0), "robot_pose": (1.6, 0.0, 0.0)}  # goal is at +x


def run_actions(env, actions, seed):
    obs, info = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        out.append(np.concatenate([obs, [reward, terminated, truncated, info["collision"]]]))
        if terminated or truncated:
            out.append(env.reset()[0])
    return np.concatenate(out)


# ----------------------------------------------------------------------------- Gymnasium API


def test_check_env_passes_and_spaces_match_the_paper():
    env = gymnasium.make("dlmkit/Pusher-v0", render_mode="rgb_array", **FREE)
    check_env(env.unwrapped)
    assert env.action_space.n == 6
    assert env.observation_space.shape == (18,) and env.observation_space.dtype == np.float32
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)
    # three stacked copies of the 6-float state at reset; cos^2 + sin^2 = 1
    np.testing.assert_array_equal(obs[:6], obs[6:12])
    assert obs[1] ** 2 + obs[2] ** 2 == pytest.approx(1, abs=1e-6)
    for key in (
        "is_success",
        "collision",
        "touching",
        "d_robot_object",
        "d_object_goal",
        "d_robot_goal",
        "robot_travel",
        "object_travel",
        "stalled",
    ):
        assert key in info
    assert info["d_robot_object"] == pytest.approx(obs[0], rel=1e-6)


def _rotated_about_goal(pose, goal, angle):
    c, s = math.cos(angle), math.sin(angle)
    dx, dy = pose[0] - goal[0], pose[1] - goal[1]
    return (goal[0] + c * dx - s * dy, goal[1] + s * dx + c * dy, pose[2] + angle)


def test_pose_observation_adds_heading_and_object_yaw():
    # the paper's state does not change when robot and object turn together about the goal
    # (walls stay put): two such starts look the same; the "pose" state tells them apart
    goal = (5.0, 0.0)
    a = {"object_pose": (3.0, 0.5, 0.3), "robot_pose": (2.0, 0.4, 0.2)}
    b = {k: _rotated_about_goal(v, goal, 0.4) for k, v in a.items()}
    paper = PusherEnv(WAREHOUSE, **FREE)
    np.testing.assert_allclose(
        paper.reset(seed=0, options=a)[0], paper.reset(seed=0, options=b)[0], atol=1e-5
    )
    env = PusherEnv(WAREHOUSE, observation="pose", **FREE)
    assert env.observation_space.shape == (30,)
    obs_a, info = env.reset(seed=0, options=a)
    obs_b = env.reset(seed=0, options=b)[0]
    np.testing.assert_allclose(obs_a[:6], obs_b[:6], atol=1e-5)
    assert np.abs(obs_a[6:10] - obs_b[6:10]).max() > 0.1
    np.testing.assert_allclose(obs_a[:6], paper.reset(seed=0, options=a)[0][:6], atol=1e-6)
    ryaw, oyaw = info["robot_pose"][2], info["object_pose"][2]
    # the pallet is centrally symmetric: its yaw enters doubled (yaw and yaw + pi look alike)
    expected = [math.cos(ryaw), math.sin(ryaw), math.cos(2 * oyaw), math.sin(2 * oyaw)]
    np.testing.assert_allclose(obs_a[6:10], expected, atol=1e-6)
    np.testing.assert_array_equal(obs_a[:10], obs_a[10:20])
    flipped = env.reset(seed=0, options={**a, "object_pose": (3.0, 0.5, 0.3 + math.pi)})[0]
    np.testing.assert_allclose(flipped, obs_a, atol=1e-5)
    obs, *_ = env.step(0)
    assert env.observation_space.contains(obs)
    np.testing.assert_array_equal(obs[10:20], obs_a[:10])
    # a T-shaped object has no symmetry: its yaw enters as it is
    t = PusherEnv(map_from_dict(POLYGON_MAP), observation="pose", **FREE)
    obs, info = t.reset(seed=1)
    oyaw = info["object_pose"][2]
    np.testing.assert_allclose(obs[8:10], [math.cos(oyaw), math.sin(oyaw)], atol=1e-6)
    with pytest.raises(ConfigError, match="observation"):
        PusherEnv(WAREHOUSE, observation="image", **FREE)


def test_default_start_uses_the_dlm_sampler():
    pytest.importorskip("dlmkit.sampler")
    env = gymnasium.make("dlmkit/Pusher-v0", map=str(WAREHOUSE))
    check_env(env.unwrapped)
    base = env.unwrapped
    sampler = base.tasks.sampler
    poses = np.array([env.reset(seed=k)[1]["object_pose"] for k in range(20)])
    dlm = sampler.dlm
    rows, cols = dlm.grid.cells_of(poses[:, :2])
    assert dlm.valid[rows, cols].all()  # every start lies in a valid DLM cell


def test_default_reset_places_like_the_trainer():
    # one placement: the env's own reset and the trainer's starts are the same draws
    from dlmkit.rl.settings import setting
    from dlmkit.rl.starts import PusherTask

    for side in ("any", "behind"):
        cfg = setting("paper", robot_side=side, robot_distance=(0.3, 0.8), wall_band=0.3)
        task = PusherTask(cfg)
        env = task.env_factory(cfg, 0)
        assert env.config.robot_side == side and env.config.wall_band == 0.3
        for k in range(5):
            _, info = env.reset(seed=k)
            want = task.draw((0.0, 1.0), "total", "value", np.random.default_rng(k))
            assert info["object_pose"] == pytest.approx(want["object_pose"])
            assert info["robot_pose"] == pytest.approx(want["robot_pose"])
            assert info["robot_start"] == side
    # a bare env gets the paper's settings' wall band, so its starts match dlmkit eval's
    assert PusherEnv().config.wall_band == setting("paper").wall_band


def test_the_env_the_wrapper_and_the_trainer_draw_the_same_starts(tmp_path):
    # one start placement: for one stream of random numbers, the trainer's starts, the env's
    # own reset in the band and the curriculum wrapper's are the same tasks
    pytest.importorskip("torch")
    from dlmkit.curriculum import FixedBand
    from dlmkit.envs.curriculum import CurriculumWrapper
    from dlmkit.rl.settings import setting
    from dlmkit.rl.starts import PusherTask
    from dlmkit.rl.trainer import train

    band = (0.2, 0.7)
    cfg = setting("tuned", map="room", curriculum="band:0.2:0.7", episodes=3, seed=5)
    cfg = cfg.replace(max_steps=3, hidden=(8,), learning_starts=10**6, progress=False)
    task = PusherTask(cfg)
    seen = []

    class Recording(gymnasium.Wrapper):
        def reset(self, *, seed=None, options=None):
            seen.append((options["object_pose"], options["robot_pose"]))
            return self.env.reset(seed=seed, options=options)

    train(cfg, tmp_path / "run", env_factory=lambda c, i: Recording(task.env_factory(c, i)))
    assert len(seen) == 3

    def stream():  # the trainer's stream of starts
        return np.random.default_rng([cfg.seed, 2])

    env = task.env_factory(cfg, 0)
    env.np_random = stream()
    by_env = []
    for _ in range(3):
        env.reset(options={"band": band})
        by_env.append((env.task.object_pose, env.task.robot_pose))
    wrapper = CurriculumWrapper(task.env_factory(cfg, 0), env.tasks, FixedBand(band))
    wrapper.rng = stream()
    by_wrapper = []
    for _ in range(3):
        wrapper.reset()
        t = wrapper.unwrapped.task
        by_wrapper.append((t.object_pose, t.robot_pose))
    assert seen == by_env == by_wrapper
    assert env.task.robot_start == "behind" and wrapper.unwrapped.task.robot_start == "given"


def test_where_nothing_fits_behind_the_robot_goes_to_any_side():
    from dlmkit.dlm import build_dlm
    from dlmkit.errors import SamplingError
    from dlmkit.sampler import StartSampler
    from dlmkit.task import OneMap

    # a corridor 0.8 m wide: the starts farthest from the goal have their back at the end wall
    m = map_from_dict(
        {
            "resolution": 0.05,
            "boundary": {"rect": [0, 0, 4, 0.8]},
            "goal": [0.4, 0.4],
            "robot": {"radius": 0.1},
            "object": {"rect": {"size": [0.4, 0.2]}},
        }
    )
    sampler = StartSampler(build_dlm(m), m, layer="euclidean")
    with pytest.raises(SamplingError, match="no robot pose fits"):
        sampler.sample_pair(0.95, 1.0, side="behind", rng=np.random.default_rng(0))
    source = OneMap(m, sampler, robot_side="behind")
    far = source.draw((0.95, 1.0), np.random.default_rng(0))
    assert far.robot_start == "any" and far.robot_pose is not None
    assert source.draw((0.0, 0.3), np.random.default_rng(0)).robot_start == "behind"
    env = PusherEnv(m, tasks=source, dlm=sampler.dlm)
    _, info = env.reset(seed=0, options={"object_pose": far.object_pose})
    assert info["robot_start"] == "any"


def test_envs_share_maps_and_dlms_through_an_explicit_cache(tmp_path):
    import yaml

    from dlmkit.envs.cache import EnvCache

    room = {
        "version": 1,
        "resolution": 0.1,
        "boundary": {"rect": [0, 0, 3, 2]},
        "goal": [2.5, 1.0],
        "robot": {"radius": 0.1},
        "object": {"rect": {"size": [0.4, 0.2]}},
    }
    path = tmp_path / "room.yaml"
    path.write_text(yaml.safe_dump(room))
    cache = EnvCache(size=2)
    a, b = PusherEnv(path, cache=cache), PusherEnv(str(path), cache=cache)
    assert a.map is b.map and a.dlm is b.dlm  # one file: one map, one DLM
    assert PusherEnv(path, cache=EnvCache(), **FREE).map is not a.map  # another cache
    # each entry holds its map, so a DLM is never handed to another map that came later
    for k in range(4):
        m = map_from_dict({**room, "goal": [2.5, 0.5 + 0.3 * k]})
        assert cache.dlm(m, 0.05).map is m and cache.dlm(m, 0.05) is cache.dlm(m, 0.05)
        del m


def test_same_seed_and_actions_give_identical_trajectories():
    actions = np.random.default_rng(7).integers(0, 6, 400)
    a = run_actions(PusherEnv(max_steps=150, **FREE), actions, seed=3)
    b = run_actions(PusherEnv(max_steps=150, **FREE), actions, seed=3)
    c = run_actions(PusherEnv(max_steps=150, **FREE), actions, seed=4)
    np.testing.assert_array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)


def test_sync_and_async_vector_envs_agree():
    def make():
        return PusherEnv(max_steps=15, **FREE)  # short episodes: autoreset happens

    actions = np.random.default_rng(0).integers(0, 6, (40, 2))
    results = []
    for vec_cls in (SyncVectorEnv, AsyncVectorEnv):
        envs = vec_cls([make, make])
        try:
            obs, _ = envs.reset(seed=[1, 2])
            trace, ends = [obs], 0
            for a in actions:
                obs, reward, terminated, truncated, info = envs.step(a)
                assert obs.shape == (2, 18) and obs.dtype == np.float32
                trace += [obs, reward[None]]
                ends += int(truncated.sum() + terminated.sum())
            assert ends >= 4  # both envs ended episodes and were autoreset
            results.append(np.concatenate([t.reshape(-1) for t in trace]))
        finally:
            envs.close()
    np.testing.assert_array_equal(results[0], results[1])


# ----------------------------------------------------------------------------- physics


def test_scripted_push_moves_the_object_toward_the_goal():
    env = PusherEnv(**FREE)
    _, info0 = env.reset(seed=0, options=BEHIND)
    total, touched = 0.0, False
    for _ in range(40):  # 4 s forward at 0.3 m/s
        _, reward, terminated, truncated, info = env.step(0)
        total += reward
        touched |= info["touching"]
    x, y, yaw = info["object_pose"]
    assert info0["robot_start"] == "given"
    assert touched and not info["collision"]
    assert x - 2.5 > 0.9  # pushed about as far as the robot drove past first contact
    assert abs(y) < 0.05 and abs(yaw) < 0.05  # a centred push goes straight
    assert info0["d_object_goal"] - info["d_object_goal"] > 0.9
    assert total > 0  # the shaping rewards progress
    # Coulomb floor friction: the object stops once the robot backs off.
    for _ in range(10):
        _, _, _, _, info = env.step(1)
    assert abs(info["object_pose"][0] - x) < 0.03
    assert info["object_travel"] == pytest.approx(x - 2.5 + 0.0, abs=0.05)
    assert info["robot_travel"] == pytest.approx(0.3 * 5.0, rel=0.05)  # less spin-up time


def test_a_disc_object_is_pushed_and_stops():
    m = map_from_dict(
        {
            "resolution": 0.05,
            "boundary": {"rect": [0, 0, 4, 2]},
            "goal": [3.5, 1],
            "object": {"circle": {"radius": 0.2}, "mass": 0.2},
        }
    )
    env = PusherEnv(m, **FREE)
    check_env(env, skip_render_check=True)
    env.reset(seed=0, options={"object_pose": (1.5, 1.0, 0.0), "robot_pose": (1.0, 1.0, 0.0)})
    for _ in range(20):
        _, _, _, _, info = env.step(0)
    x = info["object_pose"][0]
    assert 1.5 + 0.4 < x < 1.5 + 0.6 and abs(info["object_pose"][1] - 1.0) < 0.02
    for _ in range(5):
        _, _, _, _, info = env.step(1)
    assert abs(info["object_pose"][0] - x) < 0.03


def test_an_off_centre_push_turns_the_object():
    env = PusherEnv(**FREE)
    env.reset(seed=0, options={"object_pose": (2.5, 0.0, 0.0), "robot_pose": (1.6, 0.3, 0.0)})
    for _ in range(30):
        _, _, _, _, info = env.step(0)
    assert info["object_pose"][2] < -0.3  # pushed above its centre, it turns clockwise


def test_the_scripted_pusher_reaches_the_goal():
    env = PusherEnv(**FREE)
    policy = push_policy(env)
    obs, _ = env.reset(
        seed=0, options={"object_pose": (2.2, -1.0, 0.4), "robot_pose": (1.4, -2.0, 0.0)}
    )
    for _ in range(1000):
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        if terminated or truncated:
            break
    assert terminated and info["is_success"] and reward == 1.0
    assert info["d_object_goal"] <= env.config.d_success


def test_robot_cannot_drive_through_a_wall():
    env = PusherEnv(**FREE)
    env.reset(seed=0, options={"object_pose": (3.0, 2.0, 0.0), "robot_pose": (0.0, -2.0, math.pi)})
    for _ in range(40):
        _, reward, _, _, info = env.step(0)
    assert info["collision"] and reward == pytest.approx(-0.01)
    assert info["robot_pose"][0] - 0.15 > -0.5 - 0.005  # at most 5 mm into the wall at x = -0.5


def test_friction_points_and_convex_pieces():
    p, w = friction_points(Footprint.rect((1.2, 0.8)))
    assert sorted(map(tuple, np.round(p, 6).tolist())) == [
        (-0.3, -0.2),
        (-0.3, 0.2),
        (0.3, -0.2),
        (0.3, 0.2),
    ]
    t = map_from_dict(POLYGON_MAP).object
    pieces = convex_pieces(t.parts)
    assert len(pieces) == 2
    assert sum(Polygon(q).area for q in pieces) == pytest.approx(Polygon(t.vertices).area)
    boundary = map_from_dict(POLYGON_MAP).boundary
    room = Polygon(boundary)
    walls = shapely.union_all([Polygon(q) for q in wall_pieces(boundary)])
    assert walls.intersection(room).area == pytest.approx(0, abs=1e-9)
    assert walls.union(room).contains(room.buffer(0.5))  # solid walls all round


# ----------------------------------------------------------------------------- rewards, ends


def test_success_terminates_with_the_success_reward():
    env = PusherEnv(d_success=0.5, **FREE)
    env.reset(seed=0, options={"object_pose": (3.9, 0.0, 0.0), "robot_pose": (3.0, 0.0, 0.0)})
    for _ in range(100):
        _, reward, terminated, truncated, info = env.step(0)
        if terminated:
            break
    assert terminated and not truncated and info["is_success"] and reward == 1.0
    assert info["d_object_goal"] <= 0.5


def test_contact_penalty_replaces_or_adds_to_the_shaping():
    start = {"object_pose": (3.0, 2.5, 0.0), "robot_pose": (-0.2, 0.0, math.pi)}
    for mode in ("replace", "add"):
        env = PusherEnv(contact_mode=mode, contact_penalty=0.05, **FREE)
        _, last = env.reset(seed=0, options=start)
        collisions = 0
        for _ in range(8):  # drives away from the object into the wall at x = -0.5
            _, reward, _, _, info = env.step(0)
            shaping = 0.1 * (last["d_robot_object"] - info["d_robot_object"]) + 0.5 * (
                last["d_object_goal"] - info["d_object_goal"]
            )
            if not info["collision"]:
                assert reward == pytest.approx(shaping) and shaping < 0
            elif mode == "replace":
                assert reward == pytest.approx(-0.05)
            else:
                assert reward == pytest.approx(shaping - 0.05)
            collisions += info["collision"]
            last = info
        assert 0 < collisions < 8


def test_object_contacts_count_as_collisions_unless_told_otherwise():
    start = {"object_pose": (0.2, 2.0, 0.0), "robot_pose": (1.05, 2.0, math.pi)}
    for bodies, expected in (("both", True), ("robot", False)):
        env = PusherEnv(contact_bodies=bodies, **FREE)
        env.reset(seed=0, options=start)
        infos = [env.step(0)[4] for _ in range(12)]  # push the object into the wall at x = -0.5
        assert any(i["object_collision"] for i in infos)
        assert not any(i["robot_collision"] for i in infos)
        assert any(i["collision"] for i in infos) is expected


def test_truncation_after_max_steps_and_when_stalled():
    env = PusherEnv(max_steps=25, **FREE)
    env.reset(seed=0, options=BEHIND)
    ends = [env.step(1)[2:4] for _ in range(25)]
    assert ends[-1] == (False, True) and not any(any(e) for e in ends[:-1])
    env = PusherEnv(stall_steps=10, **FREE)
    env.reset(seed=0, options=BEHIND)
    for _ in range(30):
        _, _, terminated, truncated, info = env.step(1)  # backing away: the object never moves
        if truncated:
            break
    assert info["steps"] == 10 and info["stalled"] and not terminated


def test_reset_options_are_checked():
    env = PusherEnv(**FREE)
    with pytest.raises(ConfigError, match="object_pose"):
        env.reset(options={"object_pose": (0.7, -0.05, 0.0)})  # inside the circle obstacle
    with pytest.raises(ConfigError, match="overlaps the object"):
        env.reset(options={"object_pose": (2.5, 0.0, 0.0), "robot_pose": (2.9, 0.0, 0.0)})
    with pytest.raises(ConfigError, match="unknown"):
        env.reset(options={"pose": (1, 2, 3)})
    with pytest.raises(ConfigError, match="robot_side"):
        PusherEnv(robot_side="anywhere")
    with pytest.raises(TypeError, match="robot_start"):
        PusherEnv(robot_start="near")  # the old placement is gone


def test_actions_outside_the_space_are_refused():
    env = PusherEnv(**FREE)
    env.reset(seed=0)
    for bad in (-1, 6, 1.5, "F", None):
        with pytest.raises(ConfigError, match="Discrete"):
            env.step(bad)
    for good in (5, np.int64(2), np.array(3)):
        env.step(good)


@pytest.mark.parametrize("side", ["any", "behind"])
def test_robot_placements(side):
    from dlmkit.collision import CollisionChecker
    from dlmkit.sampler import outline_distance

    env = PusherEnv(robot_side=side, robot_distance=(0.3, 0.8), **FREE)
    m = env.map
    gx, gy = m.goal
    used = []
    for k in range(30):
        _, info = env.reset(seed=k)
        used.append(info["robot_start"])
        rx, ry, ryaw = info["robot_pose"]
        obj = info["object_pose"]
        ox, oy, _ = obj
        assert not CollisionChecker.overlap(m.robot, (rx, ry, ryaw), m.object, obj)
        assert env.tasks.checkers[1].is_free(rx, ry)
        outline = float(outline_distance(np.array([[rx, ry]]), m.object, obj)[0])
        assert 0.3 - 1e-9 <= outline <= 0.8 + 1e-9
        facing = math.atan2(oy - ry, ox - rx)
        assert abs(math.remainder(ryaw - facing, math.tau)) < 1e-9
        if info["robot_start"] == "behind":
            assert math.hypot(rx - gx, ry - gy) > math.hypot(ox - gx, oy - gy)
    assert used.count(side) >= 25  # the fallback to any side is rare


# ----------------------------------------------------------------------------- rendering, CLI


def test_rgb_array_rendering_and_video_files(tmp_path):
    env = gymnasium.make("dlmkit/Pusher-v0", render_mode="rgb_array", render_size=120, **FREE)
    frames, info = record_episode(env, push_policy(env), seed=1, every=5, max_steps=20)
    assert len(frames) == 5 and info["length"] == 20
    assert frames[0].dtype == np.uint8 and frames[0].shape == (120, 96, 3)
    assert not np.array_equal(frames[0], frames[-1])  # the robot moved
    gif = write_video(frames, tmp_path / "a.gif", fps=5)
    mp4 = write_video(frames, tmp_path / "a.mp4", fps=5)
    assert gif.stat().st_size > 0 and mp4.stat().st_size > 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.gif", "a.mp4"]  # no temp files
    with pytest.raises(ConfigError, match=".gif or .mp4"):
        write_video(frames, tmp_path / "a.png")


def test_rendering_with_a_difficulty_background():
    m = map_from_dict(POLYGON_MAP)
    difficulty = np.linspace(0, 1, 20 * 30).reshape(20, 30)
    difficulty[0, 0] = np.nan
    plain = Renderer(m, size=90).frame((3, 0.5, 0), (3, 3, 0))
    img = Renderer(m, size=90, background=difficulty).frame((3, 0.5, 0), (3, 3, 0))
    assert img.shape == plain.shape and not np.array_equal(img, plain)


def main(argv):
    """``dlmkit`` with the render command only, under the contract of ``dlmkit.cli.main``
    (errors: one line on stderr, exit 2), so that these tests do not depend on the other
    commands."""
    import argparse
    import sys

    parser = argparse.ArgumentParser(prog="dlmkit")
    sub = parser.add_subparsers(dest="command", required=True)
    render_command.add_parser(sub)
    args = parser.parse_args(argv)
    try:
        return render_command.run(args)
    except DlmkitError as e:
        print(f"dlmkit {args.command}: error: {e}", file=sys.stderr)
        return 2


def test_cli_render_writes_a_gif(tmp_path, capsys):
    out = tmp_path / "push.gif"
    rc = main(
        [
            "render",
            str(WAREHOUSE),
            "--policy",
            "push",
            "--max-steps",
            "30",
            "--every",
            "10",
            "--size",
            "80",
            "--seed",
            "2",
            "-o",
            str(out),
        ]
    )
    assert rc == 0 and out.stat().st_size > 0
    assert "episode 1:" in capsys.readouterr().err


def test_cli_render_unreadable_checkpoint_is_one_line(tmp_path, capsys):
    bad = tmp_path / "policy.pt"
    bad.write_bytes(b"not a checkpoint")
    rc = main(["render", str(WAREHOUSE), "--policy", str(bad), "-o", str(tmp_path / "a.gif")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1  # torch missing, or the file unreadable
    assert not (tmp_path / "a.gif").exists()


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--policy", "missing.pt"], "not found"),
        (["--policy", "greedy"], "random, push"),
        (["-o", "episode.png"], ".gif or .mp4"),
    ],
)
def test_cli_render_errors_are_one_line(tmp_path, capsys, argv, message):
    rc = main(["render", str(WAREHOUSE), *argv])
    err = capsys.readouterr().err
    assert rc == 2 and message in err and err.count("\n") == 1


# ----------------------------------------------------------------------------- soak

#: Total random steps per map (the issue asks for 200 000); lower it with DLMKIT_SOAK_STEPS.
SOAK_STEPS = int(os.environ.get("DLMKIT_SOAK_STEPS", "200000"))


def _soak(m, steps: int, seeds=(0, 1, 2, 3), episode: int = 500):
    """Random actions, each held for 1-30 steps, straight into the physics; fresh random start
    poses every ``episode`` steps. Returns robot (N, 2) and object (N, 3) poses, env."""
    robots, objects = [], []
    for seed in seeds:
        env = PusherEnv(m, object_start="free")
        env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        scene, commands = env.scene, env._commands
        rob, obj = scene.robot, scene.object
        n = steps // len(seeds)
        r, o = np.empty((n, 2)), np.empty((n, 3))
        hold = a = 0
        for i in range(n):
            if i and i % episode == 0:
                env.reset()
                rob, obj = scene.robot, scene.object  # each episode has bodies of its own
            if hold == 0:
                a, hold = int(rng.integers(6)), int(rng.integers(1, 30))
            hold -= 1
            scene.drive(*commands[a])
            r[i] = rob.position
            o[i, 0], o[i, 1] = obj.position
            o[i, 2] = obj.angle
        robots.append(r)
        objects.append(o)
    return np.concatenate(robots), np.concatenate(objects)


def _static_vertices(m) -> np.ndarray:
    pts = [m.boundary] + [o.vertices for o in m.obstacles if not o.is_circle]
    return np.vstack(pts)


def _object_penetration(m, objects):
    """How deep the object at each pose (N, 3) sinks into walls and obstacles (m, 0 if not).

    The larger of the object's corners' depth outside the free space and the map's corners'
    (and circles') depth inside the object: for the vertex-edge contacts of polygons this is the
    contact's penetration depth, which an area or a buffer test would under- or overstate.
    """
    n = len(objects)
    depth = np.zeros(n)
    free = Polygon(m.boundary).difference(m.obstacle_union())
    shapely.prepare(free)
    fp = m.object
    c, s = np.cos(objects[:, 2]), np.sin(objects[:, 2])
    if not fp.is_disc:
        v = fp.vertices
        xs = objects[:, :1] + c[:, None] * v[:, 0] - s[:, None] * v[:, 1]
        ys = objects[:, 1:2] + s[:, None] * v[:, 0] + c[:, None] * v[:, 1]
        out = ~shapely.contains_xy(free, xs, ys)
        rows = np.nonzero(out)[0]
        d = shapely.distance(shapely.points(xs[out], ys[out]), free)
        np.maximum.at(depth, rows, d)
    # Corners of the map (and circle obstacles) pressing into the object.
    centres = [(p, 0.0) for p in _static_vertices(m)] + [
        (np.asarray(o.center), o.radius) for o in m.obstacles if o.is_circle
    ]
    for (px, py), radius in centres:
        near = np.hypot(objects[:, 0] - px, objects[:, 1] - py) < fp.radius + radius
        if near.any():
            sub = objects[near]
            rob = np.tile([[px, py]], (len(sub), 1))
            d = radius - _object_outline_distance(m, rob, sub)
            depth[near] = np.maximum(depth[near], d)
    # Only a circle contributes where its centre is outside: corners outside give d < 0.
    return np.maximum(depth, 0.0)


def _object_outline_distance(m, robots, objects):
    """Signed distance of each robot centre to the object's outline at its pose (< 0 inside)."""
    dx, dy = robots[:, 0] - objects[:, 0], robots[:, 1] - objects[:, 1]
    c, s = np.cos(objects[:, 2]), np.sin(objects[:, 2])
    lx, ly = c * dx + s * dy, -s * dx + c * dy  # robot centre in the object's frame
    if m.object.is_disc:
        return np.hypot(lx, ly) - m.object.radius
    shape = Polygon(m.object.vertices)
    d = shapely.distance(shapely.points(lx, ly), shape.exterior)
    return np.where(shapely.contains_xy(shape, lx, ly), -d, d)


@pytest.mark.parametrize("spec", [WAREHOUSE, POLYGON_MAP], ids=["warehouse", "polygons"])
def test_physics_soak(spec):
    from dlmkit.maps import load_map

    m = load_map(spec) if not isinstance(spec, dict) else map_from_dict(spec)
    robots, objects = _soak(m, SOAK_STEPS)
    with np.errstate(all="ignore"):  # GEOS trips harmless floating-point flags
        _check_soak(m, robots, objects)


def _check_soak(m, robots, objects):
    room = Polygon(m.boundary)
    free = room.difference(m.obstacle_union())
    # No body centre ever leaves the room.
    assert shapely.contains_xy(room, robots[:, 0], robots[:, 1]).all()
    assert shapely.contains_xy(room, objects[:, 0], objects[:, 1]).all()
    # The robot sinks less than 1 cm into walls and obstacles.
    inside = shapely.contains_xy(free, robots[:, 0], robots[:, 1])
    clearance = shapely.distance(shapely.points(robots), free.boundary)
    assert inside.all() and (m.robot.radius - clearance).max() < 0.01
    # So does the object.
    assert _object_penetration(m, objects).max() < 0.01
    # The robot never ends up inside the object: its centre stays out, its disc overlaps the
    # object by less than 1 cm (measured: at most 0.7 cm, the pallet pinned against a wall).
    outline = _object_outline_distance(m, robots, objects)
    assert (outline > 0).all() and (m.robot.radius - outline).max() < 0.01


def _divide_by_zero_flag():
    """(clear, raised) for the floating-point divide-by-zero flag of this thread (glibc)."""
    import ctypes
    import ctypes.util

    name = ctypes.util.find_library("m")
    if name is None or not os.uname().sysname == "Linux":
        pytest.skip("needs glibc's fenv functions")
    libm, flag = ctypes.CDLL(name), {"x86_64": 0x04, "aarch64": 0x02}.get(os.uname().machine)
    if flag is None:
        pytest.skip("FE_DIVBYZERO of this machine not known here")
    return (lambda: libm.feclearexcept(flag)), (lambda: bool(libm.fetestexcept(flag)))


def test_the_last_episodes_space_is_emptied_when_the_next_episode_starts():
    """pymunk's collision handlers keep a space in a reference cycle, and Chipmunk raises the
    divide-by-zero flag as it separates the space's contacts. Emptied at the next reset, an old
    space does that there and then; left to the garbage collector, it did so at a time of the
    collector's choosing, inside whatever numpy call was running (in the many-maps run, the
    map maker's thread), and numpy warned of a division by zero that was not its own."""
    import gc

    clear, raised = _divide_by_zero_flag()
    env = PusherEnv(WAREHOUSE, **FREE)
    gc.collect()
    gc.disable()
    try:
        olds = []
        for seed in range(8):
            env.reset(seed=seed)
            olds.append(env.scene.space)
            for a in (1, 1, 1, 0, 0):  # drive into the object: contacts to separate
                env.step(a)
        env.reset(seed=99)
        assert all(not (s.shapes or s.bodies or s.constraints) for s in olds)
        del olds
        clear()
        found = gc.collect()
        assert found > 0 and not raised()  # the spaces freed now had nothing left to separate
    finally:
        gc.enable()


def test_the_last_space_is_emptied_when_the_env_is_dropped():
    """The env holds no reference cycle of its own: dropped, it is freed at once, and so is
    its last space's content, not at the garbage collector's time."""
    import gc

    gc.collect()
    gc.disable()
    try:
        for start in ("free", "dlm"):
            env = PusherEnv(WAREHOUSE, object_start=start)
            env.reset(seed=0)
            for a in (1, 1, 1, 0, 0):
                env.step(a)
            last = env.scene.space
            assert last.shapes and last.bodies
            del env
            assert not (last.shapes or last.bodies or last.constraints), start
    finally:
        gc.enable()


def test_physics_config_is_checked():
    with pytest.raises(ConfigError, match="substeps"):
        PhysicsConfig(substeps=0)
    with pytest.raises(ConfigError, match="friction_points"):
        PhysicsConfig(friction_points=3)
    # substeps count per 0.1 s: a longer control period keeps the physics step
    env = PusherEnv(physics=PhysicsConfig(substeps=5), control_period=0.2, **FREE)
    assert env.scene.dt == pytest.approx(0.02) and env.scene.substeps == 10
    assert PusherEnv(control_period=0.5, **FREE).scene.dt == pytest.approx(0.01)
