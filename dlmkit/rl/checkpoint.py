"""A run directory on disk: its config, checkpoints with the replay in chunks, and the policy
files, written atomically so that a kill leaves the last complete state.

``checkpoint.pt`` holds everything but the replay (networks, optimiser, curriculum, counters,
every RNG); the replay goes to append-only chunk files under ``checkpoints/`` that the
checkpoint lists. ``policy.pt`` and ``best_policy.pt`` hold a config and one Q-network.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import re
from pathlib import Path
from typing import Any

import numpy as np
import torch

from ..errors import CheckpointError, ConfigError
from ..io import atomic_path
from .config import DQNConfig
from .replay import ReplayBuffer

__all__ = [
    "CKPT_VERSION",
    "RESUME_CHANGES",
    "Checkpoints",
    "read_checkpoint",
    "load_data",
    "rng_state",
    "set_rng_state",
    "save_policy",
    "load_policy",
    "prepare_run_dir",
]

CKPT_VERSION = 1


class Checkpoints:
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
        state = read_checkpoint(self.path)
        for c in state["replay"]["chunks"]:
            try:
                chunk = load_data(self.dir / c["name"], "replay chunk")
            except CheckpointError:
                raise
            except OSError as e:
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


def load_data(path: Path, what: str = "file") -> Any:
    """A file that dlmkit wrote, read as data only: tensors, numbers, strings and plain
    containers. Nothing in the file runs (``torch.load(weights_only=True)``).

    Raises
    ------
    CheckpointError
        For a file that holds anything else (one line: which file, what was found, what to
        do) or that is torn or not a torch file.
    """
    try:
        return torch.load(path, weights_only=True, map_location="cpu")
    except pickle.UnpicklingError as e:
        found = _refused_object(str(e))
        raise CheckpointError(
            f"{path}: refused: the {what} holds {found}, not only tensors and plain data, and "
            "dlmkit runs no code from files; use a file written by dlmkit, or re-save one you "
            "trust as data (see SECURITY.md)"
        ) from None
    except Exception as e:  # a torn or foreign file: say which, not a traceback
        first = (str(e).strip().splitlines() or [type(e).__name__])[0][:120]
        raise CheckpointError(f"{path}: unreadable {what} ({first})") from None


def _refused_object(message: str) -> str:
    """The object that torch's data-only unpickler refused, from its error message."""
    m = re.search(r"(?:GLOBAL|global|Unsupported operand|Unsupported class)\s*([\w.]+)", message)
    return f"a Python object ({m.group(1)[:80]})" if m else "a Python object"


def read_checkpoint(path: Path) -> dict[str, Any]:
    if not path.exists():
        raise CheckpointError(
            f"{path}: no checkpoint to resume from; start the run again as a new run "
            "(resume=False)",
            parameter="resume",
        )
    state = load_data(path, "checkpoint")
    if not isinstance(state, dict) or state.get("version") != CKPT_VERSION:
        got = state.get("version") if isinstance(state, dict) else type(state).__name__
        raise CheckpointError(
            f"{path}: checkpoint version {got!r}, this dlmkit reads {CKPT_VERSION}"
        )
    return state


def rng_state(g: np.random.Generator) -> dict[str, Any]:
    return g.bit_generator.state


def set_rng_state(g: np.random.Generator, s: dict[str, Any]) -> None:
    g.bit_generator.state = s


def save_policy(
    path: Path, config: DQNConfig, q: torch.nn.Module, obs_dim: int, n_actions: int
) -> None:
    """Write a policy file: the run's config and the Q-network's weights."""
    with atomic_path(path) as tmp:
        torch.save(
            {
                "config": config.to_dict(),
                "obs_dim": obs_dim,
                "n_actions": n_actions,
                "q": q.state_dict(),
            },
            tmp,
        )


#: Fields that a resumed run may change: they do not touch what is learnt.
RESUME_CHANGES = ("episodes", "env_steps", "progress", "tensorboard")


