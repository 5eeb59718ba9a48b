"""The DQN trainer's settings: one frozen, typed dataclass whose fields declare their own
help, choices and ranges.

The CLI flags, the saved ``config.json`` and the log headers all come from :class:`DQNConfig`;
the named ``paper`` and ``tuned`` settings are in :mod:`dlmkit.rl.settings`. This module imports
neither torch nor gymnasium, so ``dlmkit train --help`` stays cheap.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from ..env_config import EnvConfig
from ..errors import ConfigError
from ..spec import check, check_fields, coerce, described, field_type, option, plain

__all__ = ["DQNConfig", "env_kwargs", "band_of", "field_type", "RUN_ENV_FIELDS"]

#: The :class:`EnvConfig` fields that a run sets, under their own names in the JSON and as
#: flags: all but the shaping discount (the run's ``shaping`` and ``gamma`` give it) and the
#: band-less object start (a run draws every start from a band).
RUN_ENV_FIELDS = tuple(
    n for n in EnvConfig.names() if n not in ("shaping_discount", "object_start")
)


@described
@dataclass(frozen=True)
class DQNConfig:
    """Every setting of a DQN run: task, network, learning, exploration, speed and logging.

    The defaults are the paper's values (§V, §VII-A); where the paper is silent the default is
    stated in the field's help. The env's settings are one :class:`~dlmkit.env_config.EnvConfig`
    (:attr:`env`); the JSON, the flags, :meth:`replace` and attribute reads name them as the
    run's own (``d_success``, not ``env.d_success``). :func:`dlmkit.rl.settings.setting` gives
    the named ``paper`` and ``tuned`` settings. Frozen: :meth:`replace` gives a changed copy.

    Examples
    --------
    >>> cfg = DQNConfig(curriculum="NC", seed=3)
    >>> cfg.gamma, cfg.batch_size, cfg.hidden, cfg.seed
    (0.999, 512, (256, 256, 256), 3)
    >>> DQNConfig.from_dict(cfg.to_dict()) == cfg
    True
    >>> short = cfg.replace(d_success=0.3)
    >>> short.env.d_success, short.d_success, short.to_dict()["d_success"]
    (0.3, 0.3, 0.3)
    >>> cfg.replace(gamma=1.5)
    Traceback (most recent call last):
    ...
    dlmkit.errors.ConfigError: config.gamma: must be a number in (0, 1], got 1.5
    """

    # -- task ---------------------------------------------------------------------------------
    setting: str = option(
        "paper",
        "name of the setting these values started from (paper, tuned)",
        choices=("paper", "tuned", "custom"),
    )
    map: str | None = option(
        None,
        "map YAML, or a built-in map: warehouse (the paper's; the default) or room (4 x 3 m, "
        "for quick probes)",
    )
    maps: tuple[str, ...] | None = option(
        None,
        "many maps in one run (dlmkit train --maps): map files, folders, globs or family specs "
        "(rooms,shelves:50@3); each episode draws one, then a start in it",
        flag=False,
    )
    goal: tuple[float, float] | None = option(
        None, "goal (x, y) in metres instead of the map's (a ROS map has none of its own)"
    )
    object_size: tuple[float, float] | None = option(
        None,
        "rectangular object footprint (length, width), m, instead of the map's",
        low=0,
        low_open=True,
    )
    object_radius: float | None = option(
        None, "disc object footprint's radius (m) instead of the map's", low=0, low_open=True
    )
    robot_radius: float | None = option(
        None, "robot disc's radius (m) instead of the map's", low=0, low_open=True
    )
    curriculum: str = option(
        "PP1",
        "curriculum preset: NC, UU1 ... CCD3, PP1, PP2 (the paper's), PP1Q, PP2Q, GS, PP1A, "
        "PP1QA, LRN, REV, MLRN, FLRN and FDR (over maps or families and bands, with --maps), or "
        "band:LOW:HIGH (a fixed band of the total DLM)",
    )
    episodes: int | None = option(
        None,
        "stop after this many episodes; None: the curriculum's "
        "own budget (NC, manual, PP1, GS: 1000; PP2: 2000)",
        low=1,
    )
    env_steps: int | None = option(
        None,
        "stop after this many env steps (the episodes in progress are kept in the checkpoint, "
        "and a resume with a larger budget goes on with them); with no --episodes the episode "
        "budget is lifted; stage lengths and epsilon stay in episodes. None: no limit",
        low=1,
    )
    seed: int = option(0, "seed of every random stream of the run", low=0)
    env: EnvConfig = option(
        EnvConfig(),
        "the pusher env's settings (EnvConfig); in the JSON and on the command line each of "
        "RUN_ENV_FIELDS goes by its own name",
        flag=False,
    )
    shaping: str = option(
        "difference",
        "shaping form: difference (the paper: phi(s') - phi(s)) or potential (gamma * phi(s') "
        "- phi(s) with the run's gamma, which leaves the optimal policy unchanged; Ng et al. "
        "1999)",
        choices=("difference", "potential"),
    )
    # -- network and learning -----------------------------------------------------------------
    hidden: tuple[int, ...] = option(
        (256, 256, 256), "hidden layer sizes of the Q-network MLP", low=1
    )
    gamma: float = option(0.999, "discount factor", low=0, high=1, low_open=True)
    lr: float = option(1e-3, "Adam learning rate", low=0, low_open=True)
    batch_size: int = option(512, "transitions per update", low=1)
    buffer_size: int = option(10_000_000, "replay capacity (allocated as it fills)", low=1)
    learning_starts: int = option(
        512, "transitions stored before the first update; paper silent", low=1
    )
    train_every: int = option(
        1, "one update per this many stored transitions (paper: every step)", low=1
    )
    n_step: int = option(
        1, "rewards summed per stored transition (n-step returns; paper: 1)", low=1
    )
    target_period: int = option(20, "target network refresh period (paper: K = 20 episodes)", low=1)
    target_unit: str = option(
        "episodes", "unit of target_period: episodes or updates", choices=("episodes", "updates")
    )
    tau: float = option(
        1.0,
        "target refresh: 1 copies (paper), < 1 is a soft (Polyak) update",
        low=0,
        high=1,
        low_open=True,
    )
    loss: str = option("mse", "TD loss: mse (paper, eq. 4) or huber", choices=("mse", "huber"))
    double_dqn: bool = option(False, "double DQN targets (online argmax, target value)")
    grad_clip: float | None = option(
        None, "clip the gradient's global norm; None: no clipping", low=0, low_open=True
    )
    # -- exploration --------------------------------------------------------------------------
    epsilon: tuple[float, float] = option(
        (1.0, 0.1), "epsilon-greedy from, to (paper: 1.0 -> 0.1)", low=0, high=1
    )
    epsilon_source: str = option(
        "auto",
        "auto: the curriculum's schedule for ADE (PP1, PP2), "
        "linear over the run for the others; curriculum: always "
        "the curriculum's; run: always linear over the run",
        choices=("auto", "curriculum", "run"),
    )
    epsilon_episodes: int = option(
        1000, "length of the linear-over-the-run decay (episodes)", low=1
    )
    epsilon_fraction: float = option(
        1.0,
        "share of each decay (the run's or the curriculum's unit) after which epsilon holds "
        "its end value (paper: 1, the whole decay)",
        low=0,
        high=1,
        low_open=True,
    )
    # -- speed --------------------------------------------------------------------------------
    n_envs: int = option(1, "envs stepped together (batched acting)", low=1)
    threads: int = option(1, "torch intra-op threads", low=1)
    fused_adam: bool = option(True, "fused Adam kernel (same maths, about 25 % faster here)")
    target_cache: bool = option(
        True,
        "cache max Q_target(s') per stored transition between hard "
        "target copies (same maths, fewer FLOPs)",
    )
    # -- logging and checkpoints --------------------------------------------------------------
    log_window: int = option(30, "episodes in the windowed success rate (paper: N_c = 30)", low=1)
    band_bins: int = option(5, "bins of the start's total-DLM value for success per band", low=1)
    checkpoint_every: int = option(10, "episodes between checkpoints", low=1)
    eval_every: int = option(
        0, "episodes between greedy test evaluations during training; 0: none", low=0
    )
    eval_episodes: int = option(50, "test episodes per evaluation during training", low=1)
    eval_band: tuple[float, float] = option(
        (0.0, 1.0),
        "total-DLM band of those test starts (0 1: anywhere, the paper's test)",
        low=0,
        high=1,
        increasing=True,
    )
    tensorboard: bool = option(
        False, "also write TensorBoard scalars (if tensorboard is installed)"
    )
    progress: bool = option(True, "show a progress bar")

    # -- checks and conversion -----------------------------------------------------------------

    def __post_init__(self) -> None:
        check_fields(self, "config.")
        if self.env.shaping_discount is not None:
            raise ConfigError(
                "config.env.shaping_discount: a run sets it from shaping and gamma; leave it "
                "None and use shaping='potential'"
            )
        if self.env.object_start != "dlm":
            raise ConfigError(
                "config.env.object_start: a run draws every start from a band of the DLM; leave "
                "it 'dlm'"
            )
        if self.maps is not None and self.map is not None:
            raise ConfigError("config.maps: give map (one map) or maps (many), not both")
        if self.curriculum.lower().startswith("band:"):
            band_of(self.curriculum)

    def __getattr__(self, name: str) -> Any:
        # the env's settings read as the run's own (config.d_success), as in the JSON
        env = self.__dict__.get("env")
        if env is not None and name in _ENV_NAMES:
            return getattr(env, name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    @staticmethod
    def flat_fields() -> dict[str, dataclasses.Field]:
        """Every setting by the name the JSON and the flags use: the run's own fields, with
        ``env`` replaced by :data:`RUN_ENV_FIELDS`, in order."""
        return dict(_flat_fields())

    def env_config(self) -> EnvConfig:
        """The settings of the run's envs: :attr:`env`, with the potential-based shaping's
        discount set to the run's ``gamma`` when ``shaping`` is ``potential``."""
        if self.shaping == "potential":
            return self.env.replace(shaping_discount=self.gamma)
        return self.env

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready data, flat (tuples become lists)."""
        return {name: plain(getattr(self, name)) for name in _flat_fields()}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> DQNConfig:
        """The config saved by :meth:`to_dict` (or by an earlier dlmkit: fields added since
        take their defaults).

        Raises
        ------
        ConfigError
            For an unknown field or a bad value.
        """
        return cls().replace(**data)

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
        """A copy with some fields changed, the env's by their own names (values are coerced
        like the CLI's)."""
        known = _flat_fields()
        bad = sorted(set(changes) - set(known))
        if bad:
            raise ConfigError(
                f"config: unknown field(s) {', '.join(bad)}; known: {', '.join(known)}"
            )
        values = {}
        for k, v in changes.items():
            values[k] = coerce(known[k], v, "config.")
            check(known[k], values[k], "config.")
        env = {k: values.pop(k) for k in list(values) if k in _ENV_NAMES}
        if env:
            values["env"] = self.env.replace(**env)
        return dataclasses.replace(self, **values)


_ENV_NAMES = frozenset(EnvConfig.names())


def _flat_fields() -> dict[str, dataclasses.Field]:
    env = {f.name: f for f in fields(EnvConfig)}
    out: dict[str, dataclasses.Field] = {}
    for f in fields(DQNConfig):
        if f.name == "env":
            out.update((name, env[name]) for name in RUN_ENV_FIELDS)
        else:
            out[f.name] = f
    return out


def env_kwargs(config: DQNConfig) -> dict[str, Any]:
    """The :class:`~dlmkit.envs.PusherEnv` keyword arguments of a run's envs
    (``PusherEnv(config=config.env_config())`` says the same)."""
    cfg = config.env_config()
    return {name: getattr(cfg, name) for name in EnvConfig.names()}


def band_of(name: str) -> tuple[float, float]:
    """(low, high) of a ``band:LOW:HIGH`` curriculum name.

    Examples
    --------
    >>> band_of("band:0:0.25")
    (0.0, 0.25)
    """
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
