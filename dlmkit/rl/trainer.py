"""The DQN training loop with a curriculum (paper §V, Algorithm 2 lines 25-32).

:func:`train` is one visible loop — act, step, store, learn, report each finished episode to
the curriculum, log — with the plumbing (seeding, logging, checkpoints) in small helpers around
it. A run directory holds::

    config.json        the DQNConfig
    log.csv            one row per episode (see LOG_COLUMNS)
    eval.csv           greedy test evaluations during training (when eval_every > 0)
    checkpoint.pt      the last checkpoint (written atomically), replay in checkpoints/
    policy.pt          the final Q-network
    best_policy.pt     the Q-network of the best test during training (with eval_every)
    summary.json       totals when the run ends
    tb/                TensorBoard scalars (with --tensorboard, if installed)

Resume (``resume=True``) continues from ``checkpoint.pt`` bit-identically to an uninterrupted
run when ``n_envs == 1`` (checkpoints fall on episode boundaries; with several envs the
episodes in flight at a checkpoint are started afresh on resume).
"""

from __future__ import annotations

import contextlib
import csv
import json
import math
import os
import sys
import time
import warnings
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from ..errors import CheckpointError, ConfigError
from ..io import atomic_path
from .config import DQNConfig
from .dqn import DQNAgent, NStepWriter, ReplayBuffer, set_threads

__all__ = [
    "train",
    "TrainResult",
    "LOG_COLUMNS",
    "make_curriculum",
    "episode_budget",
    "load_policy",
]

#: Columns of ``log.csv``; ``success_d<k>`` is the windowed success rate of starts whose total
#: DLM value lies in bin k of ``band_bins`` equal bins.
LOG_COLUMNS = (
    "episode",
    "stage",
    "band_low",
    "band_high",
    "start_difficulty",
    "epsilon",
    "return",
    "success",
    "steps",
    "success_rate",
    "td_loss",
    "mean_q",
    "contact_share",
    "robot_travel",
    "object_travel",
    "env_steps",
    "updates",
    "wall_time",
)
EVAL_COLUMNS = (
    "episode",
    "env_steps",
    "wall_time",
    "successes",
    "total",
    "success_rate",
    "ci_low",
    "ci_high",
)
_CKPT_VERSION = 1
# Budgets of curricula that have none of their own (ADE stops only after its last stage):
# the paper restricted PP1 to 1000 episodes and reports PP2 after 2000.
_BUDGETS = {"PP2": 2000, "PP2Q": 2000}
_DEFAULT_BUDGET = 1000


# -- small helpers around the loop ---------------------------------------------------------------


def make_curriculum(config: DQNConfig):
    """The curriculum named in the config: a preset, or ``band:LOW:HIGH``."""
    from ..curriculum import NoCurriculum, preset
    from .config import _band_of

    if config.curriculum.lower().startswith("band:"):
        band = _band_of(config.curriculum)
        budget = config.episodes or _DEFAULT_BUDGET

        class FixedBand(NoCurriculum):
            """Every episode in one band of the total DLM (for easy settings and tests)."""

            def band(self) -> tuple[float, float]:
                return band

        return FixedBand(episodes=budget, epsilon_period=config.epsilon_episodes)
    return preset(config.curriculum)


def episode_budget(config: DQNConfig, curriculum: Any) -> int:
    """Episodes the run may take: ``config.episodes``, else the curriculum's own length."""
    if config.episodes is not None:
        return config.episodes
    total = getattr(curriculum, "total", None) or getattr(curriculum, "max_episodes", None)
    if total:
        return int(total)
    return _BUDGETS.get(config.curriculum.upper(), _DEFAULT_BUDGET)


def _epsilon(config: DQNConfig, curriculum: Any, episode: int) -> float:
    """ε for an episode starting now (constant within the episode, Algorithm 2 line 25)."""
    from ..curriculum import AdaptiveCurriculum, linear_epsilon

    source = config.epsilon_source
    if source == "auto":
        source = "curriculum" if isinstance(curriculum, AdaptiveCurriculum) else "run"
    if source == "curriculum":
        eps = float(curriculum.exploration())
        start, end = getattr(curriculum, "epsilon", config.epsilon)
    else:
        eps = linear_epsilon(episode, config.epsilon_episodes, *config.epsilon)
        start, end = config.epsilon
    if config.epsilon_fraction < 1 and start != end:
        # The same linear decay, run 1 / fraction times as fast and then held at its end.
        done = min(1.0, (start - eps) / (start - end) / config.epsilon_fraction)
        eps = start + (end - start) * done
    return eps


