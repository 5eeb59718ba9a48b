"""Many maps in one run: a task source whose every draw picks a map, then a start in it.

``dlmkit train --maps SPEC [SPEC ...]`` names the maps; each SPEC is

* a map file (dlmkit or ROS map_server YAML),
* a folder (its ``*.yaml`` and ``*.yml`` files, sorted by name),
* a glob (``maps/shelves-*.yaml``, sorted), or
* a family spec of generated maps with a count (``rooms,shelves:50@3``,
  :func:`dlmkit.families.parse_family_spec`).

:func:`resolve_maps` turns the specs into the run's map list, in order, checking every file
(a broken one is named) before anything is written. :class:`ManyMaps` is a
:class:`~dlmkit.task.TaskSource` over that list: each :meth:`~ManyMaps.draw` picks a map
uniformly with the run's generator, then draws a start in it from the band with that map's
:class:`~dlmkit.task.OneMap`. The DLMs and path fields come from a
:class:`~dlmkit.cache.DlmCache` (on disk, keyed by the map's content and the options, a bounded
number in memory); the generated maps are made, checked and their DLMs built in a background
thread ahead of use, a few at a time. Maps are made on first need, so a long list costs
nothing until it is drawn.
"""

from __future__ import annotations

import glob
import os
import threading
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .env_config import EnvConfig
from .errors import ConfigError
from .maps import Map
from .task import Band, OneMap, Pose, Task

__all__ = ["MapRef", "ManyMaps", "build_dlms", "resolve_maps"]

_SUFFIXES = (".yaml", ".yml")
_GLOB = set("*?[")


@dataclass(frozen=True)
class MapRef:
    """One map of a run's list: a file, or map ``index`` of a generated family."""

    path: str | None = None
    family: str | None = None
    seed: int = 0
    index: int = 0

    @property
    def name(self) -> str:
        """The file's path, or the generated map's name (``rooms-s3-0007``)."""
        if self.path is not None:
            return self.path
        from .families import map_name

        return map_name(self.family, self.seed, self.index)

    @property
    def group(self) -> str:
        """The map's group for a curriculum over families: its family, or a file's folder."""
        return self.family if self.family is not None else str(Path(self.path).parent)


def resolve_maps(specs: Sequence[str], overrides: Mapping[str, Any] | None = None) -> list[MapRef]:
    """The map list named by ``specs`` (see the module docstring), every file read once.

    Parameters
    ----------
    specs : sequence of str
    overrides : mapping, optional
        ``goal``, ``object``, ``robot`` of :func:`~dlmkit.maps.load_map` for the files.

    Raises
    ------
    ConfigError
        For no specs, a glob that matches nothing, a folder with no maps, or a bad family
        spec (one without a count included).
    MapError
        For a file that cannot be read as a map (the error names the file).
    """
    from .families import parse_family_spec
    from .maps import load_map

    if not specs:
        raise ConfigError("maps: name at least one map file, folder, glob or family spec")
    refs: list[MapRef] = []
    for spec in specs:
        spec = str(spec)
        p = Path(spec)
        if p.is_dir():
            files = sorted(q for q in p.iterdir() if q.suffix in _SUFFIXES and q.is_file())
            if not files:
                raise ConfigError(f"maps {spec}: the folder holds no .yaml map files")
        elif _GLOB & set(spec):
            files = sorted(Path(q) for q in glob.glob(spec) if Path(q).is_file())
            if not files:
                raise ConfigError(f"maps {spec}: the glob matches no files")
        elif p.exists() or p.suffix in _SUFFIXES or os.sep in spec or "/" in spec:
            files = [p]
        else:
            fam = parse_family_spec(spec)
            if fam.n is None:
                raise ConfigError(
                    f"maps {spec}: a family spec needs a count of maps, e.g. {spec.split('@')[0]}"
                    f":100@{fam.seed}"
                )
            refs += [MapRef(family=f, seed=fam.seed, index=i) for f, i in fam]
            continue
        for f in files:
            load_map(f, **dict(overrides or {}))  # raises MapError naming the file
            refs.append(MapRef(path=str(f)))
    return refs


