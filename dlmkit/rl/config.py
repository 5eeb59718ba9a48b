"""The DQN trainer's settings: one typed dataclass, two named settings (``paper`` and ``tuned``).

The CLI flags, the saved ``config.json`` and the log headers all come from :class:`DQNConfig`.
This module imports neither torch nor gymnasium, so ``dlmkit train --help`` stays cheap.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from ..errors import ConfigError

__all__ = [
    "DQNConfig",
    "SETTINGS",
    "TUNED_DEVIATIONS",
    "setting",
    "add_config_arguments",
    "config_from_args",
    "config_changes",
    "env_kwargs",
]


def _f(default: Any, help: str) -> Any:
    """A dataclass field with a one-line help string (read by the CLI)."""
    if isinstance(default, (list, dict)):
        return field(default_factory=lambda: type(default)(default), metadata={"help": help})
    return field(default=default, metadata={"help": help})


@dataclass
class DQNConfig:
    """Every setting of a DQN run: task, network, learning, exploration, speed and logging.

    The defaults are the paper's values (§V, §VII-A); where the paper is silent the default is
    stated in the field's help. See :data:`SETTINGS` for the named ``paper`` and ``tuned``
    settings and :data:`TUNED_DEVIATIONS` for why ``tuned`` differs.

    Examples
    --------
    >>> cfg = setting("paper", curriculum="NC", seed=3)
    >>> cfg.gamma, cfg.batch_size, cfg.hidden, cfg.seed
    (0.999, 512, (256, 256, 256), 3)
    >>> DQNConfig.from_dict(cfg.to_dict()) == cfg
    True
    """

    # -- task ---------------------------------------------------------------------------------
    setting: str = _f("paper", "name of the setting these values started from (paper, tuned)")
    map: str | None = _f(
        None,
        "map YAML, or a built-in map: warehouse (the paper's, also "
        "None) or room (4 x 3 m, for quick probes)",
    )
    curriculum: str = _f(
        "PP1",
        "curriculum preset: NC, UU1 ... CCD3, PP1, PP2, PP1Q, PP2Q, GS, or "
        "band:LOW:HIGH (a fixed band of the total DLM)",
    )
    episodes: int | None = _f(
        None,
        "stop after this many episodes; None: the curriculum's "
        "own budget (NC, manual, PP1, GS: 1000; PP2: 2000)",
    )
    seed: int = _f(0, "seed of every random stream of the run")
    d_success: float = _f(0.5, "success radius (m) of the object's centre; paper silent")
    control_period: float = _f(0.1, "seconds per action; paper silent")
    max_steps: int = _f(1000, "steps per episode before truncation (paper: L = 1000)")
    success_reward: float = _f(1.0, "reward when the object reaches the goal (paper: +1)")
    contact_penalty: float = _f(0.01, "penalty on a step touching a wall or obstacle (paper: 0.01)")
    contact_mode: str = _f(
        "replace", "the penalty replaces the shaping term (paper) or is added to it: replace, add"
    )
    robot_object_weight: float = _f(
        0.1, "shaping weight of the robot-object distance change (paper: 0.1)"
    )
    object_goal_weight: float = _f(
        0.5, "shaping weight of the object-goal distance change (paper: 0.5)"
    )
    stall_steps: int | None = _f(
        None, "truncate when the object moved < 2 cm in this many steps; None never (paper)"
    )
    observation: str = _f(
        "paper",
        "state per step: paper (6 floats: object and goal as seen from the robot), pose "
        "(10: also the robot's heading and the object's yaw on the map) or geodesic (9: also "
        "the object's path length to the goal and its path direction as seen from the robot)",
    )
    reward: str = _f(
        "euclidean",
        "shaping of the object term: euclidean (the paper: straight distance to the goal), "
        "geodesic (path length round the obstacles, from the DLM) or sparse (no shaping: the "
        "success reward and the contact penalty only)",
    )
    shaping: str = _f(
        "difference",
        "shaping form: difference (the paper: phi(s') - phi(s)) or potential (gamma * phi(s') "
        "- phi(s) with the run's gamma, which leaves the optimal policy unchanged; Ng et al. "
        "1999)",
    )
    robot_side: str = _f(
        "any",
        "robot start next to the object: any side, or behind it as "
        "seen from the goal; paper silent",
    )
    robot_distance: tuple[float, float] = _f(
        (0.3, 1.0), "robot start distance (m) from the object's outline; paper silent"
    )
    wall_band: float = _f(
        0.05,
        "DLM wall band (m): no object start has its footprint nearer the boundary (eq. 11); "
        "paper silent",
    )
    # -- network and learning -----------------------------------------------------------------
    hidden: tuple[int, ...] = _f((256, 256, 256), "hidden layer sizes of the Q-network MLP")
    gamma: float = _f(0.999, "discount factor")
    lr: float = _f(1e-3, "Adam learning rate")
    batch_size: int = _f(512, "transitions per update")
    buffer_size: int = _f(10_000_000, "replay capacity (allocated as it fills)")
    learning_starts: int = _f(512, "transitions stored before the first update; paper silent")
    train_every: int = _f(1, "one update per this many stored transitions (paper: every step)")
    n_step: int = _f(1, "rewards summed per stored transition (n-step returns; paper: 1)")
    target_period: int = _f(20, "target network refresh period (paper: K = 20 episodes)")
    target_unit: str = _f("episodes", "unit of target_period: episodes or updates")
    tau: float = _f(1.0, "target refresh: 1 copies (paper), < 1 is a soft (Polyak) update")
    loss: str = _f("mse", "TD loss: mse (paper, eq. 4) or huber")
    double_dqn: bool = _f(False, "double DQN targets (online argmax, target value)")
    grad_clip: float | None = _f(None, "clip the gradient's global norm; None: no clipping")
    # -- exploration --------------------------------------------------------------------------
    epsilon: tuple[float, float] = _f((1.0, 0.1), "epsilon-greedy from, to (paper: 1.0 -> 0.1)")
    epsilon_source: str = _f(
        "auto",
        "auto: the curriculum's schedule for ADE (PP1, PP2), "
        "linear over the run for the others; curriculum: always "
        "the curriculum's; run: always linear over the run",
    )
    epsilon_episodes: int = _f(1000, "length of the linear-over-the-run decay (episodes)")
    epsilon_fraction: float = _f(
        1.0,
        "share of each decay (the run's or the curriculum's unit) after which epsilon holds "
        "its end value (paper: 1, the whole decay)",
    )
    # -- speed --------------------------------------------------------------------------------
    n_envs: int = _f(1, "envs stepped together (batched acting); resume is exact only for 1")
    threads: int = _f(1, "torch intra-op threads")
    fused_adam: bool = _f(True, "fused Adam kernel (same maths, about 25 % faster here)")
    target_cache: bool = _f(
        True,
        "cache max Q_target(s') per stored transition between hard "
        "target copies (same maths, fewer FLOPs)",
    )
    # -- logging and checkpoints --------------------------------------------------------------
    log_window: int = _f(30, "episodes in the windowed success rate (paper: N_c = 30)")
    band_bins: int = _f(5, "bins of the start's total-DLM value for success per band")
    checkpoint_every: int = _f(10, "episodes between checkpoints")
    eval_every: int = _f(0, "episodes between greedy test evaluations during training; 0: none")
    eval_episodes: int = _f(50, "test episodes per evaluation during training")
    eval_band: tuple[float, float] = _f(
        (0.0, 1.0), "total-DLM band of those test starts (0 1: anywhere, the paper's test)"
    )
    tensorboard: bool = _f(False, "also write TensorBoard scalars (if tensorboard is installed)")
    progress: bool = _f(True, "show a progress bar")

    # -- conversion ---------------------------------------------------------------------------

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Check every value.

        Raises
        ------
        ConfigError
            Naming the field, the value and the accepted range.
        """
        choices = {
            "contact_mode": ("replace", "add"),
            "robot_side": ("any", "behind"),
            "observation": ("paper", "pose", "geodesic"),
            "reward": ("euclidean", "geodesic", "sparse"),
            "shaping": ("difference", "potential"),
            "target_unit": ("episodes", "updates"),
            "loss": ("mse", "huber"),
            "epsilon_source": ("auto", "curriculum", "run"),
            "setting": tuple(SETTINGS) + ("custom",),
        }
        for name, allowed in choices.items():
            if getattr(self, name) not in allowed:
                raise ConfigError(
                    f"config.{name}: {getattr(self, name)!r} is not one of {', '.join(allowed)}"
                )
        positive_int = (
            "max_steps",
            "batch_size",
            "buffer_size",
            "train_every",
            "n_step",
            "target_period",
            "n_envs",
            "threads",
            "log_window",
            "band_bins",
            "checkpoint_every",
            "eval_episodes",
            "epsilon_episodes",
        )
        for name in positive_int:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(f"config.{name}: must be an integer >= 1, got {v!r}")
        for name in ("episodes", "stall_steps"):
            v = getattr(self, name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
                raise ConfigError(f"config.{name}: must be an integer >= 1 or None, got {v!r}")
        if self.learning_starts < 1:
            raise ConfigError(f"config.learning_starts: must be >= 1, got {self.learning_starts}")
        if self.eval_every < 0:
            raise ConfigError(f"config.eval_every: must be >= 0, got {self.eval_every}")
        positive = ("d_success", "control_period", "lr")
        for name in positive:
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ConfigError(f"config.{name}: must be a positive number, got {v!r}")
        if not 0 < self.gamma <= 1:
            raise ConfigError(f"config.gamma: must be in (0, 1], got {self.gamma}")
        if not (isinstance(self.wall_band, (int, float)) and 0 <= self.wall_band < math.inf):
            raise ConfigError(f"config.wall_band: must be a number >= 0, got {self.wall_band!r}")
        if not 0 < self.epsilon_fraction <= 1:
            raise ConfigError(
                f"config.epsilon_fraction: must be in (0, 1], got {self.epsilon_fraction}"
            )
        if not 0 < self.tau <= 1:
            raise ConfigError(f"config.tau: must be in (0, 1], got {self.tau}")
        if self.grad_clip is not None and not self.grad_clip > 0:
            raise ConfigError(f"config.grad_clip: must be > 0 or None, got {self.grad_clip}")
        if not all(0 <= e <= 1 for e in self.epsilon) or len(self.epsilon) != 2:
            raise ConfigError(f"config.epsilon: need two values in [0, 1], got {self.epsilon}")
        if not self.hidden or any(h < 1 for h in self.hidden):
            raise ConfigError(f"config.hidden: need positive layer sizes, got {self.hidden}")
        if self.curriculum.lower().startswith("band:"):
            _band_of(self.curriculum)
        lo, hi = self.robot_distance
        if not 0 <= lo < hi:
            raise ConfigError(
                f"config.robot_distance: need 0 <= min < max, got {self.robot_distance}"
            )

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready data (tuples become lists)."""
        return {
            f.name: (list(v) if isinstance(v, tuple) else v)
            for f in fields(self)
            for v in [getattr(self, f.name)]
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> DQNConfig:
        """The config saved by :meth:`to_dict`.

        Raises
        ------
        ConfigError
            For an unknown field or a bad value.
        """
        known = {f.name: f for f in fields(cls)}
        unknown = sorted(set(data) - set(known))
        if unknown:
            raise ConfigError(
                f"config: unknown field(s) {', '.join(unknown)}; known: {', '.join(known)}"
            )
        values = {k: _coerce(known[k], v) for k, v in data.items()}
        return cls(**values)

    def save(self, path: str | Path) -> None:
        """Write the config as JSON (atomically)."""
        from ..io import atomic_path

        with atomic_path(path) as tmp:
            tmp.write_text(json.dumps(self.to_dict(), indent=2) + "\n")

    @classmethod
    def load(cls, path: str | Path) -> DQNConfig:
        """Read a config written by :meth:`save`."""
        try:
            data = json.loads(Path(path).read_text())
        except (OSError, ValueError) as e:
            raise ConfigError(
                f"{path}: cannot read the run's config ({e}); is it a run "
                "directory written by 'dlmkit train'?"
            ) from None
        return cls.from_dict(data)

    def replace(self, **changes: Any) -> DQNConfig:
        """A copy with some fields changed (values are coerced like the CLI's)."""
        known = {f.name: f for f in fields(self)}
        bad = sorted(set(changes) - set(known))
        if bad:
            raise ConfigError(f"config: unknown field(s) {', '.join(bad)}")
        return dataclasses.replace(self, **{k: _coerce(known[k], v) for k, v in changes.items()})


def env_kwargs(config: DQNConfig) -> dict[str, Any]:
    """The :class:`~dlmkit.envs.PusherEnv` keyword arguments that a run's config sets."""
    return {
        "control_period": config.control_period,
        "d_success": config.d_success,
        "max_steps": config.max_steps,
        "success_reward": config.success_reward,
        "contact_penalty": config.contact_penalty,
        "contact_mode": config.contact_mode,
        "robot_object_weight": config.robot_object_weight,
        "object_goal_weight": config.object_goal_weight,
        "stall_steps": config.stall_steps,
        "robot_distance": tuple(config.robot_distance),
        "observation": config.observation,
        "reward": config.reward,
        "shaping_discount": config.gamma if config.shaping == "potential" else None,
    }


def _band_of(name: str) -> tuple[float, float]:
    """(low, high) of a ``band:LOW:HIGH`` curriculum name."""
    try:
        _, lo, hi = name.split(":")
        band = float(lo), float(hi)
    except ValueError:
        raise ConfigError(
            f"config.curriculum: {name!r} is not band:LOW:HIGH, e.g. band:0:0.2"
        ) from None
    if not 0 <= band[0] < band[1] <= 1:
        raise ConfigError(f"config.curriculum: {name!r} needs 0 <= LOW < HIGH <= 1")
    return band


def _type_of(f: dataclasses.Field) -> tuple[Any, bool]:
    """(base type, optional) of a field from its annotation string."""
    hints = typing.get_type_hints(DQNConfig)
    t = hints[f.name]
    optional = False
    if typing.get_origin(t) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(t) if a is not type(None)]
        optional = len(args) < len(typing.get_args(t))
        t = args[0]
    return t, optional


def _coerce(f: dataclasses.Field, value: Any) -> Any:
    """A value (from JSON or the command line) converted to the field's type."""
    t, optional = _type_of(f)
    if value is None or (optional and isinstance(value, str) and value.lower() == "none"):
        if not optional:
            raise ConfigError(f"config.{f.name}: may not be None")
        return None
    try:
        if typing.get_origin(t) is tuple:
            inner = typing.get_args(t)[0]
            if isinstance(value, str):
                value = [value]
            # "64 64", "64,64" and ["64", "64"] (nargs) all read as (64, 64)
            items = [
                p
                for v in value
                for p in (str(v).replace(",", " ").split() if isinstance(v, str) else [v])
            ]
            return tuple(inner(v) for v in items)
        if t is bool:
            if isinstance(value, str):
                if value.lower() not in ("true", "false", "1", "0", "yes", "no"):
                    raise ValueError(value)
                return value.lower() in ("true", "1", "yes")
            return bool(value)
        if t is int:
            if isinstance(value, float) and not value.is_integer():
                raise ValueError(value)
            return int(float(value)) if isinstance(value, str) and "e" in value else int(value)
        return t(value)
    except (TypeError, ValueError):
        raise ConfigError(f"config.{f.name}: cannot read {value!r} as {t}") from None


# -- the named settings -------------------------------------------------------------------------

#: Every way ``tuned`` departs from ``paper``: field, value, and the measurement behind it.
#: "untested" marks a lever taken from the probe's logs whose effect was not measured alone.
TUNED_DEVIATIONS: tuple[tuple[str, Any, str], ...] = (
    (
        "control_period",
        1.0,
        "warehouse probe (NC, seed 0, 50-episode greedy tests every 100 episodes): 0.2 s per "
        "action 0.02-0.16 up to episode 400, 0.5 s 0.14-0.44 up to 500, 1.0 s 0.68 at 400 and "
        "0.74-0.80 at 500-700; a scripted pusher succeeds as often at 1.0 s (0.70) as at 0.1 s "
        "(0.77). The paper points near 1 s: Table 4's mean travel (NC: robot 208 m per test) "
        "needs >= 0.69 s per step at 0.3 m/s within 1000 steps, and 6 h per 1000 episodes at 70x "
        "real time is ~1500 s of simulated time per episode",
    ),
    (
        "max_steps",
        100,
        "100 s per episode at 1.0 s per action, the time of the paper's 1000 steps at 0.1 s",
    ),
    (
        "stall_steps",
        20,
        "probe log: as epsilon fell the policy pinned itself to walls for the rest of the "
        "episode (contact share 0.3-0.5); ending stalled episodes (20 s without the object moving "
        "2 cm) stops filling the replay with them (untested alone)",
    ),
    (
        "contact_mode",
        "add",
        "probe log: a penalty that replaces the shaping hides the progress signal while pushing "
        "along a wall (untested alone)",
    ),
    (
        "contact_penalty",
        0.05,
        "probe log: -0.01 was too weak to stop wall pinning; the probe suggests -0.05 to -0.1 "
        "(untested alone)",
    ),
    (
        "robot_side",
        "behind",
        "probe table: learning appeared only with d_success 0.5 m and robot starts behind the "
        "pallet (34-54 % near-goal vs 7-18 %); measured together with d_success",
    ),
    (
        "gamma",
        0.95,
        "probe finding 3: with fast target refreshes gamma 0.999 over-estimated Q (11-14 vs true "
        "returns <= 3). At 1.0 s per action, 0.99 let mean Q climb 0.2 -> 0.73 while the greedy "
        "test fell from 0.80 (episode 600) to 0.08 (900); 0.95 (= 0.99^5, the discount per second "
        "of 0.99 at 0.2 s) kept it at 0.60-0.86 from episode 400 (warehouse, NC, seed 0)",
    ),
    (
        "target_unit",
        "updates",
        "probe finding 2: K = 20 episodes gave only ~15 target refreshes per run",
    ),
    (
        "target_period",
        5000,
        "room probe (NC, 1000 episodes, seed 0, 50-episode tests every 100): a copy every 2500 "
        "updates (10 k env steps) kept mean Q near 0.05 and the test rising 0.38 -> 0.52 by "
        "episode 600, while 500 updates and a soft update (tau 0.005) both let mean Q climb to "
        "1.3-2.0 and the test fall to 0.18-0.22 (the probe's finding 3 again). At 1.0 s per "
        "action (warehouse, NC, gamma 0.95, seed 0) 5000 updates (~100 episodes) gave tests of "
        "0.66-0.80 over episodes 600-1000 against 0.50-0.86 with 2500",
    ),
    (
        "double_dqn",
        True,
        "room probe (NC, 300 episodes, seed 0): mean Q 0.19 with vs 0.81 without at episode "
        "~190 for the same returns (over-estimation, as probe finding 3); test success alone "
        "within noise (12/100 and 43/100 over two seeds at lr 1e-3)",
    ),
    (
        "lr",
        1e-4,
        "room probe (NC + double DQN, 300 episodes, seed 0, 100 test episodes): lr 1e-4 57/100, "
        "3e-4 31/100, 1e-3 12/100 (random policy 14/100); at 1e-3 the greedy policy rose and "
        "fell (30-episode tests 0.2-0.8). One seed: a lead, not a proof",
    ),
    (
        "loss",
        "huber",
        "SB3's default; bounds the gradient of the large early TD errors (untested alone)",
    ),
    ("grad_clip", 10.0, "SB3's default max_grad_norm (untested alone)"),
    (
        "wall_band",
        0.3,
        "test of final policies (earlier tuned: one-step, band 0.05; 200 starts): success "
        "0.33-0.56 with the pallet's footprint < 0.3 m from a wall and 0.45-0.61 at "
        "0.3-0.5 m, against 0.85 beyond 0.5 m (NC seed 0 and PP1 seed 2 alike); the paper "
        "removes starts near walls (eq. 11) without a width; 0.3 m is the robot's diameter, "
        "the room it needs to get between the wall and the pallet",
    ),
    (
        "n_step",
        3,
        "warehouse screen (PP1, seed 0, wall band 0.3, epsilon_fraction 0.5, 50-episode tests): "
        "3-step returns tested 0.36 at episode 200 and 0.76 at 300, one-step returns 0.12 and "
        "0.28; with one target copy per ~100 episodes a one-step return moves the success "
        "reward back one step per copy",
    ),
    (
        "epsilon_fraction",
        0.5,
        "warehouse screen (PP1, seed 0, wall band 0.3): epsilon at 0.1 after half of each "
        "500-episode unit tested 0.52 at episode 500 and 0.74 at 1000, the full-length decay "
        "0.44 and 0.64 (the ADE gate failed in both)",
    ),
    (
        "epsilon_source",
        "curriculum",
        "probe finding 4: one global epsilon schedule left the second stage at epsilon 0.33; "
        "every preset restarts epsilon per unit/stage (NC per 500 episodes, the same as PP1 "
        "without repeats), so NC and PP1 explore alike",
    ),
)

#: The named settings: field values on top of the :class:`DQNConfig` defaults.
SETTINGS: dict[str, dict[str, Any]] = {
    "paper": {},
    "tuned": {name: value for name, value, _ in TUNED_DEVIATIONS},
}


def setting(name: str, **overrides: Any) -> DQNConfig:
    """The named setting, with some fields changed.

    Raises
    ------
    ConfigError
        For an unknown setting or field.
    """
    if name not in SETTINGS:
        raise ConfigError(f"setting: unknown {name!r}; choose one of {', '.join(SETTINGS)}")
    base = DQNConfig(setting=name)
    return base.replace(**{**SETTINGS[name], **overrides})


# -- command line -------------------------------------------------------------------------------


def add_config_arguments(
    parser: argparse.ArgumentParser, skip: Sequence[str] = ("setting",)
) -> None:
    """One ``--field-name`` option per :class:`DQNConfig` field (default: unset, so that the
    named setting's value holds)."""
    group = parser.add_argument_group("DQN settings (default: the chosen --setting's value)")
    for f in fields(DQNConfig):
        if f.name in skip:
            continue
        t, _ = _type_of(f)
        flag = "--" + f.name.replace("_", "-")
        kwargs: dict[str, Any] = {"metavar": f.name.upper()}
        if t is bool:
            kwargs = {"action": argparse.BooleanOptionalAction}
        elif typing.get_origin(t) is tuple:
            kwargs = {"nargs": "+", "metavar": "N"}
        default = SETTINGS["paper"].get(f.name, f.default)
        tuned = SETTINGS["tuned"].get(f.name, default)
        shown = f"paper {default!r}" + (f", tuned {tuned!r}" if tuned != default else "")
        help_ = f"{f.metadata['help']} [{shown}]".replace("%", "%%")
        group.add_argument(flag, dest=f"cfg_{f.name}", default=None, help=help_, **kwargs)


def config_changes(args: argparse.Namespace) -> dict[str, Any]:
    """The ``--field`` options that were given on the command line."""
    return {k[4:]: v for k, v in vars(args).items() if k.startswith("cfg_") and v is not None}


def config_from_args(args: argparse.Namespace, base: DQNConfig | None = None) -> DQNConfig:
    """The config given by ``--setting`` (or ``base``) and the ``--field`` options that were set."""
    changes = config_changes(args)
    if base is None:
        return setting(getattr(args, "setting", "paper") or "paper", **changes)
    return base.replace(**changes)
