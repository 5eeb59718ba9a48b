"""Regression tests of the seams between the trainer, the curricula and the config: budgets
that --episodes sets and extends, values refused where they are defined, and nothing written
by a run that cannot start."""

from __future__ import annotations

import math
import re
import signal

import pytest

from dlmkit.curriculum import FixedBand, preset
from dlmkit.errors import ConfigError
from dlmkit.rl.schedule import episode_budget, make_curriculum
from dlmkit.rl.settings import setting

from .conftest import run_cli as dlmkit


@pytest.mark.parametrize(
    "name", ["NC", "UU1", "CCD2", "PP1", "PP2Q", "GS", "PP1A", "LRN", "REV", "band:0:0.5"]
)
def test_episodes_sets_every_curriculums_budget(name):
    cfg = setting("tuned", curriculum=name, episodes=2000)
    c = make_curriculum(cfg)
    assert c.episodes == episode_budget(cfg, c) == 2000
    for _ in range(1000):
        c.band()
        c.update(True)
    if name not in ("PP1", "PP2Q", "GS", "PP1A", "REV"):  # those may finish by their own rule
        assert not c.done
    default = make_curriculum(setting("tuned", curriculum=name))
    assert default.episodes == (2000 if name == "PP2Q" else 1000)


def test_a_manual_schedule_longer_than_its_stages_keeps_the_last_band():
    c = preset("UU1", episodes=1200)
    for _ in range(1100):
        c.update(True)
    assert c.band() == (0.5, 1.0) and not c.done
    assert math.isclose(c.exploration(), 0.1)


def test_a_curriculum_resumes_with_a_new_budget_but_not_new_settings():
    from dlmkit.errors import CheckpointError

    saved = FixedBand((0.0, 0.2), episodes=3)
    saved.update(True)
    grown = FixedBand((0.0, 0.2), episodes=10)
    grown.load_state_dict(saved.state_dict())
    assert grown.episode == 1 and grown.episodes == 10
    with pytest.raises(CheckpointError, match="band"):
        FixedBand((0.0, 0.3), episodes=3).load_state_dict(saved.state_dict())
    nc = preset("NC", episodes=50)
    nc.load_state_dict(preset("NC").state_dict())
    assert nc.episodes == 50


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("robot_distance", "0.3", "robot_distance: need 2 values"),
        ("robot_distance", (0.8, 0.3), "increasing"),
        ("eval_band", (0.5, 0.2), "increasing"),
        ("eval_band", (0.5,), "eval_band: need 2 values"),
        ("eval_band", (0.0, 1.5), "eval_band: must be a number in"),
        ("contact_penalty", "nan", "contact_penalty: must be a number"),
        ("gamma", 0.0, "gamma: must be a number in (0, 1]"),
        ("epsilon", (1.0, -0.1), "epsilon: must be a number in [0, 1]"),
        ("reward", "dense", "reward: 'dense' is not one of euclidean, geodesic, sparse"),
        ("seed", -1, "seed: must be an integer in [0, inf)"),
        ("hidden", (), "hidden: need one or more values"),
    ],
)
def test_bad_config_values_are_refused_where_they_are_defined(field, value, message):
    with pytest.raises(ConfigError, match=re.escape(message)):
        setting("paper", **{field: value})


def test_the_config_is_frozen():
    cfg = setting("paper")
    with pytest.raises(AttributeError):
        cfg.gamma = 0.5  # type: ignore[misc]
    assert cfg.replace(gamma=0.5).gamma == 0.5 and cfg.gamma == 0.999


@pytest.mark.parametrize(
    "args, message",
    [
        (["--robot-distance", "0.3"], "robot_distance: need 2 values"),
        (["--contact-penalty", "nan"], "contact_penalty"),
        (["--eval-band", "0.5", "0.2"], "eval_band"),
        (["--curriculum", "XYZ"], "unknown preset"),
        (["--map", "no/such/map.yaml"], "no/such/map.yaml"),
    ],
)
def test_a_train_that_cannot_start_says_why_and_leaves_nothing(tmp_path, args, message, capsys):
    """In this process (a traceback would fail the test): exit 2 and one line."""
    pytest.importorskip("torch")
    from dlmkit.cli import main

    out = tmp_path / "run"
    before = signal.getsignal(signal.SIGTERM)
    try:
        rc = main(["train", "--out", str(out), "--episodes", "2", "--no-progress", *args])
    finally:
        signal.signal(signal.SIGTERM, before)  # train sets its own
    err = capsys.readouterr().err
    assert rc == 2 and message in err, err
    assert len(err.strip().splitlines()) == 1
    assert not (out / "config.json").exists()


def test_eval_refuses_an_epsilon_outside_0_1(tmp_path):
    """As a user's command: its own process, exit 2, no traceback."""
    pytest.importorskip("torch")
    r = dlmkit("eval", tmp_path, "--epsilon", 1.5)
    assert r.returncode == 2 and "--epsilon" in r.stderr and "Traceback" not in r.stderr


def test_resume_extends_a_finished_run(tmp_path):
    pytest.importorskip("torch")
    from dlmkit.rl.trainer import train

    from .test_rl import LineStarts, fake_factory, read_log, small_config

    kw = dict(env_factory=fake_factory(), starts=LineStarts())
    for name in ("NC", "band:0:1"):
        out = tmp_path / name.replace(":", "_")
        first = train(small_config(curriculum=name, episodes=4), out, **kw)
        assert first.finished and first.episodes == 4
        again = train(None, out, resume=True, episodes=7, **kw)
        assert again.finished and again.episodes == 7
        assert len(read_log(out / "log.csv")) == 7
