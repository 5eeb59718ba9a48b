"""The env's one config: EnvConfig makes the env, the trainer's config nests it, the flags of
``dlmkit train`` and ``dlmkit dlm`` are made from the fields, and run configs saved before it
still load as they were."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dlmkit.commands.map_options import MAP_FIELDS
from dlmkit.dlm_options import DlmOptions
from dlmkit.env_config import EnvConfig
from dlmkit.errors import ConfigError
from dlmkit.rl.config import RUN_ENV_FIELDS, DQNConfig
from dlmkit.rl.settings import setting

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted((ROOT / "results").glob("**/config.json"))


def _subparser(name: str):
    from dlmkit.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    return sub.choices[name]


def test_the_trainer_config_nests_the_env_config_and_reads_its_fields_by_name():
    cfg = setting("tuned", map="room", d_success=0.3)
    assert isinstance(cfg.env, EnvConfig)
    assert cfg.env.d_success == cfg.d_success == cfg.to_dict()["d_success"] == 0.3
    assert cfg.env.control_period == 1.0 and cfg.env.robot_side == "behind"
    assert DQNConfig.from_dict(cfg.to_dict()) == cfg
    # the run's own shaping sets the env's discount
    assert cfg.env_config().shaping_discount is None
    assert cfg.replace(shaping="potential").env_config().shaping_discount == cfg.gamma
    with pytest.raises(ConfigError, match="shaping_discount"):
        DQNConfig(env=EnvConfig(shaping_discount=0.9))
    assert set(RUN_ENV_FIELDS) == set(EnvConfig.names()) - {"shaping_discount", "object_start"}


@pytest.mark.parametrize("path", SHIPPED, ids=[str(p.relative_to(ROOT)) for p in SHIPPED])
def test_run_configs_saved_before_the_env_config_load_as_they_were(path):
    saved = json.loads(path.read_text())
    cfg = DQNConfig.load(path)
    now = cfg.to_dict()
    assert {k: now[k] for k in saved} == saved  # every saved value reads back as it was
    added = set(now) - set(saved)  # fields added since: their defaults, which the env used
    env_added = {"linear_speed", "angular_speed", "contact_bodies", "stall_distance", "physics"}
    env_added |= {"step_limit", "limit_speed", "limit_floor"}
    map_added = set(MAP_FIELDS)  # the map options, unset: the map file's own goal and bodies
    run_added = {"maps", "env_steps"}  # unset: one map, a budget in episodes
    assert added <= env_added | map_added | run_added
    assert all(now[k] == EnvConfig().to_dict()[k] for k in added & env_added)
    assert all(now[k] is None for k in added & map_added)
    assert all(now[k] == DQNConfig().to_dict()[k] for k in added & run_added)
    env = json.loads(json.dumps(cfg.env_config().to_dict()))  # as JSON: tuples read as lists
    for k, v in saved.items():
        if k in EnvConfig.names():
            assert env[k] == v, k


def test_a_shipped_policy_file_still_loads_with_its_env_settings():
    pytest.importorskip("torch")
    from dlmkit.commands.render import load_trained

    policy = ROOT / "results" / "hall" / "nc-s0" / "policy.pt"
    env_config = load_trained(str(policy)).env_config
    assert isinstance(env_config, EnvConfig)
    assert (env_config.reward, env_config.observation, env_config.wall_band) == (
        "geodesic",
        "geodesic",
        0.3,
    )


def test_bad_env_settings_are_refused_where_they_are_defined():
    with pytest.raises(ConfigError, match=r"^d_success: must be a number in \(0, inf\)"):
        EnvConfig(d_success=0.0)
    with pytest.raises(ConfigError, match=r"^config\.d_success: must be a number"):
        setting("paper", d_success=0.0)
    with pytest.raises(ConfigError, match="robot_side: 'left' is not one of any, behind"):
        EnvConfig().replace(robot_side="left")
    with pytest.raises(ConfigError, match="unknown robot_start"):
        EnvConfig().replace(robot_start="near")
    assert EnvConfig(max_steps=__import__("numpy").int64(7)).max_steps == 7  # numpy ints read
    assert EnvConfig(d_success=1).d_success == 1.0 and EnvConfig().replace(
        robot_distance=[0, 1]
    ).robot_distance == (0.0, 1.0)


def test_train_flags_are_the_config_fields():
    p = _subparser("train")
    dests = {a.dest for a in p._actions if a.dest.startswith("cfg_")}
    flat = DQNConfig.flat_fields()
    nested = {"physics"}  # a nested config has no flag of its own
    skipped = nested | {"setting", "maps"} | set(MAP_FIELDS)  # the map options: map_options
    assert dests == {f"cfg_{n}" for n in flat if n not in skipped}
    args = p.parse_args(["--out", "x", "--d-success", "0.3", "--robot-distance", "0.3", "0.6"])
    from dlmkit.rl.settings import config_from_args

    cfg = config_from_args(args)
    assert (cfg.env.d_success, cfg.env.robot_distance) == (0.3, (0.3, 0.6))


def test_dlm_flags_are_the_dlm_options_fields():
    from dlmkit.commands import dlm_options

    p = _subparser("dlm")
    dests = {a.dest for a in p._actions if a.dest.startswith("dlm_")}
    import dataclasses

    named = {f.name for f in dataclasses.fields(DlmOptions)} - {"planner_options"}
    assert dests == {f"dlm_{n}" for n in named}
    assert dlm_options(p.parse_args(["m.yaml"])) == {}  # nothing given: DlmOptions' defaults
    args = p.parse_args(
        ["m.yaml", "--keep-wall-band", "--radii", "0.2", "0.4", "--orientations", "8"]
    )
    assert dlm_options(args) == {
        "exclude_wall_band": False,
        "radii": (0.2, 0.4),
        "orientations": 8,
    }
    assert dlm_options(p.parse_args(["m.yaml", "--no-exclude-wall-band"])) == {
        "exclude_wall_band": False
    }


def test_the_observation_space_is_computed_without_changing_the_env():
    pytest.importorskip("gymnasium")
    from dlmkit.envs import PusherEnv

    env = PusherEnv(object_start="free", observation="pose")
    before = dict(vars(env))
    space = env._observation_space()
    assert space == env.observation_space and space.shape == (30,)
    assert vars(env).keys() == before.keys()
    assert all(vars(env)[k] is v for k, v in before.items())
