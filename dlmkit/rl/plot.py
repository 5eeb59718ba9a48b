"""Learning curves in the style of the paper's Fig. 6: average reward per episode, and the
windowed success rate, against the training episode."""

from __future__ import annotations

import csv
import json
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from ..errors import CheckpointError
from ..io import atomic_path

__all__ = ["plot_runs", "read_log"]


#: Columns of ``log.csv`` that hold text: the episode's map of a many-maps run.
TEXT_COLUMNS = ("map",)


def read_log(run: str | Path) -> dict[str, np.ndarray]:
    """The numeric columns of a run's ``log.csv`` as float arrays (empty cells are NaN); the
    text columns (:data:`TEXT_COLUMNS`: a many-maps run's ``map``) are left out.

    Raises
    ------
    CheckpointError
        If the run has no log.
    """
    path = Path(run) / "log.csv"
    try:
        with open(path, newline="") as fh:
            rows = list(csv.DictReader(fh))
    except OSError:
        raise CheckpointError(
            f"{path}: no training log; is {run} a run directory of 'dlmkit train'?"
        ) from None
    except (UnicodeDecodeError, csv.Error) as e:
        raise CheckpointError(f"{path}: not a training log ({str(e)[:80]})") from None
    if not rows:
        raise CheckpointError(f"{path}: the log has no episodes yet")
    missing = [c for c in ("episode", "return", "success_rate") if c not in rows[0]]
    if missing:
        raise CheckpointError(
            f"{path}: not a dlmkit training log (no {', '.join(missing)} column); is {run} a "
            "run directory of 'dlmkit train'?"
        )
    try:
        return {
            k: np.array([float(r[k]) if r[k] != "" else np.nan for r in rows])
            for k in rows[0]
            if k not in TEXT_COLUMNS
        }
    except (TypeError, ValueError) as e:
        raise CheckpointError(f"{path}: a value is not a number ({str(e)[:80]})") from None


def _moving_mean(x: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean over up to ``window`` episodes (shorter at the start)."""
    c = np.cumsum(np.insert(x, 0, 0.0))
    n = np.arange(1, len(x) + 1)
    lo = np.maximum(0, n - window)
    return (c[n] - c[lo]) / (n - lo)


def _label(run: Path) -> tuple[str, str]:
    """(curriculum, group label) from the run's config."""
    try:
        cfg = json.loads((run / "config.json").read_text())
        return str(cfg.get("curriculum")), f"{cfg.get('curriculum')} ({cfg.get('setting')})"
    except (OSError, ValueError):
        return run.name, run.name


def plot_runs(
    runs: Sequence[str | Path],
    out: str | Path,
    *,
    window: int = 30,
    group: bool = False,
    panels: Mapping[str, Sequence[str]] | None = None,
) -> Path:
    """Plot the average reward and the success rate of training runs, one PNG.

    Parameters
    ----------
    runs : sequence of path
        Run directories.
    out : path
        PNG file to write.
    window : int
        Episodes in the moving average of the reward and of the success rate.
    group : bool
        Average runs of the same curriculum and setting (the seeds), shading their range.
    panels : mapping of str to sequence of str, optional
        One row of plots per entry, titled by its key, drawing the runs whose curriculum is
        in its value (the paper's Fig. 6 has one per region partition); default: one row of
        every run.

    Returns
    -------
    Path
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    curves: dict[str, tuple[str, list[dict[str, np.ndarray]]]] = {}
    for r in runs:
        r = Path(r)
        log = read_log(r)
        curriculum, g = _label(r)
        # Without grouping every run is its own curve, named by its directory.
        curves.setdefault(g if group else r.name, (curriculum, []))[1].append(log)
    rows = dict(panels) if panels else {"": None}
    fig, axes = plt.subplots(
        len(rows), 2, figsize=(11, 4 * len(rows)), squeeze=False, constrained_layout=True
    )
    for (title, members), (ax_r, ax_s) in zip(rows.items(), axes, strict=True):
        shown = [(k, c) for k, (c, _) in curves.items() if members is None or c in members]
        if members is not None:  # in the panel's order
            shown.sort(key=lambda kc: list(members).index(kc[1]))
        chosen = {k: curves[k][1] for k, _ in shown}
        if len(chosen) > 10:  # more curves than the default colour cycle
            for ax in (ax_r, ax_s):
                ax.set_prop_cycle(color=plt.cm.tab20(np.linspace(0, 1, 20)))
        _draw(ax_r, ax_s, chosen, window, group)
        head = f"{title}: " if title else ""
        ax_r.set(xlabel="episode", ylabel=f"average reward (last {window} episodes)")
        ax_r.set_title(f"{head}reward")
        ax_s.set(
            xlabel="episode", ylabel=f"success rate (last {window} episodes)", ylim=(-0.02, 1.02)
        )
        ax_s.set_title(f"{head}success")
        for ax in (ax_r, ax_s):
            ax.grid(alpha=0.3)
        if chosen:
            ax_s.legend(fontsize=8, loc="best", ncol=2 if len(chosen) > 6 else 1)
    out = Path(out)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, dpi=120, format=Path(out).suffix.lstrip(".").lower() or "png")
    plt.close(fig)
    return out


def _draw(ax_r, ax_s, curves: dict[str, list[dict[str, np.ndarray]]], window: int, group: bool):
    for label, logs in curves.items():
        n = min(len(log["episode"]) for log in logs)
        ep = logs[0]["episode"][:n]
        rew = np.stack([_moving_mean(log["return"][:n], window) for log in logs])
        suc = np.stack([_moving_mean(log["success"][:n], window) for log in logs])
        for ax, y in ((ax_r, rew), (ax_s, suc)):
            (line,) = ax.plot(
                ep, y.mean(0), label=f"{label}" + (f" (n={len(logs)})" if group else ""), lw=1.4
            )
            if len(logs) > 1:
                ax.fill_between(ep, y.min(0), y.max(0), color=line.get_color(), alpha=0.2, lw=0)
        if len(curves) == 1 and len(logs) == 1:  # one run: mark the curriculum's stages
            stage = logs[0]["stage"][:n]
            for k in np.flatnonzero(np.diff(stage) != 0):
                for ax in (ax_r, ax_s):
                    ax.axvline(ep[k + 1], color="0.6", ls=":", lw=1)