@dataclass
class _Episode:
    """Running totals of one env's current episode."""

    band: tuple[float, float] = (0.0, 1.0)
    stage: int = 0
    difficulty: float = math.nan
    epsilon: float = 1.0
    ret: float = 0.0
    steps: int = 0
    contacts: int = 0
    success: bool = False
    robot_travel: float = 0.0
    object_travel: float = 0.0


@dataclass
class _Stats:
    """Counters and windows that the log needs and a checkpoint keeps."""

    episode: int = 0
    env_steps: int = 0
    pending: int = 0  # transitions since the last update (updates every train_every)
    wall_time: float = 0.0  # training seconds, summed over resumes, evaluations excluded
    window: deque = field(default_factory=deque)
    band_windows: list = field(default_factory=list)
    loss_sum: float = 0.0
    q_sum: float = 0.0
    loss_n: int = 0
    first_80: dict | None = None  # first evaluation with success rate >= 0.8
    best: dict | None = None  # the evaluation whose policy is in best_policy.pt
    finished: bool = False

    def state(self) -> dict[str, Any]:
        return {
            "episode": self.episode,
            "env_steps": self.env_steps,
            "pending": self.pending,
            "wall_time": self.wall_time,
            "window": [int(v) for v in self.window],
            "band_windows": [[int(v) for v in w] for w in self.band_windows],
            "loss_sum": self.loss_sum,
            "q_sum": self.q_sum,
            "loss_n": self.loss_n,
            "first_80": self.first_80,
            "best": self.best,
            "finished": self.finished,
        }

    def load(self, s: dict[str, Any], window: int) -> None:
        self.episode, self.env_steps, self.pending = s["episode"], s["env_steps"], s["pending"]
        self.wall_time = s["wall_time"]
        self.window = deque(s["window"], maxlen=window)
        self.band_windows = [deque(w, maxlen=window) for w in s["band_windows"]]
        self.loss_sum, self.q_sum, self.loss_n = s["loss_sum"], s["q_sum"], s["loss_n"]
        self.first_80, self.finished = s["first_80"], s["finished"]
        self.best = s.get("best")


class _Log:
    """``log.csv`` (and ``eval.csv``, TensorBoard) written row by row, flushed each time, so a
    kill leaves whole rows; on resume, rows after the checkpoint are dropped first."""

    def __init__(self, out: Path, config: DQNConfig, keep_episodes: int | None):
        bins = config.band_bins
        self.columns = LOG_COLUMNS + tuple(f"success_d{k}" for k in range(bins))
        self.files = []
        self.log = self._open(out / "log.csv", self.columns, keep_episodes)
        self.eval = (
            self._open(out / "eval.csv", EVAL_COLUMNS, keep_episodes) if config.eval_every else None
        )
        self.tb = None
        if config.tensorboard:
            try:
                from torch.utils.tensorboard import SummaryWriter

                self.tb = SummaryWriter(str(out / "tb"), purge_step=keep_episodes)
            except ImportError:
                warnings.warn(
                    "tensorboard is not installed; writing the CSV log only", stacklevel=3
                )

    def _open(self, path: Path, columns: tuple[str, ...], keep: int | None):
        rows: list[list[str]] = []
        if keep is not None and path.exists():
            with open(path, newline="") as fh:
                reader = csv.reader(fh)
                next(reader, None)
                rows = [r for r in reader if r and int(r[0]) <= keep]
        fh = open(path, "w", newline="")  # noqa: SIM115 - closed in close()
        self.files.append(fh)
        writer = csv.writer(fh)
        writer.writerow(columns)
        writer.writerows(rows)
        fh.flush()
        return writer, fh

    def row(self, values: dict[str, Any]) -> None:
        writer, fh = self.log
        writer.writerow([_fmt(values[c]) for c in self.columns])
        fh.flush()
        if self.tb is not None:
            for c in (
                "return",
                "success_rate",
                "td_loss",
                "mean_q",
                "contact_share",
                "epsilon",
                "stage",
            ):
                v = values[c]
                if isinstance(v, (int, float)) and math.isfinite(v):
                    self.tb.add_scalar(f"train/{c}", v, values["episode"])

    def eval_row(self, values: dict[str, Any]) -> None:
        writer, fh = self.eval
        writer.writerow([_fmt(values[c]) for c in EVAL_COLUMNS])
        fh.flush()
        if self.tb is not None:
            self.tb.add_scalar("eval/success_rate", values["success_rate"], values["episode"])

    def close(self) -> None:
        for fh in self.files:
            fh.close()
        if self.tb is not None:
            self.tb.close()


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return str(int(v))
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.6g}"
    return str(v)


