"""Learnability over (map, band) tasks: which map, and which band of its DLM, each episode of a
many-maps run starts in.

SFL ("No Regrets", Rutherford et al. 2024) keeps a buffer of the levels with the highest
learnability p(1 - p) and mixes in a share of fresh levels. Here a level is a task
(map index, bin of the total DLM): a draw is, with probability ``fresh``, a map drawn uniformly
from the run's list with a bin drawn uniformly (a task new or known); otherwise a task of the
buffer drawn as :class:`~dlmkit.curriculum.learnability.LearnabilityCurriculum` draws, in
proportion to p(1 - p) with a uniform share ``explore``. When the buffer is over ``capacity``
tasks, the least learnable one (the oldest of equals) leaves it.

The map is chosen through the trainer's map hook: :meth:`MapLearnability.next_map` is called
with the number of maps before :meth:`band`, and :meth:`update` receives the episode's map
index, so that episodes of several envs that end out of order are credited to their own task.
"""

from __future__ import annotations

from collections.abc import Hashable
from typing import Any

import numpy as np

from ..errors import ConfigError
from .base import Band, check_fraction, check_int
from .learnability import LearnabilityCurriculum

__all__ = ["MapLearnability", "MapTasks"]


class MapTasks(LearnabilityCurriculum):
    """The part that curricula over (maps, bin) tasks share: the task that :meth:`next_map`
    chose is handed out by :meth:`band` and kept in the saved state, and an episode's outcome is
    credited to the task of the map it played. A subclass keys tasks on ``(part, bin)`` and
    says which part a map belongs to (:meth:`part_of`)."""

    def __init__(self, **kwargs: Any):
        super().__init__(**kwargs)
        self._chosen: tuple[int, int] | None = None  # by next_map(), for band()

    def next_map(self, n_maps: int) -> int:
        raise NotImplementedError

    def part_of(self, map_index: int) -> int:
        """The first part of the task key of an episode on map ``map_index``."""
        return int(map_index)

    def band_of(self, key: Hashable) -> Band:
        return self.bin_band(key[1])  # type: ignore[index]

    def band(self) -> Band:
        """The band of the task :meth:`next_map` chose (map 0 of one when it was not
        called)."""
        if self._chosen is None:
            self.next_map(1)
        self._last, self._chosen = self._chosen, None
        return self.band_of(self._last)

    def episode_key(self, band: Band | None, map_index: int | None) -> tuple[int, int]:
        """The task of an episode started in ``band`` on map ``map_index`` (default: those of
        the last task handed out)."""
        if self._last is None and (band is None or map_index is None):
            raise ConfigError(
                "update: no task was handed out yet; call next_map() and band() first, or "
                "pass the episode's band and map_index"
            )
        last = self._last or (0, 0)
        b = last[1] if band is None else self.key_of(band)
        return (last[0] if map_index is None else self.part_of(int(map_index)), b)  # type: ignore[index]

    def state_dict(self) -> dict[str, Any]:
        state = super().state_dict()
        state["chosen"] = None if self._chosen is None else list(self._chosen)
        return state

    def load_state_dict(self, state) -> None:
        super().load_state_dict(state)
        chosen = state.get("chosen")
        self._chosen = None if chosen is None else (int(chosen[0]), int(chosen[1]))


class MapLearnability(MapTasks):
    """Draw each episode's (map, bin) task by learnability, with a share of fresh maps.

    Parameters
    ----------
    fresh : float
        Share of draws of a uniform map and bin (0.3): new maps keep entering the buffer.
    capacity : int
        Most tasks kept; beyond it the least learnable task is dropped.
    **kwargs
        Those of :class:`LearnabilityCurriculum` (``bins`` default 5, ``window`` 10,
        ``explore`` 0.1 here).

    Examples
    --------
    >>> c = MapLearnability(bins=2, fresh=1.0, seed=0)
    >>> m = c.next_map(100)
    >>> c.band() in [(0.0, 0.5), (0.5, 1.0)], 0 <= m < 100
    (True, True)
    >>> c.update(True, map_index=m)
    >>> len(c.tasks), c.episode
    (1, 1)
    """

    def __init__(
        self,
        *,
        fresh: float = 0.3,
        capacity: int = 2000,
        bins: int = 5,
        window: int = 10,
        explore: float = 0.1,
        **kwargs: Any,
    ):
        super().__init__(bins=bins, window=window, explore=explore, **kwargs)
        self.fresh = check_fraction(fresh, "fresh")
        self.capacity = check_int(capacity, "capacity")
        self._windows.clear()  # the buffer fills with the (map, bin) tasks tried

    def next_map(self, n_maps: int) -> int:
        """Choose the next episode's task; its map index in ``0 … n_maps - 1``."""
        n = check_int(n_maps, "n_maps")
        if not self._windows or self._rng.random() < self.fresh:
            key = (int(self._rng.integers(n)), int(self._rng.integers(self.bins)))
        else:
            key = self.sample_task()  # type: ignore[assignment]
        if key[0] >= n:
            raise ConfigError(
                f"next_map: the curriculum holds map {key[0]}, but the run has {n} maps; "
                "resume it with the maps it was trained on"
            )
        if key not in self._windows:
            self.add_task(key)
            self._evict()
        self._chosen = key
        return key[0]

    def _evict(self) -> None:
        while len(self._windows) > self.capacity:
            w = self.weights()
            drop = self.tasks[int(np.argmin(w))]  # argmin: the first (oldest) of equals
            del self._windows[drop]

    @property
    def stage(self) -> int:
        """The bin of the most learnable task (0 before any)."""
        return int(self.tasks[int(np.argmax(self.weights()))][1]) if self._windows else 0

    def update(self, success: bool, band: Band | None = None, map_index: int | None = None):
        """Record an episode's outcome for its task: the bin of ``band`` on map ``map_index``
        (default: those of the last band handed out)."""
        key = self.episode_key(band, map_index)
        if key not in self._windows:  # dropped from the buffer meanwhile: it comes back
            self.add_task(key)
        self.record(key, success)
        self._evict()

    def config(self) -> dict[str, Any]:
        return {**super().config(), "fresh": self.fresh, "capacity": self.capacity}
