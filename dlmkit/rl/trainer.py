"""The DQN training loop with a curriculum (paper §V, Algorithm 2 lines 25-32).

:func:`train` is one visible loop — act, step and store, learn, report each finished episode
to the curriculum and the log — with the plumbing in modules of its own: the run directory and
checkpoints (:mod:`~dlmkit.rl.checkpoint`), the log (:mod:`~dlmkit.rl.runlog`), the curriculum,
budget and ε (:mod:`~dlmkit.rl.schedule`). A run directory holds::

    config.json        the DQNConfig
    log.csv            one row per episode (see LOG_COLUMNS)
    eval.csv           greedy test evaluations during training (when eval_every > 0)
    checkpoint.pt      the last checkpoint (written atomically), replay in checkpoints/
    policy.pt          the final Q-network
    best_policy.pt     the Q-network of the best test during training (with eval_every)
    summary.json       totals when the run ends
    tb/                TensorBoard scalars (with --tensorboard, if installed)

Resume (``resume=True``) continues from ``checkpoint.pt`` bit-identically to the run that was
not stopped, for any ``n_envs``: a checkpoint holds every stream and counter, the target
cache, and each episode in progress as its reset and its actions so far, which a resumed
run replays in a fresh env (an episode depends on its start and its actions only). With an
env of your own this holds when its episodes do too; a replay that ends elsewhere is warned
about.
"""

from __future__ import annotations

import json
import math
import sys
import time
import warnings
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import torch

from ..curriculum import Curriculum
from ..io import atomic_path
from .checkpoint import (
    CKPT_VERSION,
    Checkpoints,
    prepare_run_dir,
    rng_state,
    save_policy,
    set_rng_state,
)
from .config import DQNConfig
from .dqn import DQNAgent, set_threads
from .replay import NStepWriter, ReplayBuffer
from .runlog import LOG_COLUMNS, Episode, RunLog, Stats, episode_row, rate
from .schedule import episode_budget, epsilon_at, make_curriculum

__all__ = ["train", "TrainResult", "LOG_COLUMNS", "StartSource", "EnvFactory"]


class StartSource(Protocol):
    """Where episodes start: reset options for a band, and the difficulty of a start."""

    def draw(
        self, band: tuple[float, float], layer: str, mode: str, rng: np.random.Generator
    ) -> dict[str, Any]:
        """Reset options (e.g. ``object_pose``, ``robot_pose``) with a start in ``band``."""
        ...

    def difficulty(self, options: Mapping[str, Any]) -> float:
        """The total-DLM value of a start (for success per band; NaN if unknown)."""
        ...


#: ``env_factory(config, index) -> gymnasium.Env`` whose ``reset`` takes a start's options.
EnvFactory = Callable[[DQNConfig, int], Any]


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