class _Checkpoints:
    """Atomic checkpoints: ``checkpoint.pt`` (everything but the replay) is replaced in one
    ``os.replace``; the replay goes to append-only chunk files under ``checkpoints/`` that the
    checkpoint lists, so each checkpoint writes only the transitions added since the last."""

    def __init__(self, out: Path):
        self.path = out / "checkpoint.pt"
        self.dir = out / "checkpoints"
        self.chunks: list[dict[str, Any]] = []  # {"name", "start", "stop"} in order
        self.saved = 0  # replay transitions covered by the chunks

    def save(self, state: dict[str, Any], replay: ReplayBuffer) -> None:
        self.dir.mkdir(exist_ok=True)
        oldest = replay.added - replay.capacity  # transitions before this are overwritten
        start = max(self.saved, oldest)
        if start > self.saved:  # the ring overwrote transitions that no chunk holds
            self.chunks = []
        if replay.added > start:
            name = f"replay-{start:012d}.pt"
            with atomic_path(self.dir / name) as tmp:
                torch.save(replay.chunk(start, replay.added), tmp)
            self.chunks.append({"name": name, "start": start, "stop": replay.added})
        # Chunks wholly overwritten by the ring are no longer needed.
        self.chunks = [c for c in self.chunks if c["stop"] > oldest]
        self.saved = replay.added
        state = {**state, "replay": {"chunks": list(self.chunks), "added": replay.added}}
        with atomic_path(self.path) as tmp:
            torch.save(state, tmp)
        keep = {c["name"] for c in self.chunks}
        for stale in os.listdir(self.dir):
            if stale.startswith("replay-") and stale not in keep:
                with contextlib.suppress(FileNotFoundError):
                    (self.dir / stale).unlink()

    def load(self, replay: ReplayBuffer) -> dict[str, Any]:
        state = _read_checkpoint(self.path)
        for c in state["replay"]["chunks"]:
            try:
                chunk = torch.load(self.dir / c["name"], weights_only=True)
            except (OSError, RuntimeError) as e:
                raise CheckpointError(
                    f"{self.dir / c['name']}: replay chunk missing or unreadable ({e})"
                ) from None
            if len(chunk["obs"]) != c["stop"] - c["start"]:
                raise CheckpointError(
                    f"{self.dir / c['name']}: holds {len(chunk['obs'])} "
                    f"transitions, the checkpoint expects "
                    f"{c['stop'] - c['start']}"
                )
            replay.load_chunk(chunk)
        if replay.added != state["replay"]["added"]:
            raise CheckpointError(
                f"{self.path}: replay holds {replay.added} transitions, the "
                f"checkpoint expects {state['replay']['added']}"
            )
        self.chunks = list(state["replay"]["chunks"])
        self.saved = replay.added
        return state


def _read_checkpoint(path: Path) -> dict[str, Any]:
    if not path.exists():
        raise CheckpointError(
            f"{path}: no checkpoint to resume from; start the run again without --resume"
        )
    try:
        state = torch.load(path, weights_only=False)
    except Exception as e:  # a torn or foreign file: say which, not a traceback
        raise CheckpointError(f"{path}: unreadable checkpoint ({e})") from None
    if not isinstance(state, dict) or state.get("version") != _CKPT_VERSION:
        got = state.get("version") if isinstance(state, dict) else type(state).__name__
        raise CheckpointError(
            f"{path}: checkpoint version {got!r}, this dlmkit reads {_CKPT_VERSION}"
        )
    return state


def _rng_state(g: np.random.Generator) -> dict[str, Any]:
    return g.bit_generator.state


