"""Many maps in one run (``dlmkit train --maps``) and the step limit from the start's path
length (``step_limit="path"``), on the real env and trainer with two tiny maps."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

pytest.importorskip("torch")
pytest.importorskip("pymunk")

from dlmkit.cache import DlmCache  # noqa: E402
from dlmkit.env_config import EnvConfig  # noqa: E402
from dlmkit.errors import ConfigError, MapError  # noqa: E402
from dlmkit.many_maps import ManyMaps, resolve_maps  # noqa: E402
from dlmkit.rl.settings import setting  # noqa: E402
from dlmkit.rl.trainer import train  # noqa: E402

A = """version: 1
name: {name}
resolution: 0.1
boundary: {{rect: [0, 0, {w}, 2.5]}}
obstacles: [{{circle: {{center: [{cx}, 1.0], radius: 0.3}}}}]
goal: [{gx}, 1.25]
robot: {{radius: 0.15}}
object: {{rect: {{size: [0.6, 0.4]}}}}
"""


def write_two_maps(folder, second: str = "b"):
    """Two tiny map files, ``a.yaml`` and ``SECOND.yaml``, in a new ``folder``; the folder."""
    folder.mkdir()
    (folder / "a.yaml").write_text(A.format(name="a", w=4, cx=1.6, gx=3.4))
    (folder / f"{second}.yaml").write_text(A.format(name="b", w=5, cx=2.5, gx=0.6))
    return folder


@pytest.fixture(scope="module")
def shared(tmp_path_factory):
    """Two tiny map files in a folder, and a DLM cache of their own (built once)."""
    root = tmp_path_factory.mktemp("many")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("DLMKIT_CACHE", str(root / "cache"))
        yield write_two_maps(root / "maps")


@pytest.fixture
def maps(shared, tmp_path):
    """The two maps in a folder of this test's own (a test may add a file)."""
    folder = tmp_path / "maps"
    folder.mkdir()
    for f in shared.iterdir():
        (folder / f.name).write_text(f.read_text())
    return folder


def config(folder, **changes):
    base = dict(
        maps=(str(folder),),
        curriculum="NC",
        episodes=8,
        hidden=(16, 16),
        batch_size=16,
        learning_starts=16,
        threads=1,
        progress=False,
        checkpoint_every=2,
        buffer_size=2000,
        max_steps=12,
        seed=3,
    )
    base.update(changes)
    return setting("tuned", **base)


def rows(out):
    with open(out / "log.csv", newline="") as fh:
        out = list(csv.DictReader(fh))
    for r in out:
        del r["wall_time"]
    return out


def assert_resume_is_exact(cfg, out, log, at: int) -> None:
    """A run of ``cfg`` into ``out`` stopped by Ctrl-C at episode ``at`` and resumed logs
    ``log``, the rows of the same run uninterrupted."""
    from dlmkit.rl.trainer import train

    def interrupt(row):
        if row["episode"] == at:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        train(cfg, out, callback=interrupt)
    train(None, out, resume=True)
    assert rows(out) == log


def test_a_many_maps_run_trains_and_logs_each_episodes_map(maps, tmp_path):
    out = tmp_path / "run"
    result = train(config(maps), out)
    log = rows(out)
    assert result.finished and result.updates > 0 and len(log) == 8
    assert {r["map"] for r in log} == {"a", "b"}  # both drawn in 8 episodes at this seed
    saved = json.loads((out / "config.json").read_text())
    assert saved["maps"] == [str(maps)] and saved["map"] is None
    # the difficulty logged is the start's on the map logged: a start of map b read on map a's
    # DLM would mostly fall off its valid cells or give another value
    assert all(math.isfinite(float(r["start_difficulty"])) for r in log)
    # its test draws from the same maps, and says which; a test on one map plays that one
    from dlmkit.rl.evaluation import evaluate

    report = evaluate(out, episodes=6, write=False)
    assert {e["map"] for e in report["episodes"]} == {"a", "b"}
    one = evaluate(out, episodes=2, write=False, map_changes={"map": str(maps / "b.yaml")})
    assert one["test_map"]["name"] == "b" and "map" not in one["episodes"][0]


def test_same_seed_same_maps_and_starts_and_another_seed_differs(maps, tmp_path):
    train(config(maps, episodes=6), tmp_path / "x")
    train(config(maps, episodes=6), tmp_path / "y")
    train(config(maps, episodes=3, seed=4), tmp_path / "z")
    keys = ("map", "start_difficulty", "return", "steps")
    pick = lambda run: [tuple(r[k] for k in keys) for r in rows(tmp_path / run)]  # noqa: E731
    assert pick("x") == pick("y")
    assert pick("x")[:3] != pick("z")