def prepare_run_dir(
    config: DQNConfig | None, out: Path, resume: bool, episodes: int | None, changes: dict[str, Any]
) -> tuple[DQNConfig, int | None]:
    """Create or check the run directory; on resume, the saved config (with ``episodes`` and
    ``changes`` applied) and the episode count of its checkpoint (0 for a run stopped before
    its first one, which then starts again). A new run's config is not
    written here: a run that fails to start leaves no ``config.json`` behind."""
    cfg_path = out / "config.json"
    if resume:
        if not cfg_path.exists():
            raise CheckpointError(
                f"{out}: not a run directory (no config.json); start it as a new run "
                "(resume=False)",
                parameter="resume",
            )
        saved = DQNConfig.load(cfg_path)
        changes = dict(changes)
        if episodes is not None:
            changes["episodes"] = episodes
        bad = sorted(k for k in changes if k not in RESUME_CHANGES)
        if bad:
            raise ConfigError(
                f"{out}: a resumed run cannot change {', '.join(bad)} (only "
                f"{', '.join(RESUME_CHANGES)}); start a new run instead",
                parameter="changes",
            )
        new = saved.replace(**changes)
        if new != saved:
            saved = new
            saved.save(cfg_path)
        if not (out / "checkpoint.pt").exists():
            return saved, 0  # stopped before its first checkpoint: it starts again from zero
        keep = int(read_checkpoint(out / "checkpoint.pt")["stats"]["episode"])
        return saved, keep
    if config is None:
        raise ConfigError("train: a config is needed to start a new run")
    if cfg_path.exists() or (out / "checkpoint.pt").exists():
        raise CheckpointError(
            f"{out}: already holds a run; continue it (resume=True) or choose another run "
            "directory",
            parameter="out",
        )
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ConfigError(f"{out}: cannot create the run directory ({e})") from None
    return config, None  # config.json is written once the run has started


def load_policy(path: str | Path, which: str = "final") -> tuple[DQNConfig, Any]:
    """The config and Q-network saved in a run directory: ``which="final"`` is ``policy.pt``
    (for an unfinished run, the last checkpoint); ``"best"`` is ``best_policy.pt``, the policy
    of the best greedy test during training (runs with ``eval_every``). A file (``path`` a
    ``policy.pt``, ``checkpoint.pt`` or a copy of one under any name) is read as it is.

    Raises
    ------
    CheckpointError
        If neither file exists or the file is unreadable.
    """
    from .dqn import QNetwork

    file = policy_file(path, which)
    state = load_data(file, "policy file")
    try:
        config = DQNConfig.from_dict(state["config"])
        weights = state["q"] if "q" in state else state["agent"]["q"]
        q = QNetwork(int(state["obs_dim"]), int(state["n_actions"]), config.hidden)
        q.load_state_dict(weights)
    except (KeyError, TypeError, ValueError, RuntimeError) as e:
        first = (str(e).strip().splitlines() or [type(e).__name__])[0][:120]
        raise CheckpointError(
            f"{file}: not a dlmkit policy ({type(e).__name__}: {first})"
        ) from None
    q.eval()
    return config, q


def policy_file(path: str | Path, which: str = "final") -> Path:
    """The file that :func:`load_policy` reads for ``path``: the file itself, or the run
    directory's ``policy.pt`` (else its last ``checkpoint.pt``; ``best_policy.pt`` for
    ``which="best"``).

    Raises
    ------
    CheckpointError
        If the run directory holds no such file.
    ConfigError
        For an unknown ``which``.
    """
    run = Path(path)
    if run.is_file():
        return run
    if which == "best":
        file = run / "best_policy.pt"
        if not file.exists():
            raise CheckpointError(
                f"{file}: no best policy; train with eval_every > 0 to keep one",
                parameter="eval_every",
            )
    elif which != "final":
        raise ConfigError(f"policy: unknown {which!r}; use final or best")
    else:
        file = run / "policy.pt" if (run / "policy.pt").exists() else run / "checkpoint.pt"
    if not file.exists():
        raise CheckpointError(
            f"{run}: no policy.pt or checkpoint.pt; is it a run directory "
            "written by 'dlmkit train'?"
        )
    return file