def _set_rng_state(g: np.random.Generator, s: dict[str, Any]) -> None:
    g.bit_generator.state = s


@dataclass
class TrainResult:
    """What a finished (or stopped) run reports."""

    out: Path
    episodes: int
    env_steps: int
    updates: int
    wall_time: float
    success_rate: float
    finished: bool
    first_80: dict | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "out": str(self.out),
            "episodes": self.episodes,
            "env_steps": self.env_steps,
            "updates": self.updates,
            "wall_time": self.wall_time,
            "success_rate": self.success_rate,
            "finished": self.finished,
            "first_80": self.first_80,
        }


def load_policy(path: str | Path, which: str = "final") -> tuple[DQNConfig, Any]:
    """The config and Q-network saved in a run directory: ``which="final"`` is ``policy.pt``
    (for an unfinished run, the last checkpoint); ``"best"`` is ``best_policy.pt``, the policy
    of the best greedy test during training (runs with ``eval_every``).

    Raises
    ------
    CheckpointError
        If neither file exists or the file is unreadable.
    """
    from .dqn import QNetwork

    run = Path(path)
    if which == "best":
        file = run / "best_policy.pt"
        if not file.exists():
            raise CheckpointError(f"{file}: no best policy; train with --eval-every N to keep one")
    elif which != "final":
        raise ConfigError(f"policy: unknown {which!r}; use final or best")
    else:
        file = run / "policy.pt" if (run / "policy.pt").exists() else run / "checkpoint.pt"
    if not file.exists():
        raise CheckpointError(
            f"{run}: no policy.pt or checkpoint.pt; is it a run directory "
            "written by 'dlmkit train'?"
        )
    try:
        state = torch.load(file, weights_only=False)
    except Exception as e:
        raise CheckpointError(f"{file}: unreadable ({e})") from None
    config = DQNConfig.from_dict(state["config"])
    weights = state["q"] if "q" in state else state["agent"]["q"]
    q = QNetwork(state["obs_dim"], state["n_actions"], config.hidden)
    q.load_state_dict(weights)
    q.eval()
    return config, q


# -- the loop ------------------------------------------------------------------------------------


