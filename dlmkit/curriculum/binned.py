"""Curricula that learn from windows of outcomes over equal bins of a layer, and draw from a
seeded generator of their own: the settings, windows, bands and saved state they share.

The bins of :class:`BinnedCurriculum` are the ``bins`` equal parts [b / bins, (b + 1) / bins)
of [0, 1]; each window holds the last ``window`` outcomes of a key (a bin, or any task key a
subclass adds). Which bin the next episode gets, and what the windows mean, is each
subclass's own method: :class:`~dlmkit.curriculum.GoodStartsCurriculum`,
:class:`~dlmkit.curriculum.ReverseCurriculum`,
:class:`~dlmkit.curriculum.LearnabilityCurriculum`.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Hashable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from ..errors import CheckpointError, ConfigError
from .base import Band, CurriculumBase, check_int, linear_epsilon, pack_state, unpack_state

__all__ = ["BinnedCurriculum", "check_min_trials", "decode_key", "encode_key"]


def check_min_trials(min_trials: Any, window: int) -> int:
    """``min_trials`` as an int in 1 … ``window``: the outcomes a window needs before its rate is
    trusted."""
    n = check_int(min_trials, "min_trials")
    if n > window:
        raise ConfigError(
            f"min_trials: {min_trials} exceeds window {window}; the rate would never be trusted"
        )
    return n


def encode_key(key: Any) -> Any:
    """A key as JSON data: tuples become lists (at every depth)."""
    return [encode_key(k) for k in key] if isinstance(key, tuple) else key


def decode_key(data: Any) -> Any:
    """The inverse of :func:`encode_key` after a JSON round trip."""
    return tuple(decode_key(d) for d in data) if isinstance(data, list) else data


class BinnedCurriculum(CurriculumBase):
    """The shared part of a curriculum over ``bins`` equal bins of a layer.

    It holds a window of recent outcomes per key (``_windows``, in the order the keys came), the
    key of the last band handed out (``_last``), the seeded generator (``_rng``) and the linear
    ε decay over ``epsilon_episodes``. A subclass's ``state_dict`` is :meth:`_pack` of its own
    state, its ``load_state_dict`` :meth:`_unpack`, then :meth:`_resume` with the windows.

    Parameters
    ----------
    bins, window : int
        Number of equal bins of [0, 1]; outcomes kept per window.
    layer, mode, epsilon, max_episodes
        As :class:`~dlmkit.curriculum.base.CurriculumBase`.
    epsilon_episodes : int
        Episodes of the linear ε decay, from the first value of ``epsilon`` to the second.
    seed : int, sequence of int, or None
        Seed of the curriculum's own ``numpy.random.Generator``; None draws fresh entropy.

    Notes
    -----
    The settings are positional, in the order the subclasses' signatures list them.
    """

    def __init__(
        self,
        bins: int,
        window: int,
        layer: str,
        mode: str,
        epsilon: tuple[float, float],
        epsilon_episodes: int,
        max_episodes: int | None,
        seed: int | Sequence[int] | None,
    ):
        self.bins = check_int(bins, "bins")
        self.window = check_int(window, "window")
        super().__init__(layer, mode, epsilon, max_episodes)
        self.epsilon_episodes = check_int(epsilon_episodes, "epsilon_episodes")
        self.seed = seed
        self._rng = np.random.default_rng(seed)
        self._windows: dict[Hashable, deque[bool]] = {}
        self._last: Hashable | None = None  # key of the last band handed out

    # -- bins and windows -------------------------------------------------------------------

    def bin_band(self, b: int) -> Band:
        """The band [b / bins, (b + 1) / bins) of bin ``b``."""
        return b / self.bins, (b + 1) / self.bins

    def band_of(self, key: Hashable) -> Band:
        """The band of the window ``key`` (here a bin)."""
        return self.bin_band(key)  # type: ignore[arg-type]

    def key_of(self, band: Band) -> Hashable:
        """The bin whose band is ``band``.

        Raises
        ------
        ConfigError
            If ``band`` is not one of the bins.
        """
        b = int(round(band[0] * self.bins))
        if not (0 <= b < self.bins and math.isclose(band[1], (b + 1) / self.bins, abs_tol=1e-9)):
            raise ConfigError(f"band: {band} is not one of the {self.bins} bins of this curriculum")
        return b

    def counts(self) -> tuple[np.ndarray, np.ndarray]:
        """Successes and trials in each window, ndarrays of shape (K,), in key order."""
        s = np.array([sum(o) for o in self._windows.values()], float)
        n = np.array([len(o) for o in self._windows.values()], float)
        return s, n

    def _rates(self, min_trials: int) -> np.ndarray:
        """Each window's success rate, NaN where it holds fewer than ``min_trials`` outcomes."""
        s, n = self.counts()
        return np.where(n >= min_trials, s / np.maximum(n, 1.0), math.nan)

    def _new_window(self, outcomes: Iterable[Any] = ()) -> deque[bool]:
        return deque((bool(v) for v in outcomes), maxlen=self.window)

    def _bin_windows(self) -> None:
        """One empty window per bin."""
        self._windows = {b: self._new_window() for b in range(self.bins)}

    def _record(self, key: Hashable, success: bool) -> None:
        self._windows[key].append(bool(success))
        self._episode += 1

    def _key(self, band: Band | None) -> Hashable:
        """The key of an episode started in ``band`` (None: the last one handed out)."""
        if band is not None:
            return self.key_of(band)
        if self._last is None:
            raise ConfigError(
                "update: no band was handed out yet; call band() first or pass the episode's band"
            )
        return self._last

    def update(self, success: bool, band: Band | None = None) -> None:
        """Record the outcome of an episode started in ``band`` (default: the last band handed
        out)."""
        self._record(self._key(band), success)

    def exploration(self) -> float:
        return linear_epsilon(self._episode, self.epsilon_episodes, *self.epsilon)

    # -- state ------------------------------------------------------------------------------

    def config(self) -> dict[str, Any]:
        """The shared settings that a saved state must match, after the subclass's own."""
        return {
            "layer": self.layer,
            "mode": self.mode,
            "epsilon": list(self.epsilon),
            "epsilon_episodes": self.epsilon_episodes,
            "max_episodes": self.max_episodes,
        }

    def _saved_windows(self) -> list[list[int]]:
        return [[int(s) for s in o] for o in self._windows.values()]

    def _pack(self, **state: Any) -> dict[str, Any]:
        """A ``state_dict``: the settings, the episode count, the last key, ``state``, then the
        generator's state."""
        return pack_state(
            type(self).__name__,
            self.config(),
            episode=self._episode,
            last=encode_key(self._last),
            **state,
            rng=self._rng.bit_generator.state,
        )

    def _unpack(self, state: Mapping[str, Any]) -> Mapping[str, Any]:
        """``state`` once it is known to be this kind's, with these settings."""
        return unpack_state(state, type(self).__name__, self.config())

    def _loaded_window(self, what: str, outcomes: Sequence[Any]) -> deque[bool]:
        """A saved window (``what`` names it in the error)."""
        if len(outcomes) > self.window:
            raise CheckpointError(
                f"curriculum state: {what} holds {len(outcomes)} outcomes, more than the "
                f"window of {self.window}"
            )
        return self._new_window(outcomes)

    def _loaded_bin_windows(self, saved: Sequence[Sequence[Any]]) -> dict[Hashable, deque]:
        """The windows of a state saved as one list of outcomes per bin."""
        if len(saved) != self.bins:
            raise CheckpointError(
                f"curriculum state: {len(saved)} bins saved, {self.bins} expected"
            )
        return {b: self._loaded_window(f"bin {b}", o) for b, o in enumerate(saved)}

    def _resume(self, state: Mapping[str, Any], windows: dict[Hashable, deque]) -> None:
        """Take on a checked state: its windows, episode count, last key and generator."""
        rng = np.random.default_rng()
        rng.bit_generator.state = dict(state["rng"])
        self._windows, self._rng = windows, rng
        self._episode = int(state["episode"])
        self._last = decode_key(state["last"])