def test_resume_after_an_interrupt_equals_the_whole_run(maps, tmp_path):
    cfg = config(maps, episodes=9)
    train(cfg, tmp_path / "whole")

    def interrupt(row):
        if row["episode"] == 6:
            raise KeyboardInterrupt  # as Ctrl-C; the checkpoint of episode 6 is not written

    with pytest.raises(KeyboardInterrupt):
        train(cfg, tmp_path / "cut", callback=interrupt)
    assert len(rows(tmp_path / "cut")) == 6
    train(None, tmp_path / "cut", resume=True)
    assert rows(tmp_path / "cut") == rows(tmp_path / "whole")


def test_the_env_switches_map_scene_and_field_on_reset(maps):
    from dlmkit.envs import PusherEnv
    from dlmkit.maps import load_map

    refs = resolve_maps([str(maps)])
    cfg = EnvConfig(observation="geodesic", reward="geodesic")
    source = ManyMaps(refs, cfg, cache=DlmCache(False), ahead=0)
    a, b = source.map(0), source.map(1)
    env = PusherEnv(a, config=cfg, tasks=source, dlm=source.dlm_of(a))
    shape = env.observation_space.shape
    seen = set()
    for seed in range(6):
        obs, info = env.reset(seed=seed)
        m = env.map
        seen.add(m.name)
        assert info["map"] == m.name and env.task.map is m
        assert env.scene.map is m
        assert env._goal == tuple(float(v) for v in m.goal)
        # the path length read is this map's (to its own goal)
        x, y = info["object_pose"][:2]
        assert obs[6] == pytest.approx(source.field_of(m).length(x, y), abs=1e-5)
        assert obs.shape == shape and env.observation_space.contains(obs)
        env.step(0)
    assert seen == {"a", "b"}
    # a given map and pose: the env plays that map
    obs, info = env.reset(seed=0, options={"map": b, "object_pose": (2.5, 2.0, 0.0)})
    assert env.map is b and info["object_pose"][:2] == pytest.approx((2.5, 2.0), abs=1e-6)
    # a one-map env refuses another map, as before
    one = PusherEnv(load_map(maps / "a.yaml"), config=cfg)
    with pytest.raises(ConfigError, match="not this env's map"):
        one.reset(seed=0, options={"map": b})