def train(
    config: DQNConfig | None,
    out: str | Path,
    *,
    resume: bool = False,
    episodes: int | None = None,
    changes: dict[str, Any] | None = None,
    env_factory: Callable[[DQNConfig, int], Any] | None = None,
    starts: Any = None,
    curriculum: Any = None,
    callback: Callable[[dict[str, Any]], bool | None] | None = None,
) -> TrainResult:
    """Train a DQN agent with the config's curriculum; write logs and checkpoints to ``out``.

    Parameters
    ----------
    config : DQNConfig or None
        The run's settings; ignored (may be None) on ``resume``, which uses the saved ones.
    out : path
        The run directory (created if needed).
    resume : bool
        Continue from ``out/checkpoint.pt``.
    episodes : int, optional
        On ``resume``, a new episode budget (to extend a finished run).
    changes : dict, optional
        On ``resume``, new values of fields that do not change the learning (progress,
        tensorboard).
    env_factory : callable, optional
        ``env_factory(config, index) -> gymnasium.Env``; default: the pusher env on the
        config's map (:class:`dlmkit.rl.starts.PusherTask`).
    starts : object, optional
        Start poses: ``draw(band, layer, mode, rng) -> reset options`` and
        ``difficulty(options) -> float``. Default: the DLM sampler of the config's map.
    curriculum : Curriculum, optional
        Default: ``preset(config.curriculum)``.
    callback : callable, optional
        Called with each episode's log row; returning False stops the run (after the row is
        logged, before the next episode).

    Returns
    -------
    TrainResult

    Raises
    ------
    NonFiniteLossError
        If the TD loss becomes NaN or infinite (the last checkpoint is left as it was).
    CheckpointError
        On ``resume`` without a usable checkpoint, or a new run in a used directory.
    """
    out = Path(out)
    config, keep = _prepare_dir(config, out, resume, episodes, changes or {})
    set_threads(config.threads)
    if env_factory is None or starts is None:
        from .starts import PusherTask

        task = PusherTask(config)
        env_factory = env_factory or task.env_factory
        starts = starts or task
    curriculum = curriculum if curriculum is not None else make_curriculum(config)
    budget = episode_budget(config, curriculum)

    envs = [env_factory(config, i) for i in range(config.n_envs)]
    obs_dim = int(np.prod(envs[0].observation_space.shape))
    n_actions = int(envs[0].action_space.n)
    agent = DQNAgent(obs_dim, n_actions, config, seed=config.seed)
    replay = ReplayBuffer(obs_dim, config.buffer_size, n_actions=n_actions)
    writers = None  # one n-step writer per env (n_step > 1); at 1 each step is stored as is
    if config.n_step > 1:
        writers = [NStepWriter(config.n_step, config.gamma) for _ in range(config.n_envs)]
    # One generator per purpose, so that e.g. evaluation never shifts the training streams.
    act_rng = np.random.default_rng([config.seed, 1])
    start_rng = np.random.default_rng([config.seed, 2])
    stats = _Stats(
        window=deque(maxlen=config.log_window),
        band_windows=[deque(maxlen=config.log_window) for _ in range(config.band_bins)],
    )
    ckpt = _Checkpoints(out)
    if resume:
        state = ckpt.load(replay)
        agent.load_state_dict(state["agent"])
        curriculum.load_state_dict(state["curriculum"])
        stats.load(state["stats"], config.log_window)
        _set_rng_state(act_rng, state["rng"]["act"])
        _set_rng_state(start_rng, state["rng"]["start"])
        torch.set_rng_state(state["rng"]["torch"])
        for env, s in zip(envs, state["rng"]["envs"], strict=True):
            env.unwrapped.np_random = np.random.Generator(np.random.PCG64())
            _set_rng_state(env.unwrapped.np_random, s)
        stats.finished = stats.finished and stats.episode >= budget
    else:
        torch.manual_seed(config.seed)
    log = _Log(out, config, keep)
    evaluator = _Evaluator(config, env_factory, starts) if config.eval_every else None

    def snapshot() -> dict[str, Any]:
        agent.invalidate_cache()  # the cache is not saved; see DQNAgent.invalidate_cache
        return {
            "version": _CKPT_VERSION,
            "config": config.to_dict(),
            "obs_dim": obs_dim,
            "n_actions": n_actions,
            "agent": agent.state_dict(),
            "curriculum": curriculum.state_dict(),
            "stats": stats.state(),
            "rng": {
                "act": _rng_state(act_rng),
                "start": _rng_state(start_rng),
                "torch": torch.get_rng_state(),
                "envs": [_rng_state(env.unwrapped.np_random) for env in envs],
            },
        }

    def begin(i: int, seed: int | None = None) -> np.ndarray:
        """Start env i's next episode in the curriculum's band."""
        band = tuple(float(b) for b in curriculum.band())
        options = starts.draw(band, curriculum.layer, curriculum.mode, start_rng)
        running[i] = _Episode(
            band=band,
            stage=int(curriculum.stage),
            difficulty=starts.difficulty(options),
            epsilon=_epsilon(config, curriculum, stats.episode),
        )
        o, _ = envs[i].reset(seed=seed, options=options)
        return np.asarray(o, np.float32).reshape(obs_dim)

    running: list[_Episode] = [_Episode() for _ in envs]
    obs = np.zeros((len(envs), obs_dim), np.float32)
    next_obs = np.zeros_like(obs)
    eps = np.zeros(len(envs))
    if not stats.finished:
        for i in range(len(envs)):
            # A fresh run seeds each env once; a resumed one has their streams back already.
            obs[i] = begin(i, seed=None if resume else config.seed * 1000 + i)
            eps[i] = running[i].epsilon

    bar = _progress(config, budget, stats.episode)
    t0 = time.perf_counter() - stats.wall_time
    stop = stats.finished or stats.episode >= budget or curriculum.done
    try:
        while not stop:
            # act
            actions = agent.act(obs, eps, act_rng)
            # step and store
            ended = []
            for i, env in enumerate(envs):
                o, reward, terminated, truncated, info = env.step(int(actions[i]))
                next_obs[i] = o
                if writers is None:
                    replay.add(obs[i], actions[i], reward, next_obs[i], terminated)
                else:
                    ended_now = terminated or truncated
                    writers[i].push(
                        replay, obs[i], actions[i], reward, next_obs[i], terminated, ended_now
                    )
                ep = running[i]
                ep.ret += reward
                ep.steps += 1
                ep.contacts += bool(info.get("collision", False))
                if terminated or truncated:
                    ep.success = bool(terminated) and bool(info.get("is_success", False))
                    ep.robot_travel = float(info.get("robot_travel", math.nan))
                    ep.object_travel = float(info.get("object_travel", math.nan))
                    ended.append(i)
            stats.env_steps += len(envs)
            # learn: one update per train_every stored transitions, once enough are stored
            if len(replay) >= config.learning_starts:
                stats.pending += len(envs)
                while stats.pending >= config.train_every:
                    stats.pending -= config.train_every
                    loss, q = agent.update(replay)
                    stats.loss_sum += loss
                    stats.q_sum += q
                    stats.loss_n += 1
                    if (
                        config.target_unit == "updates"
                        and agent.updates % config.target_period == 0
                    ):
                        agent.sync_target()
            obs, next_obs = next_obs, obs
            # report each finished episode to the curriculum, log, and start the next one
            for i in ended:
                ep = running[i]
                curriculum.update(ep.success, ep.band)
                stats.episode += 1
                stats.wall_time = time.perf_counter() - t0
                row = _record(stats, ep, agent, config)
                log.row(row)
                if config.target_unit == "episodes" and stats.episode % config.target_period == 0:
                    agent.sync_target()
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix(
                        stage=ep.stage,
                        band=f"{ep.band[0]:.2f}-{ep.band[1]:.2f}",
                        success=f"{row['success_rate']:.2f}",
                        refresh=False,
                    )
                stop = stats.episode >= budget or curriculum.done
                if evaluator is not None and (stats.episode % config.eval_every == 0 or stop):
                    t_eval = time.perf_counter()
                    result = evaluator.run(agent.q, stats.episode)
                    t0 += time.perf_counter() - t_eval  # evaluation time is not training time
                    result.update(
                        episode=stats.episode, env_steps=stats.env_steps, wall_time=stats.wall_time
                    )
                    log.eval_row(result)
                    mark = {
                        k: result[k] for k in ("episode", "env_steps", "wall_time", "success_rate")
                    }
                    if stats.first_80 is None and result["success_rate"] >= 0.8:
                        stats.first_80 = mark
                    # DQN's greedy policy rises and falls: keep the best one tested so far.
                    if stats.best is None or result["success_rate"] > stats.best["success_rate"]:
                        stats.best = mark
                        _save_policy(out, config, agent, obs_dim, n_actions, "best_policy.pt")
                if callback is not None and callback(row) is False:
                    stop = True
                if stop:
                    break
                # Checkpoint before the next start is drawn, so a resume draws the same one.
                if stats.episode % config.checkpoint_every == 0:
                    ckpt.save(snapshot(), replay)
                obs[i] = begin(i)
                eps[i] = running[i].epsilon
        stats.wall_time = time.perf_counter() - t0
        stats.finished = stats.episode >= budget or curriculum.done
        ckpt.save(snapshot(), replay)
        if stats.finished:
            _save_policy(out, config, agent, obs_dim, n_actions)
    finally:
        log.close()
        if bar is not None:
            bar.close()
        for env in envs:
            env.close()
    result = TrainResult(
        out=out,
        episodes=stats.episode,
        env_steps=stats.env_steps,
        updates=agent.updates,
        wall_time=stats.wall_time,
        success_rate=_rate(stats.window, config.log_window),
        finished=stats.finished,
        first_80=stats.first_80,
    )
    with atomic_path(out / "summary.json") as tmp:
        tmp.write_text(json.dumps(result.to_dict(), indent=2) + "\n")
    return result


