"""What a training run records: the running totals of each episode, the counters a
checkpoint keeps, and ``log.csv`` / ``eval.csv`` (and TensorBoard) written row by row."""

from __future__ import annotations

import csv
import dataclasses
import math
import warnings
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .config import DQNConfig

__all__ = ["LOG_COLUMNS", "EVAL_COLUMNS", "Episode", "Stats", "RunLog", "episode_row", "rate"]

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


@dataclass
class Episode:
    """Running totals of one env's current episode, and what replays it: the env's reset
    (its stream's state before the reset, the seed and the options) and the actions so far."""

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
    map: str = ""
    map_index: int | None = None  # where the curriculum chose the map
    rng: dict | None = None
    seed: int | None = None
    options: dict | None = None
    actions: list = field(default_factory=list)

    def state(self) -> dict[str, Any]:
        """Plain data (a checkpoint is read back as data only)."""
        return _plain({**dataclasses.asdict(self), "band": list(self.band)})

    @classmethod
    def from_state(cls, s: dict[str, Any]) -> Episode:
        return cls(**{**s, "band": tuple(s["band"]), "actions": list(s["actions"])})


@dataclass
class Stats:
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


class RunLog:
    """``log.csv`` (and ``eval.csv``, TensorBoard) written row by row, flushed each time, so a
    kill leaves whole rows; on resume, rows after the checkpoint are dropped first."""

    def __init__(self, out: Path, config: DQNConfig, keep_episodes: int | None):
        bins = config.band_bins
        self.columns = LOG_COLUMNS + tuple(f"success_d{k}" for k in range(bins))
        if config.maps:  # many maps: which one each episode played
            self.columns += ("map",)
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


def _plain(x: Any) -> Any:
    """NumPy scalars and arrays (e.g. in a start source's reset options) as Python values."""
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return type(x)(_plain(v) for v in x)
    if isinstance(x, (np.generic, np.ndarray)):
        return x.tolist()
    return x


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return str(int(v))
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.6g}"
    return str(v)


def episode_row(stats: Stats, ep: Episode, updates: int, config: DQNConfig) -> dict[str, Any]:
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
        "success_rate": rate(stats.window, config.log_window),
        "td_loss": stats.loss_sum / stats.loss_n if stats.loss_n else math.nan,
        "mean_q": stats.q_sum / stats.loss_n if stats.loss_n else math.nan,
        "contact_share": ep.contacts / max(ep.steps, 1),
        "robot_travel": ep.robot_travel,
        "object_travel": ep.object_travel,
        "env_steps": stats.env_steps,
        "updates": updates,
        "wall_time": stats.wall_time,
        "map": ep.map,
    }
    for k, w in enumerate(stats.band_windows):
        row[f"success_d{k}"] = sum(w) / len(w) if w else math.nan
    stats.loss_sum = stats.q_sum = 0.0
    stats.loss_n = 0
    return row


def rate(window: deque, size: int) -> float:
    """Mean of the window (over the outcomes seen so far while it is not yet full)."""
    return sum(window) / len(window) if window else 0.0
