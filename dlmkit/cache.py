"""DLMs of many maps, kept on disk and in a bounded memory, keyed by what they are made of.

A :class:`DlmCache` entry is one map's :class:`~dlmkit.dlm.DifficultyMap` under one set of
build options. Its key is a hash of the map's geometry (boundary, obstacles, goal, resolution,
robot and object, a ROS map's raster; not its name, file or masses, which no DLM depends on),
of the options, and of the source of the modules that compute a DLM, so an upgraded dlmkit
never reads an older build. Entries live in ``$DLMKIT_CACHE`` if set, else in the platform's
cache folder (``~/.cache/dlmkit`` on Linux, ``~/Library/Caches/dlmkit`` on macOS,
``%LOCALAPPDATA%\\dlmkit\\Cache`` on Windows); ``dlmkit cache --info`` shows where and how
much, ``dlmkit cache --clear`` empties it (deleting the folder does the same).

Each entry is one ``.npz`` file written atomically (to a temporary file, then renamed), so two
processes building the same entry both leave a complete file; a file that does not read back
(cut short, damaged, or another key's) is deleted and rebuilt. In memory, the most recently
used entries are kept up to a count and a number of bytes. :meth:`DlmCache.prefetch` builds
entries ahead in background threads (or processes), so a learner that asks for them later
does not wait.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import json
import multiprocessing
import os
import sys
import threading
import zipfile
import zlib
from collections import OrderedDict
from collections.abc import Iterable
from concurrent.futures import Executor, Future, ProcessPoolExecutor, ThreadPoolExecutor
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from .errors import ConfigError
from .io import atomic_path
from .mapfile import map_digest
from .maps import Map

__all__ = ["DlmCache", "CacheInfo", "cache_dir", "FORMAT"]

#: Version of the entry files; a change makes every older entry a miss.
FORMAT = 1
#: The modules (or packages) whose code decides a DLM.
_DLM_CODE = ("dlm", "cspace", "raster", "grid", "collision", "planners")
#: Arrays of an entry file besides ``meta``.
_ARRAYS = ("distance", "ddlm", "odlm", "wdlm", "bdlm", "total", "valid")
_CSPACE = ("yaws", "free_by_yaw", "inside", "near_wall")
#: What a damaged or foreign entry file raises on reading.
_UNREADABLE = (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, zlib.error)


def cache_dir() -> Path:
    """The cache folder: ``$DLMKIT_CACHE``, else the platform's user cache folder."""
    env = os.environ.get("DLMKIT_CACHE")
    if env:
        return Path(env).expanduser()
    home = Path.home()
    if sys.platform == "darwin":
        return home / "Library" / "Caches" / "dlmkit"
    if os.name == "nt":
        base = os.environ.get("LOCALAPPDATA") or str(home / "AppData" / "Local")
        return Path(base) / "dlmkit" / "Cache"
    return Path(os.environ.get("XDG_CACHE_HOME") or home / ".cache") / "dlmkit"


@functools.cache
def _code_digest() -> str:
    """SHA-256 of the source of the modules that compute a DLM."""
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for name in _DLM_CODE:
        module, package = root / f"{name}.py", root / name
        files = [module] if module.is_file() else sorted(package.rglob("*.py"))
        for f in files:
            h.update(f.relative_to(root).as_posix().encode())
            h.update(f.read_bytes())
    return h.hexdigest()