def build_dlms(
    refs: Sequence[MapRef],
    *,
    wall_band: float,
    overrides: Mapping[str, Any] | None = None,
    jobs: int = 1,
    root: str | Path | None = None,
    report: Any = None,
) -> int:
    """Make every map of ``refs`` and keep its DLM in the on-disk cache, as a run on these
    maps would, on ``jobs`` processes: a run that follows then reads every DLM from disk.

    Parameters
    ----------
    refs : sequence of MapRef
        The maps (:func:`resolve_maps`).
    wall_band : float
        The DLM's wall band (the run's ``wall_band``; part of the cache key).
    overrides : mapping, optional
        ``goal``, ``object``, ``robot`` of :func:`~dlmkit.maps.load_map` for the files.
    jobs : int
        Worker processes.
    root : path, optional
        The cache folder (default :func:`dlmkit.cache.cache_dir`).
    report : callable, optional
        Called as ``report(done, total)`` as the maps are made.

    Returns
    -------
    int
        The worker processes used (``jobs``, at most one per map).

    Raises
    ------
    MapError
        For a map that cannot be made (the error names it); the maps before it are kept.
    """
    from concurrent.futures import ProcessPoolExecutor
    from multiprocessing import get_context

    from .cache import cache_dir

    folder = str(cache_dir() if root is None else root)
    jobs = min(max(int(jobs), 1), max(len(refs), 1))
    work = [(folder, ref, dict(overrides or {}), {"wall_band": wall_band}) for ref in refs]
    with ProcessPoolExecutor(jobs, mp_context=get_context("spawn")) as pool:
        try:
            for done, _ in enumerate(pool.map(_build_one, work, chunksize=4), 1):
                if report is not None:
                    report(done, len(work))
        except BaseException:
            pool.shutdown(wait=True, cancel_futures=True)
            raise
    return jobs


def make_map(ref: MapRef, cache: Any, overrides: Mapping[str, Any], options: Mapping) -> Map:
    """The map of ``ref``: a file read with ``overrides``, or a generated map made and checked
    (its DLM, built for the check under ``options``, then kept in ``cache``)."""
    if ref.path is not None:
        from .maps import load_map

        return load_map(ref.path, **overrides)
    from .families import generate_map_and_dlm

    m, _ = generate_map_and_dlm(ref.family, ref.seed, ref.index, cache=cache, **options)
    return m


def _build_one(job: tuple) -> None:
    """A worker's job: one map made and its DLM in the cache folder."""
    from .cache import DlmCache

    root, ref, overrides, options = job
    cache = DlmCache(root, max_entries=1)
    m = make_map(ref, cache, overrides, options)
    if ref.path is not None:  # a generated map's DLM was kept when it was made
        cache.get(m, **options)