def train(
    config: DQNConfig | None,
    out: str | Path,
    *,
    resume: bool = False,
    episodes: int | None = None,
    changes: dict[str, Any] | None = None,
    env_factory: EnvFactory | None = None,
    starts: StartSource | None = None,
    curriculum: Curriculum | None = None,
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
        On ``resume``, new values of fields that do not change the learning: the budget
        ``env_steps`` (to extend a run), ``progress``, ``tensorboard``.
    env_factory : EnvFactory, optional
        Default: the pusher env on the config's map (:class:`dlmkit.rl.starts.PusherTask`).
    starts : StartSource, optional
        Default: the task source of the config's map (:class:`dlmkit.task.OneMap`, the one
        the env's ``reset`` and the curriculum wrapper use).
    curriculum : Curriculum, optional
        Default: the config's preset (:func:`dlmkit.rl.schedule.make_curriculum`).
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
    config, keep = prepare_run_dir(config, out, resume, episodes, changes or {})
    resume = resume and (out / "checkpoint.pt").exists()  # else it starts again from zero
    set_threads(config.threads)
    run = _Run(config, out, env_factory, starts, curriculum, resume)
    if not resume:
        config.save(out / "config.json")  # the run could start: now it is one
    log = RunLog(out, config, keep)
    evaluator = _Evaluator(config, out, run) if config.eval_every else None
    bar = _progress(config, run)
    stats, t0 = run.stats, time.perf_counter() - run.stats.wall_time
    # episodes that had ended, not yet reported, when the resumed run was stopped
    ended, stop = ([] if run.over() else run.pending), False
    try:
        while not stop:
            if not ended:
                if run.over():
                    break
                actions = run.agent.act(run.obs, run.eps, run.act_rng)  # act
                ended = run.step(actions)  # step and store
                run.learn()  # learn
            for i in ended:  # report each finished episode, then start the next one
                row = run.end_episode(i, time.perf_counter() - t0)
                log.row(row)
                _show(bar, row, config.env_steps is not None)
                stop = run.over()
                if evaluator is not None and (stats.episode % config.eval_every == 0 or stop):
                    t_eval = time.perf_counter()
                    log.eval_row(evaluator.run(stats))
                    t0 += time.perf_counter() - t_eval  # evaluation time is not training time
                if callback is not None and callback(row) is False:
                    stop = True
                if stop:
                    break
                # Checkpoint before the next start is drawn, so a resume draws the same one.
                if stats.episode % config.checkpoint_every == 0:
                    run.ckpt.save(run.snapshot(), run.replay)
                run.begin(i)
            ended = []
        stats.wall_time = time.perf_counter() - t0
        stats.finished = run.over()
        run.ckpt.save(run.snapshot(), run.replay)
        if stats.finished:
            save_policy(out / "policy.pt", config, run.agent.q, run.obs_dim, run.n_actions)
    finally:
        log.close()
        if bar is not None:
            bar.close()
        run.close()
    return _finish(out, run)


class _Run:
    """Everything a run holds between steps: envs, agent, replay, curriculum, streams, counters.

    One generator per purpose, so that e.g. evaluation never shifts the training streams.
    """

    def __init__(self, config, out, env_factory, starts, curriculum, resume: bool):
        self.config = config
        if env_factory is None or starts is None:
            from .starts import task_of

            task = task_of(config)
            env_factory = env_factory or task.env_factory
            starts = starts or task
        self.env_factory, self.starts = env_factory, starts
        self.curriculum = curriculum if curriculum is not None else make_curriculum(config)
        bind = getattr(self.curriculum, "bind_groups", None)  # a curriculum over families
        groups = getattr(starts, "map_groups", None)  # many maps; one map: one group, unbound
        if bind is not None and groups is not None and self.curriculum.episode == 0:
            bind(groups)
        self.budget = episode_budget(config, self.curriculum)
        self.envs = [env_factory(config, i) for i in range(config.n_envs)]
        self.obs_dim = int(np.prod(self.envs[0].observation_space.shape))
        self.n_actions = int(self.envs[0].action_space.n)
        self.agent = DQNAgent(self.obs_dim, self.n_actions, config, seed=config.seed)
        self.replay = ReplayBuffer(self.obs_dim, config.buffer_size)
        # one n-step writer per env (n_step > 1); at 1 each step is stored as it is
        self.writers = None
        if config.n_step > 1:
            self.writers = [NStepWriter(config.n_step, config.gamma) for _ in self.envs]
        self.act_rng = np.random.default_rng([config.seed, 1])
        self.start_rng = np.random.default_rng([config.seed, 2])
        self.stats = Stats(
            window=deque(maxlen=config.log_window),
            band_windows=[deque(maxlen=config.log_window) for _ in range(config.band_bins)],
        )
        self.ckpt = Checkpoints(out)
        self.running: list[Episode | None] = [None] * len(self.envs)  # None: between episodes
        self.pending: list[int] = []  # envs whose episode ended, not yet reported (resume)
        self.obs = np.zeros((len(self.envs), self.obs_dim), np.float32)
        self.next_obs = np.zeros_like(self.obs)
        self.eps = np.zeros(len(self.envs))
        if resume:
            self._restore(self.ckpt.load(self.replay))
        else:
            torch.manual_seed(config.seed)
        if not self.stats.finished:
            for i, ep in enumerate(self.running):
                # A fresh run seeds each env once; a resumed one has their streams back already.
                if ep is None:
                    self.begin(i, seed=None if resume else config.seed * 1000 + i)

    def over(self) -> bool:
        return self.stats.finished or self._budget_spent()

    def _budget_spent(self) -> bool:
        """The episode or env-step budget is spent, or the curriculum has ended."""
        limit, stats = self.config.env_steps, self.stats
        if limit is not None and stats.env_steps >= limit:
            return True
        return stats.episode >= self.budget or self.curriculum.done

    def begin(self, i: int, seed: int | None = None) -> None:
        """Start env i's next episode in the curriculum's band."""
        c, env = self.curriculum, self.envs[i]
        choose = getattr(c, "next_map", None)  # a curriculum over maps picks the map too
        map_index = None if choose is None else int(choose(getattr(self.starts, "n_maps", 1)))
        band = tuple(float(b) for b in c.band())
        on = {} if map_index is None else {"map_index": map_index}
        options = self.starts.draw(band, c.layer, c.mode, self.start_rng, **on)
        ep = Episode(
            band=band,
            stage=int(c.stage),
            difficulty=self.starts.difficulty(options),
            epsilon=epsilon_at(self.config, c, self.stats.episode),
            map=getattr(options.get("map"), "name", ""),
            map_index=map_index if "map" not in options else self.starts.number(options),
            rng=rng_state(env.unwrapped.np_random),
            seed=seed,
            options=options,
        )
        self.running[i] = ep
        o, _ = env.reset(seed=seed, options=options)
        self.obs[i] = np.asarray(o, np.float32).reshape(self.obs_dim)
        self.eps[i] = ep.epsilon

    def step(self, actions: np.ndarray) -> list[int]:
        """Step every env, store the transitions; the envs whose episode ended."""
        ended = []
        for i, env in enumerate(self.envs):
            o, reward, terminated, truncated, info = env.step(int(actions[i]))
            self.next_obs[i] = o
            if self.writers is None:
                self.replay.add(self.obs[i], actions[i], reward, self.next_obs[i], terminated)
            else:
                self.writers[i].push(
                    self.replay,
                    self.obs[i],
                    actions[i],
                    reward,
                    self.next_obs[i],
                    terminated,
                    terminated or truncated,
                )
            ep = self.running[i]
            ep.actions.append(int(actions[i]))
            ep.ret += reward
            ep.steps += 1
            ep.contacts += bool(info.get("collision", False))
            if terminated or truncated:
                ep.success = bool(terminated) and bool(info.get("is_success", False))
                ep.robot_travel = float(info.get("robot_travel", math.nan))
                ep.object_travel = float(info.get("object_travel", math.nan))
                ended.append(i)
        self.stats.env_steps += len(self.envs)
        self.obs, self.next_obs = self.next_obs, self.obs
        return ended

    def learn(self) -> None:
        """One update per ``train_every`` stored transitions, once enough are stored."""
        cfg, stats, agent = self.config, self.stats, self.agent
        if len(self.replay) < cfg.learning_starts:
            return
        stats.pending += len(self.envs)
        while stats.pending >= cfg.train_every:
            stats.pending -= cfg.train_every
            loss, q = agent.update(self.replay)
            stats.loss_sum += loss
            stats.q_sum += q
            stats.loss_n += 1
            if cfg.target_unit == "updates" and agent.updates % cfg.target_period == 0:
                agent.sync_target()

    def end_episode(self, i: int, wall_time: float) -> dict[str, Any]:
        """Report env i's finished episode to the curriculum; its log row."""
        ep, stats, cfg = self.running[i], self.stats, self.config
        self.running[i] = None
        if hasattr(self.curriculum, "next_map"):  # a curriculum over maps: the map played
            self.curriculum.update(ep.success, ep.band, map_index=ep.map_index)
        else:
            self.curriculum.update(ep.success, ep.band)
        stats.episode += 1
        stats.wall_time = wall_time
        row = episode_row(stats, ep, self.agent.updates, cfg)
        if cfg.target_unit == "episodes" and stats.episode % cfg.target_period == 0:
            self.agent.sync_target()
        return row

    def snapshot(self) -> dict[str, Any]:
        return {
            "version": CKPT_VERSION,
            "config": self.config.to_dict(),
            "obs_dim": self.obs_dim,
            "n_actions": self.n_actions,
            "agent": self.agent.state_dict(),
            "curriculum": self.curriculum.state_dict(),
            "stats": self.stats.state(),
            # the episodes in progress, replayed on resume, and what they have not yet stored
            "episodes": [None if ep is None else ep.state() for ep in self.running],
            "obs": torch.from_numpy(self.obs.copy()),
            "writers": None if self.writers is None else [w.state() for w in self.writers],
            "rng": {
                "act": rng_state(self.act_rng),
                "start": rng_state(self.start_rng),
                "torch": torch.get_rng_state(),
                "envs": [rng_state(env.unwrapped.np_random) for env in self.envs],
            },
        }

    def _restore(self, state: dict[str, Any]) -> None:
        self.agent.load_state_dict(state["agent"])
        self.curriculum.load_state_dict(state["curriculum"])
        self.stats.load(state["stats"], self.config.log_window)
        set_rng_state(self.act_rng, state["rng"]["act"])
        set_rng_state(self.start_rng, state["rng"]["start"])
        torch.set_rng_state(state["rng"]["torch"])
        for i, s in enumerate(state.get("episodes") or []):  # older checkpoints: none
            if s is not None:
                self._replay(i, Episode.from_state(s), state["obs"][i].numpy())
        if self.writers is not None and state.get("writers") is not None:
            for w, s in zip(self.writers, state["writers"], strict=True):
                w.load_state(s)
        for env, s in zip(self.envs, state["rng"]["envs"], strict=True):
            _set_env_rng(env, s)
        # an extended budget reopens a finished run
        self.stats.finished = self.stats.finished and self._budget_spent()

    def _replay(self, i: int, ep: Episode, obs: np.ndarray) -> None:
        """Bring env i back to where its episode stood: the same reset, the same actions."""
        env = self.envs[i]
        _set_env_rng(env, ep.rng)
        options = ep.options
        if options is not None and isinstance(options.get("map"), Mapping):  # saved as data
            options = {**options, "map": self.starts.map_of(ep.map_index, options["map"])}
        o, _ = env.reset(seed=ep.seed, options=options)
        ended = False
        for a in ep.actions:
            o, _, terminated, truncated, _ = env.step(a)
            ended = bool(terminated or truncated)
        self.obs[i] = np.asarray(o, np.float32).reshape(self.obs_dim)
        self.eps[i], self.running[i] = ep.epsilon, ep
        if not np.array_equal(self.obs[i], obs):
            warnings.warn(
                f"resume: env {i} did not replay its episode in progress to the same "
                "observation; the run goes on from the replayed state, but not bit-identically "
                "(the env's episodes depend on more than their reset and actions)",
                stacklevel=4,
            )
        if ended:
            self.pending.append(i)

    def close(self) -> None:
        for env in self.envs:
            env.close()


class _Evaluator:
    """Greedy test episodes during training, on an env and a start stream of their own; keeps
    the best policy tested so far (DQN's greedy policy rises and falls)."""

    def __init__(self, config: DQNConfig, out: Path, run: _Run):
        from .evaluation import run_episodes

        self.config, self.out, self.run_ = config, out, run
        self.env = run.env_factory(config, 10_000)
        self._episodes = run_episodes

    def run(self, stats: Stats) -> dict[str, Any]:
        """Test the current policy; the eval.csv row."""
        cfg, r = self.config, self.run_
        # The same test starts at every evaluation, so successive rates are comparable.
        res = self._episodes(
            r.agent.q,
            self.env,
            r.starts,
            cfg.eval_episodes,
            seed=cfg.seed + 100_003,
            band=tuple(cfg.eval_band),
        )
        row = {k: res[k] for k in ("successes", "total", "success_rate", "ci_low", "ci_high")}
        row.update(episode=stats.episode, env_steps=stats.env_steps, wall_time=stats.wall_time)
        mark = {k: row[k] for k in ("episode", "env_steps", "wall_time", "success_rate")}
        if stats.first_80 is None and row["success_rate"] >= 0.8:
            stats.first_80 = mark
        if stats.best is None or row["success_rate"] > stats.best["success_rate"]:
            stats.best = mark
            save_policy(self.out / "best_policy.pt", cfg, r.agent.q, r.obs_dim, r.n_actions)
        return row


def _finish(out: Path, run: _Run) -> TrainResult:
    stats = run.stats
    result = TrainResult(
        out=out,
        episodes=stats.episode,
        env_steps=stats.env_steps,
        updates=run.agent.updates,
        wall_time=stats.wall_time,
        success_rate=rate(stats.window, run.config.log_window),
        finished=stats.finished,
        first_80=stats.first_80,
    )
    with atomic_path(out / "summary.json") as tmp:
        tmp.write_text(json.dumps(result.to_dict(), indent=2) + "\n")
    return result


def _set_env_rng(env, state: dict[str, Any]) -> None:
    env.unwrapped.np_random = np.random.Generator(np.random.PCG64())
    set_rng_state(env.unwrapped.np_random, state)


def _show(bar, row: dict[str, Any], by_steps: bool) -> None:
    if bar is not None:
        bar.update(row["env_steps"] - bar.n if by_steps else 1)
        bar.set_postfix(
            stage=row["stage"],
            band=f"{row['band_low']:.2f}-{row['band_high']:.2f}",
            success=f"{row['success_rate']:.2f}",
            refresh=False,
        )


def _progress(config: DQNConfig, run: _Run):
    """A progress bar in episodes, or in env steps where an env-step budget is set."""
    if not config.progress:
        return None
    from tqdm import tqdm

    by_steps = config.env_steps is not None
    return tqdm(
        total=config.env_steps if by_steps else run.budget,
        initial=run.stats.env_steps if by_steps else run.stats.episode,
        unit="step" if by_steps else "ep",
        dynamic_ncols=True,
        mininterval=1.0 if sys.stderr.isatty() else 30.0,
        file=sys.stderr,
    )
