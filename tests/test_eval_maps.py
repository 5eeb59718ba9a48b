"""A trained policy tested on any map: the object's SPL of real episodes against a hand
computation, the field-following pusher as a reference, the one-line note when the map is not
one the run trained on (eval and render), a policy file that does not fit its env, and table4
over many-maps runs."""

from __future__ import annotations

import json
import math
import signal

import numpy as np
import pytest
import yaml

torch = pytest.importorskip("torch")
gymnasium = pytest.importorskip("gymnasium")
pytest.importorskip("pymunk")

from dlmkit.cli import main  # noqa: E402
from dlmkit.rl.evaluation import FieldPolicy, run_episodes  # noqa: E402
from dlmkit.rl.settings import setting  # noqa: E402
from dlmkit.rl.starts import ROOM, PusherTask  # noqa: E402
from dlmkit.rl.trainer import train  # noqa: E402

from .test_rl import TINY  # noqa: E402

SMALL = dict(hidden=(8,), batch_size=8, learning_starts=8, progress=False)


@pytest.fixture
def cli(capsys):
    """``dlmkit ARGS`` in this process: (exit code, stdout, stderr)."""
    before = signal.getsignal(signal.SIGTERM)

    def call(*args):
        try:
            rc = main([str(a) for a in args])
        finally:
            signal.signal(signal.SIGTERM, before)  # table4 sets its own
        out = capsys.readouterr()
        return rc, out.out, out.err

    return call


@pytest.fixture(scope="module")
def maps(tmp_path_factory):
    """The built-in room as a file under another name (the same floor plan), a room with
    another goal, and the tiny 3 m x 2 m map of the command tests."""
    d = tmp_path_factory.mktemp("maps")
    (d / "room-copy.yaml").write_text(yaml.safe_dump({**ROOM, "name": "room-copy"}))
    (d / "roomb.yaml").write_text(yaml.safe_dump({**ROOM, "name": "roomb", "goal": [3.0, 1.5]}))
    (d / "tiny.yaml").write_text(TINY)
    return d


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A one-episode run on the built-in room, 40 steps an episode."""
    out = tmp_path_factory.mktemp("run") / "room"
    cfg = setting("tuned", map="room", curriculum="NC", episodes=1, max_steps=40, **SMALL)
    train(cfg, out)
    return out


class Poses(gymnasium.Wrapper):
    """Keeps the object's centre after the reset and after every step, per episode."""

    def __init__(self, env):
        super().__init__(env)
        self.paths: list[list[tuple[float, float]]] = []

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.paths.append([tuple(info["object_pose"][:2])])
        return obs, info

    def step(self, action):
        obs, r, term, trunc, info = self.env.step(action)
        self.paths[-1].append(tuple(info["object_pose"][:2]))
        return obs, r, term, trunc, info