@pytest.mark.parametrize(
    "spec, message",
    [
        ("{d}/*.yml", "matches no files"),
        ("{d}/empty", "holds no .yaml"),
        ("rooms:x@1", "count after ':'"),
        ("roms:3", "roms"),
        ("rooms@2", "needs a count"),
    ],
)
def test_bad_maps_give_one_line_exit_2_and_write_nothing(maps, tmp_path, capsys, spec, message):
    from dlmkit.cli import main

    (tmp_path / "empty").mkdir()
    out = tmp_path / "run"
    args = ["train", "--maps", str(maps), spec.format(d=tmp_path), "--out", str(out)]
    assert main([*args, "--episodes", "1", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err and "Traceback" not in err
    assert not out.exists()


def test_a_broken_file_among_many_is_named(maps, tmp_path, capsys):
    from dlmkit.cli import main

    (maps / "c.yaml").write_text("version: 1\nname: c\nresolution: 0.1\n")  # no boundary
    out = tmp_path / "run"
    assert main(["train", "--maps", str(maps), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "c.yaml" in err and not out.exists()
    with pytest.raises(MapError, match="c.yaml"):
        resolve_maps([str(maps / "a.yaml"), str(maps)])


def test_the_path_step_limit_is_the_formula_and_ends_the_episode(maps):
    from dlmkit.envs import PusherEnv
    from dlmkit.maps import load_map

    m = load_map(maps / "a.yaml")
    cfg = EnvConfig(step_limit="path", limit_speed=0.05, limit_floor=3, control_period=1.0)
    env = PusherEnv(m, config=cfg)
    start = (0.8, 2.0, 0.0)  # the obstacle at (1.6, 1.0) is not in the way to (3.4, 1.25)
    _, info = env.reset(seed=0, options={"object_pose": start})
    path = env.path_field.length(*start[:2])
    assert path == pytest.approx(math.hypot(3.4 - 0.8, 1.25 - 2.0), abs=0.15)  # straight
    want = max(3, math.ceil(path / (0.05 * 1.0)))
    assert info["step_limit"] == env.step_limit == want > cfg.max_steps // 20
    cut = steps = 0
    while not cut:  # backwards: no success, no stall rule
        _, _, done, cut, info = env.step(1)
        steps += 1
        assert not done
    assert steps == want
    # the floor: a start next to the goal
    _, info = env.reset(seed=0, options={"object_pose": (3.0, 1.25, 0.0)})
    assert info["step_limit"] == max(3, math.ceil(env.path_field.length(3.0, 1.25) / 0.05))
    # fixed (the paper's and the tuned setting's): max_steps whatever the start
    fixed = PusherEnv(m, config=EnvConfig(max_steps=7))
    _, info = fixed.reset(seed=0, options={"object_pose": start})
    assert info["step_limit"] == 7
    assert setting("paper").env.step_limit == setting("tuned").env.step_limit == "fixed"


def test_generated_family_maps_are_made_ahead_and_drawn(maps, tmp_path):
    refs = resolve_maps([str(maps / "a.yaml"), "rooms:1@5"])
    assert [r.name for r in refs] == [str(maps / "a.yaml"), "rooms-s5-0000"]
    cache = DlmCache(tmp_path / "cache")
    source = ManyMaps(refs, EnvConfig(robot_side="behind"), cache=cache, ahead=2)
    rng = np.random.default_rng(0)
    names = {source.draw((0.0, 0.5), rng).map.name for _ in range(6)}
    source.close()
    assert names == {"a", "rooms-s5-0000"}
    assert cache.info().disk_entries == 2


def test_the_curriculum_wrapper_and_a_pickled_copy_play_the_drawn_maps(maps):
    import pickle

    from dlmkit.curriculum import NoCurriculum
    from dlmkit.envs import PusherEnv
    from dlmkit.envs.curriculum import CurriculumWrapper

    cfg = EnvConfig()
    source = ManyMaps(resolve_maps([str(maps)]), cfg, cache=DlmCache(False))
    source.map(0), source.map(1)
    source = pickle.loads(pickle.dumps(source))  # as a subprocess worker gets it
    env = PusherEnv(source.map(0), config=cfg, tasks=source, dlm=source.dlm_of(source.map(0)))
    wrapped = CurriculumWrapper(env, env.unwrapped.tasks, NoCurriculum())
    seen = set()
    for seed in range(6):
        _, info = wrapped.reset(seed=seed)
        assert info["map"] == env.unwrapped.map.name == env.unwrapped.task.map.name
        seen.add(info["map"])
    assert seen == {"a", "b"}


def test_the_curriculum_wrapper_lets_a_curriculum_over_maps_choose_the_map_and_credits_it(maps):
    from dlmkit.curriculum import MapLearnability
    from dlmkit.envs import PusherEnv
    from dlmkit.envs.curriculum import CurriculumWrapper

    cfg = EnvConfig(max_steps=3)
    source = ManyMaps(resolve_maps([str(maps)]), cfg, cache=DlmCache(False))
    env = PusherEnv(source.map(0), config=cfg, tasks=source, dlm=source.dlm_of(source.map(0)))
    curriculum = MapLearnability(bins=2, fresh=1.0, seed=4)
    twin = MapLearnability(bins=2, fresh=1.0, seed=4)  # the same draws, played by hand
    wrapped = CurriculumWrapper(env, source, curriculum)
    for seed in range(8):
        _, info = wrapped.reset(seed=seed)
        m, band = twin.next_map(2), twin.band()
        assert info["map"] == "ab"[m] and tuple(info["curriculum_band"]) == band
        done = False
        while not done:
            _, _, terminated, truncated, info = wrapped.step(0)
            done = terminated or truncated
        twin.update(bool(terminated and info["is_success"]), band, map_index=m)
    assert {m for m, _ in curriculum.tasks} == {0, 1}  # both maps chosen, each credited
    assert curriculum.state_dict() == twin.state_dict()


def test_a_run_stopped_by_its_env_step_budget_mid_episode_goes_on_over_many_maps(maps, tmp_path):
    """The episode in progress at the budget is kept with its map, and a resume with a larger
    budget replays it on that map: the log equals a run made with the larger budget at once."""
    train(config(maps, episodes=None, env_steps=150), tmp_path / "whole")
    cut = tmp_path / "cut"
    first = train(config(maps, episodes=None, env_steps=70), cut)
    assert first.finished and first.env_steps == 70
    train(None, cut, resume=True, changes={"env_steps": 150})
    assert rows(cut) == rows(tmp_path / "whole")