def _record(stats: _Stats, ep: _Episode, agent: DQNAgent, config: DQNConfig) -> dict[str, Any]:
    """The episode's log row; updates the success windows and clears the loss totals."""
    stats.window.append(ep.success)
    bins = config.band_bins
    if math.isfinite(ep.difficulty):
        k = min(int(ep.difficulty * bins), bins - 1)
        stats.band_windows[k].append(ep.success)
    row = {
        "episode": stats.episode,
        "stage": ep.stage,
        "band_low": ep.band[0],
        "band_high": ep.band[1],
        "start_difficulty": ep.difficulty,
        "epsilon": ep.epsilon,
        "return": ep.ret,
        "success": ep.success,
        "steps": ep.steps,
        "success_rate": _rate(stats.window, config.log_window),
        "td_loss": stats.loss_sum / stats.loss_n if stats.loss_n else math.nan,
        "mean_q": stats.q_sum / stats.loss_n if stats.loss_n else math.nan,
        "contact_share": ep.contacts / max(ep.steps, 1),
        "robot_travel": ep.robot_travel,
        "object_travel": ep.object_travel,
        "env_steps": stats.env_steps,
        "updates": agent.updates,
        "wall_time": stats.wall_time,
    }
    for k, w in enumerate(stats.band_windows):
        row[f"success_d{k}"] = sum(w) / len(w) if w else math.nan
    stats.loss_sum = stats.q_sum = 0.0
    stats.loss_n = 0
    return row


