"""Where a run's episodes start, and the envs they start in: the bundled pusher env on a
dlmkit map, with start poses drawn from a curriculum's band by the map's task source
(:class:`dlmkit.task.OneMap`), the one the env's own ``reset`` and the curriculum wrapper use.

The trainer only needs two callables, so tests (and other envs) can pass their own:

* ``env_factory(config, index) -> gymnasium.Env`` whose ``reset`` accepts the options below;
* ``starts`` with ``draw(band, layer, mode, rng) -> options`` (a ``reset`` options dict) and
  ``difficulty(options) -> float`` (the total-DLM value of the start, for success per band).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ..errors import CheckpointError, ConfigError
from .config import DQNConfig

__all__ = ["PusherTask", "ManyMapsTask", "task_of", "load_task_map", "map_overrides_of", "ROOM"]


#: Built-in maps by name (``--map room``): a small room for probes that learn in minutes.
ROOM: dict[str, Any] = {
    "version": 1,
    "name": "room",
    "resolution": 0.05,
    "boundary": {"rect": [0.0, 0.0, 4.0, 3.0]},
    "obstacles": [{"circle": {"center": [1.6, 1.0], "radius": 0.3}}],
    "goal": [3.4, 1.5],
    "robot": {"radius": 0.15, "mass": 1.8},
    "object": {"rect": {"size": [0.6, 0.4]}, "mass": 0.1},
}


def map_overrides_of(config: DQNConfig) -> dict[str, Any]:
    """The ``goal``, ``object`` and ``robot`` of :func:`~dlmkit.maps.load_map` that the
    config gives."""
    from ..maps import map_overrides

    return map_overrides(
        goal=config.goal,
        object_size=config.object_size,
        object_radius=config.object_radius,
        robot_radius=config.robot_radius,
    )


def task_of(config: DQNConfig):
    """The run's envs and starts: :class:`ManyMapsTask` with ``config.maps``, else
    :class:`PusherTask`."""
    return ManyMapsTask(config) if config.maps else PusherTask(config)


def load_task_map(config: DQNConfig):
    """The run's map: ``config.map`` as a file or a built-in name (``warehouse``, ``room``),
    None being the paper's warehouse, with the config's goal, object and robot in place of
    the map's own where given."""
    from ..envs import warehouse_map
    from ..maps import WAREHOUSE, load_map, map_from_dict, map_overrides

    overrides = map_overrides(
        goal=config.goal,
        object_size=config.object_size,
        object_radius=config.object_radius,
        robot_radius=config.robot_radius,
    )
    if config.map is None or config.map == "warehouse":
        return load_map(WAREHOUSE, **overrides) if overrides else warehouse_map()
    if config.map == "room":
        return map_from_dict({**ROOM, **overrides}, source="<room>")
    return load_map(config.map, **overrides)