def _canonical(value: Any) -> Any:
    """Options as JSON-ready values that compare equal when the options do (2 == 2.0)."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, (int, float, np.integer, np.floating)):
        return float(value)
    if isinstance(value, dict):
        return {str(k): _canonical(v) for k, v in sorted(value.items())}
    if isinstance(value, (list, tuple)):
        return [_canonical(v) for v in value]
    raise ConfigError(f"DLM options: {value!r} cannot be part of a cache key; use numbers")


def _options(m: Map, options: dict):
    """The build options with the map's resolution filled in, checked as ``build_dlm``
    checks them."""
    from .dlm import DlmOptions

    opts = DlmOptions.checked(**options)
    return dataclasses.replace(opts, resolution=opts.resolution or m.resolution)


def _nbytes(dlm: Any) -> int:
    cs = dlm.cspace
    arrays = [getattr(dlm, k) for k in _ARRAYS] + [getattr(cs, k) for k in _CSPACE]
    return sum(a.nbytes for a in arrays)


# np.load parses every array header with ast.literal_eval, which CPython 3.11 cannot run in
# two threads at once (python/cpython#106905: "AST constructor recursion depth mismatch");
# the many-maps background maker and the trainer read entries at the same time.
_READING = threading.Lock()


class CacheInfo(NamedTuple):
    """What a cache holds, from :meth:`DlmCache.info`."""

    root: Path | None
    disk_entries: int
    disk_bytes: int
    memory_entries: int
    memory_bytes: int
    hits: int
    """Entries found in memory or on disk since the cache was made."""
    misses: int
    """Entries built since the cache was made."""


class DlmCache:
    """DLMs (and their path-length fields) of many maps, on disk and in a bounded memory.

    Parameters
    ----------
    root : path-like or None
        The cache folder (:func:`cache_dir` when None); False keeps entries in memory only.
    max_entries : int
        Entries kept in memory, most recently used first.
    max_bytes : int
        Bytes of arrays kept in memory (the newest entry is kept even when larger).
    workers : int
        Background builders of :meth:`prefetch`.
    processes : bool
        Build in worker processes (each writes the entry file, which is read on first use)
        rather than threads: the building then takes none of this process's time. Needs a
        cache folder.

    Examples
    --------
    >>> import tempfile
    >>> from dlmkit.maps import map_from_dict
    >>> m = map_from_dict({"resolution": 0.5, "boundary": {"rect": [0, 0, 2, 2]},
    ...                    "goal": [1.75, 1.0], "object": {"radius": 0.2}})
    >>> cache = DlmCache(tempfile.mkdtemp())
    >>> first = cache.get(m, wall_band=0.0)
    >>> again = DlmCache(cache.root).get(m, wall_band=0.0)  # read from disk
    >>> bool(np.array_equal(first.total, again.total, equal_nan=True)), cache.info().misses
    (True, 1)
    """

    def __init__(
        self,
        root: str | os.PathLike | None | bool = None,
        *,
        max_entries: int = 64,
        max_bytes: int = 2**30,
        workers: int = 1,
        processes: bool = False,
    ):
        for name, v in (
            ("max_entries", max_entries),
            ("max_bytes", max_bytes),
            ("workers", workers),
        ):
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(f"{name}: must be an integer >= 1, got {v!r}")
        self.root = None if root is False else Path(cache_dir() if root in (None, True) else root)
        if processes and self.root is None:
            raise ConfigError("processes: building in processes needs a cache folder (root)")
        self.max_entries, self.max_bytes = max_entries, max_bytes
        self.workers, self.processes = workers, processes
        self._memory: OrderedDict[str, list] = OrderedDict()  # key -> [dlm, bytes, field]
        self._bytes = 0
        self._inflight: dict[str, Future] = {}
        self._lock = threading.Lock()
        self._executor: Executor | None = None
        self.hits = self.misses = 0
        self._warned = False

    # -- keys and files ------------------------------------------------------------------------

    def key(self, m: Map, **options: Any) -> str:
        """The entry's key: a hash of the map's geometry, the options and the DLM code."""
        return self._key(m, options)[0]

    def _key(self, m: Map, options: dict) -> tuple[str, Any]:
        opts = _options(m, options)
        text = json.dumps(
            {
                "format": FORMAT,
                "code": _code_digest(),
                "map": map_digest(m),
                "options": _canonical(dataclasses.asdict(opts)),
            },
            sort_keys=True,
        )
        return hashlib.sha256(text.encode()).hexdigest()[:40], opts

    def path(self, key: str) -> Path | None:
        """The entry file of a key (None for a memory-only cache)."""
        return None if self.root is None else self.root / "dlm" / key[:2] / f"{key}.npz"

    def _read(self, key: str, m: Map, opts: Any):
        """The entry from disk, or None if absent; a file that does not read back is
        deleted."""
        from .cspace import CSpace
        from .dlm import DifficultyMap
        from .grid import Grid

        path = self.path(key)
        if path is None or not path.is_file():
            return None
        try:
            with _READING, np.load(path, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                if meta.get("key") != key:
                    raise ValueError("another entry's file")
                a = {k: z[k] for k in _ARRAYS + _CSPACE}
            grid = Grid(tuple(meta["origin"]), meta["resolution"], tuple(meta["shape"]))
            if any(a[k].shape != grid.shape for k in _ARRAYS):
                raise ValueError("arrays do not fit the grid")
        except _UNREADABLE:
            with contextlib.suppress(OSError):
                path.unlink()
            return None
        footprint = m.object if opts.footprint == "object" else m.robot
        cs = CSpace(grid, footprint, *(a[k] for k in _CSPACE), meta["wall_band"])
        ran = dataclasses.replace(opts, planner=meta.get("planner", opts.planner))  # auto's pick
        return DifficultyMap(m, grid, cs, *(a[k] for k in _ARRAYS), ran)

    def _write(self, key: str, dlm: Any) -> None:
        path = self.path(key)
        if path is None:
            return
        g = dlm.grid
        meta = {"key": key, "format": FORMAT, "map": dlm.map.name, "origin": list(g.origin),
                "resolution": g.resolution, "shape": list(g.shape),
                "wall_band": dlm.cspace.wall_band, "planner": dlm.options.planner}  # fmt: skip
        arrays = {k: getattr(dlm, k) for k in _ARRAYS}
        arrays.update({k: getattr(dlm.cspace, k) for k in _CSPACE})
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            with atomic_path(path) as tmp, open(tmp, "wb") as f:
                np.savez_compressed(f, meta=np.array(json.dumps(meta)), **arrays)
        except OSError as e:  # a full or read-only disk costs the next process a build, no more
            if not self._warned:
                print(f"dlmkit: warning: DLM cache entries not written ({e})", file=sys.stderr)
            self._warned = True

    # -- memory ---------------------------------------------------------------------------------

    def _remember(self, key: str, dlm: Any) -> None:
        with self._lock:
            if key in self._memory:
                return
            size = _nbytes(dlm)
            self._memory[key] = [dlm, size, None]
            self._bytes += size
            while len(self._memory) > 1 and (
                len(self._memory) > self.max_entries or self._bytes > self.max_bytes
            ):
                _, (_, old, _) = self._memory.popitem(last=False)
                self._bytes -= old

    def _recall(self, key: str, m: Map):
        with self._lock:
            entry = self._memory.get(key)
            if entry is None:
                return None
            self._memory.move_to_end(key)
            self.hits += 1
            dlm = entry[0]
        return dlm if dlm.map is m else dataclasses.replace(dlm, map=m)

    # -- the cache ------------------------------------------------------------------------------

    def get(self, m: Map, **options: Any):
        """The map's DLM under these options: from memory, else from disk, else built (and
        kept on disk and in memory). Options as :func:`dlmkit.dlm.build_dlm` takes them.

        Raises
        ------
        ConfigError, PlanningError
            As :func:`~dlmkit.dlm.build_dlm` raises them.
        """
        key, opts = self._key(m, options)
        return self._obtain(key, m, opts, options, build=True)

    def load(self, m: Map, **options: Any):
        """The map's DLM if memory or disk holds it (or a build of it is under way), else
        None; nothing is built."""
        key, opts = self._key(m, options)
        return self._obtain(key, m, opts, options, build=False)

    def put(self, m: Map, dlm: Any, **options: Any) -> None:
        """Keep a DLM built elsewhere with these options (on disk and in memory)."""
        key, _ = self._key(m, options)
        self._write(key, dlm)
        self._remember(key, dlm)

    def field(self, m: Map, **options: Any):
        """The path-length field (:class:`~dlmkit.field.PathField`) of the map's DLM, kept
        with it in memory."""
        from .field import PathField

        key, _ = self._key(m, options)
        dlm = self.get(m, **options)
        with self._lock:
            entry = self._memory.get(key)
            if entry is not None and entry[2] is not None:
                return entry[2]
        f = PathField.from_dlm(dlm)
        with self._lock:
            entry = self._memory.get(key)
            if entry is not None and entry[2] is None:
                entry[2] = f
                entry[1] += 3 * f.filled.nbytes  # the field's length and direction arrays
                self._bytes += 3 * f.filled.nbytes
        return f

    def _obtain(self, key: str, m: Map, opts: Any, options: dict, *, build: bool):
        dlm = self._recall(key, m)
        if dlm is not None:
            return dlm
        with self._lock:
            pending = self._inflight.get(key)
            if pending is not None and pending.done():  # finished, not yet taken off the list
                del self._inflight[key]
                pending = None
            mine = pending is None
            if mine:
                pending = self._inflight[key] = Future()
        if not mine:
            pending.result()  # built by another thread (or written by a worker process)
            return self._recall(key, m) or self._obtain(key, m, opts, options, build=build)
        try:
            dlm = self._read(key, m, opts)
            if dlm is None and build:
                from .dlm import build_dlm

                dlm = build_dlm(m, **options)
                self._write(key, dlm)
                with self._lock:
                    self.misses += 1
            elif dlm is not None:
                with self._lock:
                    self.hits += 1
            if dlm is not None:
                self._remember(key, dlm)
            pending.set_result(None)
            return dlm
        except BaseException as e:
            pending.set_exception(e)
            raise
        finally:
            with self._lock:
                self._inflight.pop(key, None)

    def prefetch(self, maps: Iterable[Map], **options: Any) -> list[Future]:
        """Build the DLMs of ``maps`` in the background, in order; a later :meth:`get` of one
        that is under way waits for it rather than building it again.

        Returns
        -------
        list of concurrent.futures.Future
            One per map; its result is the entry's key (its exception, the build's).
        """
        maps = list(maps)
        keys = [self._key(m, options)[0] for m in maps]
        if self._executor is None:
            self._executor = (
                ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("spawn"))
                if self.processes
                else ThreadPoolExecutor(self.workers, thread_name_prefix="dlm-prefetch")
            )
        if not self.processes:
            return [self._executor.submit(self._prefetch_one, m, options) for m in maps]
        futures = []
        for k, m in zip(keys, maps, strict=True):
            f = self._executor.submit(_build_entry, str(self.root), m, options)
            with self._lock:  # a get() meanwhile waits for the worker, then reads its file
                self._inflight.setdefault(k, f)
            f.add_done_callback(functools.partial(self._settled, k))
            futures.append(f)
        return futures

    def _prefetch_one(self, m: Map, options: dict) -> str:
        self.get(m, **options)
        return self.key(m, **options)

    def _settled(self, key: str, future: Future) -> None:
        with self._lock:
            if self._inflight.get(key) is future:
                del self._inflight[key]

    # -- housekeeping ---------------------------------------------------------------------------

    def _files(self) -> list[Path]:
        if self.root is None or not (self.root / "dlm").is_dir():
            return []
        return [p for p in (self.root / "dlm").rglob("*.npz") if p.is_file()]

    def info(self) -> CacheInfo:
        """Entries and bytes on disk and in memory, and the hits and misses so far."""
        files = self._files()
        with self._lock:
            return CacheInfo(self.root, sum(not p.name.startswith(".") for p in files),
                             sum(p.stat().st_size for p in files), len(self._memory),
                             self._bytes, self.hits, self.misses)  # fmt: skip

    def clear(self) -> int:
        """Forget every entry, in memory and on disk (and leftover temporary files); returns
        the number of files deleted."""
        with self._lock:
            self._memory.clear()
            self._bytes = 0
        n = 0
        for p in self._files():
            with contextlib.suppress(FileNotFoundError):
                p.unlink()
                n += 1
        return n

    def close(self) -> None:
        """Stop the background builders (waiting for those under way)."""
        if self._executor is not None:
            self._executor.shutdown(wait=True, cancel_futures=True)
            self._executor = None

    def __enter__(self) -> DlmCache:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def _build_entry(root: str, m: Map, options: dict) -> str:
    """A worker process's job: make sure the entry file of (m, options) exists."""
    cache = DlmCache(root, max_entries=1)
    key, opts = cache._key(m, options)
    if cache._read(key, m, opts) is None:
        from .dlm import build_dlm

        cache._write(key, build_dlm(m, **options))
    return key
