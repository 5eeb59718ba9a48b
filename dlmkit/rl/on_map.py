"""A trained policy on a map: which map it plays, whether its run trained on that map, and
whether the policy's network fits the env there.

A map counts as one of the run's training maps when its floor plan is the same: the same
resolution, boundary, obstacles (and a ROS map's cells), whatever its goal, robot and object,
its name or its file. A run's training maps are its ``map`` (the warehouse when None) or every
map of its ``maps`` specs (:func:`dlmkit.many_maps.resolve_maps`); of generated maps only those
named as the tested map are made again to compare.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import CheckpointError, DlmkitError
from ..maps import Map
from .config import DQNConfig

__all__ = ["same_floor", "training_maps", "map_record", "map_note", "check_fits"]

#: Training maps named one by one in a record; a longer list is named by its specs.
_LISTED = 3


def same_floor(a: Map, b: Map) -> bool:
    """Whether two maps have the same floor plan (resolution, boundary, obstacles, a ROS
    map's cells), whatever their goals, robots, objects, names and files.

    Examples
    --------
    >>> from dlmkit.maps import map_from_dict
    >>> d = {"resolution": 0.1, "boundary": {"rect": [0, 0, 4, 3]}, "goal": [3, 1.5]}
    >>> a = map_from_dict({**d, "name": "a"})
    >>> same_floor(a, map_from_dict({**d, "goal": [1, 1]}))
    True
    >>> same_floor(a, map_from_dict({**d, "boundary": {"rect": [0, 0, 4, 4]}}))
    False
    """
    from ..mapfile import map_digest

    bodies = {"goal": b.goal, "robot": b.robot, "object": b.object}
    return map_digest(a.replace(**bodies)) == map_digest(b)


def training_maps(config: DQNConfig, refs: list | None = None) -> str:
    """The run's training maps in a few words: the map's name, the names of up to three maps,
    or the ``--maps`` specs with the count.

    Parameters
    ----------
    config : DQNConfig
    refs : list of MapRef, optional
        The run's ``maps`` as resolved (:func:`dlmkit.many_maps.resolve_maps`), if at hand.

    Raises
    ------
    DlmkitError
        If a map of the run no longer reads (a moved file).
    """
    if not config.maps:
        from .starts import load_task_map

        return load_task_map(config).name
    refs = _refs(config) if refs is None else refs
    if len(refs) <= _LISTED:
        return ", ".join(_name(r) for r in refs)
    return f"{len(refs)} maps of {' '.join(config.maps)}"


def map_record(config: DQNConfig, tested: Map | None, given: Mapping[str, Any]) -> dict:
    """What a test says about its map: ``name``, ``map`` (the file or built-in name asked for),
    ``trained_on`` (True, False, or None where the run's maps do not read) and
    ``training_maps`` (:func:`training_maps`), ``given`` (the map options the test was given).

    Parameters
    ----------
    config : DQNConfig
        The run's config, as trained.
    tested : Map or None
        The test's one map; None for a test over the run's own many maps.
    given : mapping
        The map options of the test (``map``, ``goal``, ...); ``map`` absent for the run's
        own map(s).
    """
    record: dict[str, Any] = {
        "name": tested.name if tested is not None else None,
        "map": given.get("map") or (None if config.maps else config.map or "warehouse"),
        "trained_on": True,
        "training_maps": None,
        "given": sorted(k for k, v in given.items() if v is not None),
    }
    try:
        refs = _refs(config) if config.maps else None
        record["training_maps"] = training_maps(config, refs)
        if given.get("map") is not None and tested is not None:
            record["trained_on"] = _trained_on(config, tested, refs)
    except DlmkitError as e:
        record.update(trained_on=None, unreadable=str(e))
    return record


def map_note(record: Mapping[str, Any]) -> str | None:
    """One line for a test on a map that the run did not train on (or may not have); None
    for one of its training maps."""
    if record.get("trained_on"):
        return None
    where = record["name"]
    if record.get("map") and Path(str(record["map"])).stem != where:
        where = f"{where} ({record['map']})"
    if record.get("trained_on") is None:
        return (
            f"note: cannot tell whether the policy trained on {where}: its training maps do "
            f"not read ({record.get('unreadable')})"
        )
    return (
        f"note: {where} is not a map the policy trained on (trained on: {record['training_maps']})"
    )


def check_fits(q: Any, env: Any, file: str | Path) -> None:
    """Refuse a Q-network whose input or output does not fit the env: one line that names the
    file, both sizes and the fix.

    Raises
    ------
    CheckpointError
        If the network reads another number of floats than the env's observation holds, or
        scores another number of actions than the env has.
    """
    import torch

    layers = [m for m in q.modules() if isinstance(m, torch.nn.Linear)]
    if not layers:
        return
    obs = int(np.prod(env.observation_space.shape))
    actions = int(env.action_space.n)
    base = env.unwrapped
    kind = getattr(getattr(base, "config", None), "observation", None)
    on = f"the env on {base.map.name}" if hasattr(base, "map") else "the env"
    fix = (
        "the file does not match the settings it holds; train the policy again with this "
        "dlmkit, or use the dlmkit version that wrote it"
    )
    if layers[0].in_features != obs:
        shown = f" (observation {kind})" if kind else ""
        raise CheckpointError(
            f"{file}: the policy reads {layers[0].in_features} floats per observation, but "
            f"{on} gives {obs}{shown}; {fix}"
        )
    if layers[-1].out_features != actions:
        raise CheckpointError(
            f"{file}: the policy scores {layers[-1].out_features} actions, but {on} has "
            f"{actions}; {fix}"
        )


def _refs(config: DQNConfig) -> list:
    from ..many_maps import resolve_maps
    from .starts import map_overrides_of

    return resolve_maps(config.maps, map_overrides_of(config))


def _name(ref: Any) -> str:
    """A training map's name: a file's map name, a generated map's own."""
    if ref.path is None:
        return ref.name
    from ..maps import load_map

    return load_map(ref.path).name


def _trained_on(config: DQNConfig, tested: Map, refs: list | None) -> bool:
    """Whether ``tested`` has the floor plan of one of the run's maps (``refs``, resolved)."""
    if not config.maps:
        from .starts import load_task_map

        return same_floor(tested, load_task_map(config))
    from ..maps import load_map

    for ref in refs:
        if ref.path is not None:
            if same_floor(tested, load_map(ref.path)):
                return True
        elif ref.name == tested.name:  # a generated map is made again only when named so
            from ..families import generate_map

            made = generate_map(ref.family, ref.seed, ref.index, wall_band=config.env.wall_band)
            if same_floor(tested, made):
                return True
    return False