class PusherTask:
    """The pusher env on the run's map, and its start poses by difficulty band.

    Parameters
    ----------
    config : DQNConfig
        Env fields (d_success, control_period, rewards, …) and the robot placement.
    dlm : DifficultyMap, optional
        Built from the map with the config's wall band and the env's planner (fast
        marching, :data:`dlmkit.envs.cache.ENV_PLANNER`) when None.

    Attributes
    ----------
    source : OneMap
        The task source of the run's starts, shared by its envs.
    """

    def __init__(self, config: DQNConfig, dlm: Any = None):
        from ..dlm import build_dlm
        from ..envs.cache import ENV_PLANNER
        from ..sampler import StartSampler
        from ..task import OneMap

        self.config = config
        self.map = load_task_map(config)
        if dlm is None:  # the env's own DLM: the planner the shipped runs were trained with
            dlm = build_dlm(self.map, wall_band=config.wall_band, planner=ENV_PLANNER)
        self.dlm = dlm
        self.sampler = StartSampler(self.dlm, self.map)
        self.source = OneMap.of(self.map, self.sampler, config.env)

    def env_factory(self, config: DQNConfig, index: int = 0):
        """A :class:`~dlmkit.envs.PusherEnv` with the config's env settings and this task's
        starts."""
        from ..envs import PusherEnv

        return PusherEnv(self.map, config=config.env_config(), tasks=self.source, dlm=self.dlm)

    #: Maps a curriculum may choose from (:meth:`draw`'s ``map_index``).
    n_maps = 1

    def draw(
        self,
        band: tuple[float, float],
        layer: str,
        mode: str,
        rng: np.random.Generator,
        map_index: int | None = None,
    ) -> dict[str, Any]:
        """Reset options with an object pose in ``band`` and a robot pose next to it
        (``map_index`` None or 0: the one map)."""
        if map_index not in (None, 0):
            raise ConfigError(f"map_index: {map_index!r}, but the run has one map (index 0)")
        return self.source.draw(band, rng, layer=layer, mode=mode).options()

    def clearance(self, options: dict[str, Any]) -> float:
        """Metres from the object's start footprint to the nearest wall or obstacle."""
        return self.source.clearance(self._task(options))

    def difficulty(self, options: dict[str, Any]) -> float:
        """Total-DLM value of the cell holding the object's start."""
        return self.source.difficulty(self._task(options))

    def _task(self, options: dict[str, Any]):
        from ..task import Task

        return Task(self.map, tuple(options["object_pose"]), options.get("robot_pose"), "given")


class ManyMapsTask(PusherTask):
    """The pusher env over the run's many maps (``config.maps``,
    :class:`dlmkit.many_maps.ManyMaps`): each start is on a map drawn uniformly, and the
    env switches to it on reset.

    Attributes
    ----------
    source : ManyMaps
    """

    def __init__(self, config: DQNConfig, cache: Any = None):
        from ..many_maps import ManyMaps, resolve_maps

        self.config = config
        overrides = map_overrides_of(config)
        self.source = ManyMaps(
            resolve_maps(config.maps, overrides), config.env, cache=cache, overrides=overrides
        )
        self.map = self.source.map(0)

    def env_factory(self, config: DQNConfig, index: int = 0):
        """A :class:`~dlmkit.envs.PusherEnv` that plays every map of the source."""
        from ..envs import PusherEnv

        m = self.map
        return PusherEnv(
            m, config=config.env_config(), tasks=self.source, dlm=self.source.dlm_of(m)
        )

    @property
    def n_maps(self) -> int:  # type: ignore[override]
        return len(self.source.refs)

    @property
    def map_groups(self) -> list[str]:
        """The group of each map (:attr:`dlmkit.many_maps.ManyMaps.groups`)."""
        return self.source.groups

    def draw(
        self,
        band: tuple[float, float],
        layer: str,
        mode: str,
        rng: np.random.Generator,
        map_index: int | None = None,
    ) -> dict[str, Any]:
        """Reset options: map ``map_index`` (None: one drawn uniformly), an object pose in
        ``band`` of it and a robot pose next to it."""
        task = self.source.draw(band, rng, layer=layer, mode=mode, map_index=map_index)
        return {**task.options(), "map": task.map}

    def number(self, options: dict[str, Any]) -> int:
        """The number in the run's list of the map of reset options."""
        return self.source.number(options["map"])

    def map_of(self, index: int | None, saved: Mapping[str, Any]):
        """The map of a checkpoint's episode in progress: map ``index`` of the list, or (in
        checkpoints that kept no number) the one named as ``saved`` names it."""
        if index is not None:
            return self.source.map(int(index))
        name = saved.get("name")
        for i, ref in enumerate(self.source.refs):
            if ref.name == name or (ref.path is not None and self.source.map(i).name == name):
                return self.source.map(i)
        raise CheckpointError(
            f"checkpoint: its episode in progress played map {name!r}, which is not among the "
            "run's maps; resume with the maps the run was trained on"
        )

    def _task(self, options: dict[str, Any]):
        from ..task import Task

        m = options.get("map", self.map)
        return Task(m, tuple(options["object_pose"]), options.get("robot_pose"), "given")