class ManyMaps:
    """The tasks of many maps: each draw picks a map uniformly, then a start in it.

    Parameters
    ----------
    refs : sequence of MapRef
        The maps (:func:`resolve_maps`).
    config : EnvConfig
        The starts group (as :meth:`OneMap.of`) and the DLM's ``wall_band``.
    cache : DlmCache, optional
        Where the DLMs are kept (default: the user's cache folder, 16 in memory).
    overrides : mapping, optional
        ``goal``, ``object``, ``robot`` of :func:`~dlmkit.maps.load_map` for the files.
    ahead : int
        Generated maps made ahead of use in the background (0: none).
    keep : int
        Maps whose start sources (and their collision checkers) are kept in memory.

    Attributes
    ----------
    refs : list of MapRef
    """

    def __init__(
        self,
        refs: Sequence[MapRef],
        config: EnvConfig,
        *,
        cache: Any = None,
        overrides: Mapping[str, Any] | None = None,
        ahead: int = 2,
        keep: int = 16,
    ):
        from .cache import DlmCache

        if not refs:
            raise ConfigError("ManyMaps: needs at least one map")
        self.refs = list(refs)
        self.config = config
        self.cache = cache if cache is not None else DlmCache(max_entries=keep)
        self.overrides = dict(overrides or {})
        self._options = {"wall_band": config.wall_band}
        self._maps: dict[int, Map] = {}  # geometry only: small
        self._index: dict[int, int] = {}  # id(map) -> its number
        self._sources: OrderedDict[int, OneMap] = OrderedDict()
        self._keep = max(int(keep), 1)
        self._lock = threading.RLock()
        self._ahead = max(int(ahead), 0)
        self._pending: dict[int, Future] = {}
        self._next = 0  # the next generated map to make ahead
        self._pool = ThreadPoolExecutor(1, thread_name_prefix="maps-ahead") if ahead else None
        self._prefetch()

    def __len__(self) -> int:
        return len(self.refs)

    @property
    def groups(self) -> list[str]:
        """The group of each map (:attr:`MapRef.group`), for a curriculum over families."""
        return [ref.group for ref in self.refs]

    def __getstate__(self) -> dict:
        # a copy (in a subprocess) gets a cache of the same folder and sizes, no background maker
        state = self.__dict__.copy()
        state.update(_lock=None, _pool=None, _pending={}, _sources=OrderedDict())
        c = self.cache
        state["cache"] = (False if c.root is None else str(c.root), c.max_entries, c.max_bytes)
        return state

    def __setstate__(self, state: dict) -> None:
        from .cache import DlmCache

        self.__dict__.update(state)
        root, entries, size = state["cache"]
        self.cache = DlmCache(root, max_entries=entries, max_bytes=size)
        self._lock = threading.RLock()
        self._index = {id(m): i for i, m in self._maps.items()}  # new objects, new ids

    # -- the maps -------------------------------------------------------------------------------

    def map(self, i: int) -> Map:
        """Map ``i`` of the list (made on first need, then kept)."""
        with self._lock:
            m = self._maps.get(i)
            pending = self._pending.get(i)
        if m is not None:
            return m
        if pending is not None:
            pending.result()
            return self._maps[i]
        return self._make(i)

    def _make(self, i: int) -> Map:
        m = make_map(self.refs[i], self.cache, self.overrides, self._options)
        with self._lock:
            if i in self._maps:  # made meanwhile by the other thread
                return self._maps[i]
            self._maps[i] = m
            self._index[id(m)] = i
        return m

    def _prefetch(self) -> None:
        """Keep ``ahead`` generated maps being made in the background."""
        if self._pool is None:
            return
        with self._lock:
            busy = sum(not f.done() for f in self._pending.values())
            while busy < self._ahead and self._next < len(self.refs):
                i, self._next = self._next, self._next + 1
                if self.refs[i].family is None or i in self._maps:
                    continue
                self._pending[i] = self._pool.submit(self._make, i)
                busy += 1

    def number(self, m: Map) -> int:
        """The number of a map of this source in its list."""
        try:
            return self._index[id(m)]
        except KeyError:
            raise ConfigError(f"{m.name}: not a map of this task source") from None

    def source(self, i: int) -> OneMap:
        """The :class:`OneMap` of map ``i`` (a bounded number kept)."""
        with self._lock:
            src = self._sources.get(i)
            if src is not None:
                self._sources.move_to_end(i)
                return src
        m = self.map(i)
        src = OneMap.of(m, lambda: self._sampler(m), self.config)
        with self._lock:
            self._sources[i] = src
            while len(self._sources) > self._keep:
                self._sources.popitem(last=False)
        return src

    def source_of(self, m: Map) -> OneMap:
        """The :class:`OneMap` of one of the maps."""
        return self.source(self.number(m))

    def _sampler(self, m: Map):
        from .sampler import StartSampler

        return StartSampler(self.dlm_of(m), m)

    def dlm_of(self, m: Map):
        """The DLM of one of the maps (from the cache)."""
        return self.cache.get(m, **self._options)

    def field_of(self, m: Map):
        """The path-length field of one of the maps (from the cache)."""
        return self.cache.field(m, **self._options)

    # -- the TaskSource protocol ----------------------------------------------------------------

    def draw(
        self,
        band: Band | None,
        rng: np.random.Generator,
        *,
        layer: str | None = None,
        mode: str | None = None,
        robot: bool = True,
        map_index: int | None = None,
    ) -> Task:
        """Map ``map_index`` (None: one drawn uniformly with ``rng``), then a start in ``band``
        of it (:meth:`OneMap.draw`)."""
        if map_index is None:
            i = int(rng.integers(len(self.refs)))
        elif isinstance(map_index, (int, np.integer)) and 0 <= map_index < len(self.refs):
            i = int(map_index)
        else:
            raise ConfigError(
                f"map_index: {map_index!r} is not one of the run's {len(self.refs)} maps "
                f"(0 … {len(self.refs) - 1})"
            )
        self._prefetch()
        return self.source(i).draw(band, rng, layer=layer, mode=mode, robot=robot)

    def place(
        self,
        rng: np.random.Generator,
        *,
        object_pose: Pose | None = None,
        robot_pose: Pose | None = None,
        band: Band | None = None,
        map: Map | None = None,
    ) -> Task:
        """A task on ``map`` (drawn as by :meth:`draw` when None) with the given poses checked
        and the missing ones drawn (:meth:`OneMap.place`)."""
        if map is None:
            if object_pose is not None or robot_pose is not None:
                raise ConfigError(
                    "reset options: poses on many maps need the map too; pass options['map']"
                )
            return self.draw(band, rng)
        src = self.source_of(map)
        return src.place(rng, object_pose=object_pose, robot_pose=robot_pose, band=band)

    def difficulty(self, task: Task) -> float:
        """The total-DLM value of the object's start cell on its map."""
        return self.source_of(task.map).difficulty(task)

    def clearance(self, task: Task) -> float:
        """Metres from the object's start footprint to the nearest wall or obstacle."""
        return self.source_of(task.map).clearance(task)

    def close(self) -> None:
        """Stop the background maker (waiting for the map under way)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