def _clear_of(start, goal, centre, gap: float) -> bool:
    """The segment start-goal passes further than ``gap`` from ``centre``."""
    a, b, c = (np.asarray(p, float) for p in (start, goal, centre))
    t = np.clip(np.dot(c - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    return float(np.linalg.norm(a + t * (b - a) - c)) > gap


def test_object_spl_of_real_episodes_matches_a_hand_computation():
    from scipy import stats

    # success within 0.1 m of the goal: a success pushes about as far as its path length
    cfg = setting("tuned", map="room", d_success=0.1, max_steps=10, **SMALL)
    task = PusherTask(cfg)
    env = Poses(task.env_factory(cfg, 0))
    res = run_episodes(FieldPolicy(env), env, task, 12, seed=12345, band=(0.0, 0.3))
    goal, (obstacle,) = ROOM["goal"], ROOM["obstacles"]
    centre, radius = obstacle["circle"]["center"], obstacle["circle"]["radius"]
    half_diagonal = math.hypot(0.3, 0.2)
    hand = []
    for rec, path in zip(res["episodes"], env.paths, strict=True):
        start = path[0]
        assert start == pytest.approx(rec["object_pose"][:2])
        # in the open room the object's shortest path is the straight line to the goal
        assert _clear_of(start, goal, centre, radius + half_diagonal)
        shortest = math.dist(start, goal)
        travelled = sum(math.dist(p, q) for p, q in zip(path, path[1:], strict=False))
        assert rec["start_path_length"] == pytest.approx(shortest, rel=0.02)
        assert rec["object_travel"] == pytest.approx(travelled, abs=1e-9)
        spl = rec["success"] * shortest / max(shortest, travelled)
        assert rec["spl"] == pytest.approx(spl, rel=0.02, abs=1e-12)
        hand.append(spl)
    # the test can fail: successes off the shortest path, and failures
    assert any(0 < s < 0.99 for s in hand) and any(s == 0 for s in hand)
    n, mean = len(hand), float(np.mean(hand))
    half = stats.t.ppf(0.975, n - 1) * np.std(hand, ddof=1) / math.sqrt(n)
    assert res["spl"] == pytest.approx(mean, rel=0.02)
    assert res["spl_ci"] == pytest.approx([max(0, mean - half), min(1, mean + half)], rel=0.05)


def test_the_field_pusher_beats_a_random_policy_on_the_room(cli, run):
    rc, out, err = cli("eval", run, "--episodes", 20, "--field")
    assert rc == 0, err
    assert "(field policy)" in out and "object SPL" in out
    field = json.loads((run / "field-eval.json").read_text())
    rc, _, err = cli("eval", run, "--episodes", 20, "--random")
    assert rc == 0, err
    random = json.loads((run / "random-eval.json").read_text())
    assert field["policy"] == "field" and field["total"] == random["total"] == 20
    assert field["success_rate"] >= random["success_rate"] + 0.3, (field, random)
    assert field["spl"] > random["spl"]
    for flags in (("--field", "--random"), ("--field", "--scripted")):
        rc, _, err = cli("eval", run, "--episodes", 1, *flags)
        assert rc == 2 and len(err.strip().splitlines()) == 1, err
        assert "choose one baseline" in err


def _notes(err: str) -> list[str]:
    return [line for line in err.splitlines() if "note:" in line]


def test_eval_and_render_say_in_one_line_when_the_map_is_not_a_training_map(cli, run, maps):
    rc, _, err = cli("eval", run, "--episodes", 1)  # its own map
    assert rc == 0 and _notes(err) == [], err
    own = json.loads((run / "eval.json").read_text())["test_map"]
    assert own["name"] == "room" and own["trained_on"] and own["training_maps"] == "room"
    # the same floor plan under another name and file is the map it trained on
    rc, _, err = cli("eval", run, "--episodes", 1, "--map", maps / "room-copy.yaml")
    assert rc == 0 and _notes(err) == [], err
    copy = json.loads((run / "eval-on-room-copy.json").read_text())["test_map"]
    assert copy["trained_on"] is True and copy["map"] == str(maps / "room-copy.yaml")
    rc, _, err = cli("eval", run, "--episodes", 1, "--map", maps / "tiny.yaml", "--json")
    assert rc == 0, err
    (note,) = _notes(err)
    assert "tiny" in note and "(trained on: room)" in note
    tiny = json.loads((run / "eval-on-tiny.json").read_text())["test_map"]
    assert tiny["name"] == "tiny" and tiny["trained_on"] is False
    for m, notes in ((maps / "tiny.yaml", 1), (maps / "room-copy.yaml", 0)):
        gif = maps / f"{m.stem}.gif"
        args = ("render", m, "--policy", run, "--max-steps", 2, "--size", 40, "-o", gif)
        rc, _, err = cli(*args)
        assert rc == 0 and gif.exists(), err
        assert len(_notes(err)) == notes, err


def test_a_policy_that_does_not_fit_its_env_is_one_line_and_writes_nothing(cli, run, tmp_path):
    state = torch.load(run / "policy.pt", weights_only=True)
    first = state["q"]["net.0.weight"]
    state["q"]["net.0.weight"] = torch.zeros(first.shape[0], first.shape[1] + 5)
    state["obs_dim"] = first.shape[1] + 5
    bad = tmp_path / "bad"
    bad.mkdir()
    torch.save(state, bad / "policy.pt")
    (bad / "config.json").write_text((run / "config.json").read_text())
    rc, _, err = cli("eval", bad, "--episodes", 1)
    assert rc == 2 and len(err.strip().splitlines()) == 1, err
    assert f"reads {first.shape[1] + 5} floats" in err and f"gives {first.shape[1]}" in err
    assert sorted(p.name for p in bad.iterdir()) == ["config.json", "policy.pt"]
    gif = tmp_path / "bad.gif"
    room = tmp_path / "room.yaml"
    room.write_text(yaml.safe_dump(ROOM))
    rc, _, err = cli("render", room, "--policy", bad / "policy.pt", "--max-steps", 2, "-o", gif)
    assert rc == 2 and len(err.strip().splitlines()) == 1, err
    assert "floats per observation" in err and not gif.exists()


def test_table4_sweeps_many_maps_runs_and_tests_them_on_the_first_map(cli, maps, tmp_path):
    room, roomb = maps / "room-copy.yaml", maps / "roomb.yaml"
    out = tmp_path / "t4"
    args = ["table4", "--presets", "NC", "--seeds", 0, 1, "--maps", room, roomb, "--jobs", 1]
    args += ["--episodes", 1, "--max-steps", 10, "--test-episodes", 2, "--no-progress"]
    args += ["--hidden", 8, "--batch-size", 8, "--learning-starts", 8, "--out", out]
    rc, table, err = cli(*args)
    assert rc == 0, err
    (row,) = json.loads((out / "table.json").read_text())
    assert row["preset"] == "NC" and row["seeds"] == [0, 1] and row["pooled"].endswith("/4")
    i = row["train_args"].index("--maps")
    assert row["train_args"][i : i + 3] == ["--maps", str(room), str(roomb)]
    assert row["eval_args"][-2:] == ["--map", str(room)]
    for seed in (0, 1):
        d = out / f"tuned-NC-s{seed}"
        assert json.loads((d / "config.json").read_text())["maps"] == [str(room), str(roomb)]
        test_map = json.loads((d / "eval-on-room-copy.json").read_text())["test_map"]
        assert test_map["trained_on"] is True
        assert test_map["training_maps"] == "room-copy, roomb"
        assert not (d / "eval.json").exists()
    assert "| NC | tuned |" in table
    rc, _, err = cli(*args, "--collect")  # tabulated again from the same files
    assert rc == 0, err
    assert json.loads((out / "table.json").read_text()) == [row]


def test_table4_tests_a_generated_first_map_from_a_file_it_writes(tmp_path):
    from dlmkit.cli import build_parser
    from dlmkit.commands.table4 import _TestMap
    from dlmkit.families import generate_map
    from dlmkit.maps import load_map
    from dlmkit.rl.on_map import same_floor

    args = build_parser().parse_args(["table4", "--maps", "rooms:2@1", "--out", str(tmp_path)])
    test = _TestMap(args, {}, tmp_path)
    assert test.train_changes == {"maps": ("rooms:2@1",)}
    assert test.changes == {"map": str(tmp_path / "rooms-s1-0000.yaml")} and test.tag == (
        "rooms-s1-0000"
    )
    test.write()
    wall = setting("tuned").env.wall_band
    assert same_floor(load_map(test.changes["map"]), generate_map("rooms", 1, 0, wall_band=wall))
