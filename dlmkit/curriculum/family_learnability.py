"""Learnability over (family, band) tasks: a coarse task space for a many-maps run.

:class:`~dlmkit.curriculum.map_learnability.MapLearnability` keys a task on one map and one bin,
so a run over 1000 maps and 5 bins has 5000 tasks, and in a few thousand episodes each task's
success estimate rests on one or two outcomes. Here a task is a *group* of maps (a generated
family, or the folder of map files) and a bin of the total DLM: 5 families × 5 bins = 25
tasks, each tried often enough for p(1 - p) to mean something. A draw picks a task as
:class:`~dlmkit.curriculum.learnability.LearnabilityCurriculum` does (∝ p(1 - p) with a
uniform share ``explore``), then a map of its group uniformly.

The trainer hands the curriculum the group of every map once, before the first episode
(:meth:`FamilyLearnability.bind_groups`); unbound, every map is one group, and the curriculum
is :class:`LearnabilityCurriculum` over bins with a uniform map.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ..errors import ConfigError
from .base import check_int
from .map_learnability import MapTasks

__all__ = ["FamilyLearnability"]


class FamilyLearnability(MapTasks):
    """Draw each episode's (group, bin) task by learnability, then a map of the group uniformly.

    Parameters
    ----------
    **kwargs
        Those of :class:`LearnabilityCurriculum` (``bins`` default 5 here, ``window`` 20,
        ``explore`` 0.2).

    Examples
    --------
    >>> c = FamilyLearnability(bins=2, seed=0)
    >>> c.bind_groups(["rooms", "halls", "rooms", "halls"])
    >>> len(c.tasks), c.groups
    (4, ('halls', 'rooms'))
    >>> m = c.next_map(4)
    >>> c.band() in [(0.0, 0.5), (0.5, 1.0)], 0 <= m < 4
    (True, True)
    >>> c.update(True, map_index=m)
    >>> c.episode
    1
    """

    def __init__(self, *, bins: int = 5, window: int = 20, explore: float = 0.2, **kwargs: Any):
        super().__init__(bins=bins, window=window, explore=explore, **kwargs)
        self.groups: tuple[str, ...] = ("all",)
        self._members: list[list[int]] | None = None  # map indices of each group
        self._of: list[int] | None = None  # group of each map
        self._reset_tasks()

    def _reset_tasks(self) -> None:
        self._windows.clear()
        for g in range(len(self.groups)):
            for b in range(self.bins):
                self.add_task((g, b))

    def bind_groups(self, labels: Sequence[str]) -> None:
        """Group the run's maps: ``labels[i]`` is map i's group (its family). Call before the
        first episode, and again with the same labels when resuming."""
        labels = [str(s) for s in labels]
        if not labels:
            raise ConfigError("bind_groups: the run has no maps")
        if self.episode:
            raise ConfigError("bind_groups: the curriculum has started; bind before episode 1")
        self.groups = tuple(sorted(set(labels)))
        index = {g: k for k, g in enumerate(self.groups)}
        self._of = [index[s] for s in labels]
        self._members = [[i for i, g in enumerate(self._of) if g == k] for k in index.values()]
        self._reset_tasks()

    def next_map(self, n_maps: int) -> int:
        """Choose the next episode's task; a map of its group, in ``0 … n_maps - 1``."""
        n = check_int(n_maps, "n_maps")
        if self._of is not None and len(self._of) != n:
            raise ConfigError(
                f"next_map: the curriculum was bound to {len(self._of)} maps, but the run has "
                f"{n}; resume it with the maps it was trained on"
            )
        key = self.sample_task()
        members = range(n) if self._members is None else self._members[key[0]]  # type: ignore[index]
        self._chosen = key  # type: ignore[assignment]
        return int(members[int(self._rng.integers(len(members)))])

    def part_of(self, map_index: int) -> int:
        """The group of map ``map_index``."""
        return 0 if self._of is None else self._of[int(map_index)]

    @property
    def stage(self) -> int:
        """The bin of the most learnable task."""
        return int(super().stage) % self.bins

    def update(self, success: bool, band=None, map_index: int | None = None) -> None:
        """Record an episode's outcome for its task: the bin of ``band`` in the group of map
        ``map_index`` (default: those of the last task handed out)."""
        self.record(self.episode_key(band, map_index), success)

    def config(self) -> dict[str, Any]:
        return {**super().config(), "groups": list(self.groups)}