def _rate(window: deque, size: int) -> float:
    """Mean of the window (over the outcomes seen so far while it is not yet full)."""
    return sum(window) / len(window) if window else 0.0


class _Evaluator:
    """Greedy test episodes during training, on envs and a start stream of their own."""

    def __init__(self, config: DQNConfig, env_factory: Callable, starts: Any):
        from .evaluation import run_episodes

        self.config, self.starts = config, starts
        self.env = env_factory(config, 10_000)
        self._run = run_episodes

    def run(self, q: Any, episode: int) -> dict[str, Any]:
        # The same test starts at every evaluation, so successive rates are comparable.
        res = self._run(
            q,
            self.env,
            self.starts,
            self.config.eval_episodes,
            seed=self.config.seed + 100_003,
            band=tuple(self.config.eval_band),
        )
        return {k: res[k] for k in ("successes", "total", "success_rate", "ci_low", "ci_high")}


def _save_policy(
    out: Path,
    config: DQNConfig,
    agent: DQNAgent,
    obs_dim: int,
    n_actions: int,
    name: str = "policy.pt",
) -> None:
    with atomic_path(out / name) as tmp:
        torch.save(
            {
                "config": config.to_dict(),
                "obs_dim": obs_dim,
                "n_actions": n_actions,
                "q": agent.q.state_dict(),
            },
            tmp,
        )


#: Fields that a resumed run may change: they do not touch what is learnt.
RESUME_CHANGES = ("episodes", "progress", "tensorboard")


def _prepare_dir(
    config: DQNConfig | None, out: Path, resume: bool, episodes: int | None, changes: dict[str, Any]
) -> tuple[DQNConfig, int | None]:
    """Create or check the run directory; on resume, the saved config and its episode count."""
    cfg_path = out / "config.json"
    if resume:
        if not cfg_path.exists():
            raise CheckpointError(
                f"{out}: not a run directory (no config.json); start it without --resume"
            )
        saved = DQNConfig.load(cfg_path)
        changes = dict(changes)
        if episodes is not None:
            changes["episodes"] = episodes
        bad = sorted(k for k in changes if k not in RESUME_CHANGES)
        if bad:
            raise ConfigError(
                f"--resume: cannot change {', '.join(bad)} of a run (only "
                f"{', '.join(RESUME_CHANGES)}); start a new run instead"
            )
        new = saved.replace(**changes)
        if new != saved:
            saved = new
            saved.save(cfg_path)
        keep = int(_read_checkpoint(out / "checkpoint.pt")["stats"]["episode"])
        return saved, keep
    if config is None:
        raise ConfigError("train: a config is needed to start a new run")
    if cfg_path.exists() or (out / "checkpoint.pt").exists():
        raise CheckpointError(
            f"{out}: already holds a run; use --resume to continue it or choose another --out"
        )
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ConfigError(f"--out {out}: cannot create the run directory ({e})") from None
    config.save(cfg_path)
    return config, None


def _progress(config: DQNConfig, budget: int, initial: int):
    if not config.progress:
        return None
    from tqdm import tqdm

    return tqdm(
        total=budget,
        initial=initial,
        unit="ep",
        dynamic_ncols=True,
        mininterval=1.0 if sys.stderr.isatty() else 30.0,
        file=sys.stderr,
    )
