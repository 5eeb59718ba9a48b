"""Gymnasium glue for curricula: a wrapper that draws each episode's start from the curriculum's
band, and a hub that keeps the curriculum in the main process when envs run in subprocesses.

Why a wrapper and not ``reset(options=...)`` from the training loop: Gymnasium vector envs
autoreset with no options, and SB3's ``SubprocVecEnv`` resets inside the worker too, so a start
chosen by the loop never reaches the env. The wrapper sits inside each sub-env and chooses the
start itself at *every* reset.

One process (a plain env, or ``SyncVectorEnv`` whose sub-envs share one curriculum object)::

    env = CurriculumWrapper(make_env(), tasks, curriculum)   # a TaskSource, or a StartSampler

Subprocesses (``AsyncVectorEnv``, SB3 ``SubprocVecEnv``): the curriculum stays in the main
process inside a :class:`CurriculumHub`. Each worker gets a small picklable
:class:`CurriculumClient` over shared memory, created in the main process::

    hub = CurriculumHub(curriculum, n_envs)
    fns = [lambda c=hub.client(i): CurriculumWrapper(make_env(), tasks, c) for i in range(n)]
    envs = hub.wrap(gymnasium.vector.AsyncVectorEnv(fns))   # syncs after every reset and step

How the hub works: the shared memory holds, per env, the band for its *next* episode, and a ring
of the outcomes (band, success) it reported. A worker reads its band at reset and appends an
outcome when an episode ends, without waiting for anyone. :meth:`CurriculumHub.sync`, called in
the main process between vector steps, feeds the new outcomes to the curriculum in env order and
writes a fresh band for every env that used its band (for all envs when the stage changed).
With SB3, call ``hub.sync()`` from a callback's ``_on_step``. An env that ends two episodes
between syncs starts the second in the band of the first (counted in ``hub.stale``); one that
reports more than ``ring`` outcomes between syncs loses the oldest (counted in ``hub.dropped``).
"""

from __future__ import annotations

import os
import warnings
import weakref
from collections.abc import Mapping
from multiprocessing.shared_memory import SharedMemory
from typing import Any

import gymnasium
import numpy as np

from ..curriculum import Band, Curriculum
from ..errors import ConfigError
from ..sampler import StartSampler
from ..task import OneMap, TaskSource

__all__ = ["CurriculumWrapper", "CurriculumHub", "CurriculumClient", "HubSync"]

# Mixed into the wrapper's seed so that its draws differ from the env's own np_random stream.
_SALT = 0x5EED_DC1
# Per-env band slot: low, high, stage, fresh (1 until a reset has used it), stale resets.
_LOW, _HIGH, _STAGE, _FRESH, _STALE = range(5)
_SLOT = 5
# Per-outcome record: low, high, success.
_REC = 3


def _release(view: memoryview, shm: SharedMemory, owner: bool) -> None:
    view.release()  # the mapping cannot close while a view of it exists
    shm.close()
    if owner:
        try:
            shm.unlink()
        except FileNotFoundError:
            pass


class _Board:
    """The shared block of a hub, float64 throughout: per env a band slot, then per env a ring
    of outcome records, then per env the number of records written.

    It lives in a named ``multiprocessing.shared_memory`` block and pickles as its name, so a
    client reaches a worker by any route (cloudpickled env factories included, with fork, spawn
    or forkserver) and attaches to the same memory there. The creating process unlinks the
    block when the board is garbage-collected, closed, or at exit.
    """

    def __init__(self, n_envs: int, ring: int, name: str | None = None):
        self.n_envs, self.ring = n_envs, ring
        self.records_at = n_envs * _SLOT
        self.written_at = self.records_at + n_envs * ring * _REC
        size = 8 * (self.written_at + n_envs)
        owner = name is None
        self.shm = SharedMemory(create=True, size=size) if owner else SharedMemory(name=name)
        self.view = self.shm.buf.cast("d")
        if owner:
            for k in range(self.written_at + n_envs):
                self.view[k] = 0.0
        self._finalizer = weakref.finalize(self, _release, self.view, self.shm, owner)

    def __reduce__(self):
        return _Board, (self.n_envs, self.ring, self.shm.name)

    def close(self) -> None:
        self._finalizer()

    @property
    def open(self) -> bool:
        return self._finalizer.alive


class CurriculumClient:
    """A worker's view of a :class:`CurriculumHub`: the band/update part of the curriculum
    protocol, over shared memory. Create it with :meth:`CurriculumHub.client` in the main
    process and hand it to a sub-env; it pickles as the name of the shared block."""

    def __init__(self, index: int, board: _Board, layer: str, mode: str):
        self.index = index
        self.layer = layer
        self.mode = mode
        self._board = board
        self._last: Band | None = None

    @property
    def stage(self) -> int:
        return int(self._board.view[self.index * _SLOT + _STAGE])

    def band(self) -> Band:
        v, s = self._board.view, self.index * _SLOT
        if not v[s + _FRESH]:
            v[s + _STALE] += 1
        v[s + _FRESH] = 0.0
        self._last = (float(v[s + _LOW]), float(v[s + _HIGH]))
        return self._last

    def update(self, success: bool, band: Band | None = None) -> None:
        band = band if band is not None else self._last
        if band is None:
            raise ConfigError("update: no band was handed out yet; call band() first")
        b = self._board
        v, count = b.view, b.written_at + self.index
        k = int(v[count])
        at = b.records_at + (self.index * b.ring + k % b.ring) * _REC
        v[at], v[at + 1], v[at + 2] = float(band[0]), float(band[1]), float(bool(success))
        # The counter moves after the record is complete: a reader never sees half a record.
        v[count] = k + 1


class CurriculumHub:
    """Owns a curriculum in the main process for envs that run elsewhere.

    Parameters
    ----------
    curriculum : Curriculum
    n_envs : int
        Number of sub-envs (clients).
    ring : int
        Outcomes an env may report between two :meth:`sync` calls without loss.

    Attributes
    ----------
    curriculum : Curriculum
    stale : int
        Resets that reused a band because no sync happened since the env's last reset (read
        from shared memory).
    dropped : int
        Outcomes lost because an env reported more than ``ring`` of them between syncs.

    Notes
    -----
    To checkpoint, save ``hub.curriculum.state_dict()``; the bands already handed to workers are
    not part of it (after a resume each env simply starts its next episode in a fresh band).
    No locks: a worker writes only during its own ``reset``/``step``, and :meth:`sync` runs in
    the main process between vector steps, so the two never overlap.
    """

    def __init__(self, curriculum: Curriculum, n_envs: int, *, ring: int = 64):
        if isinstance(n_envs, bool) or not isinstance(n_envs, int) or n_envs < 1:
            raise ConfigError(f"n_envs: must be an integer >= 1, got {n_envs!r}")
        if isinstance(ring, bool) or not isinstance(ring, int) or ring < 1:
            raise ConfigError(f"ring: must be an integer >= 1, got {ring!r}")
        self.curriculum = curriculum
        self.n_envs = n_envs
        self.ring = ring
        self._board = _Board(n_envs, ring)
        self._read = [0] * n_envs
        self.dropped = 0
        self._stage = curriculum.stage
        for i in range(n_envs):
            self._fill(i)

    def _fill(self, i: int) -> None:
        lo, hi = self.curriculum.band()
        v, s = self._board.view, i * _SLOT
        v[s + _LOW], v[s + _HIGH] = float(lo), float(hi)
        v[s + _STAGE] = float(self.curriculum.stage)
        v[s + _FRESH] = 1.0

    def client(self, index: int) -> CurriculumClient:
        """The handle for sub-env ``index`` (0 … n_envs - 1)."""
        if not (isinstance(index, int) and 0 <= index < self.n_envs):
            raise ConfigError(f"index: must be in 0 … {self.n_envs - 1}, got {index!r}")
        return CurriculumClient(index, self._board, self.curriculum.layer, self.curriculum.mode)

    def _view(self) -> memoryview:
        if not self._board.open:
            raise ConfigError("CurriculumHub: the hub is closed; create a new one")
        return self._board.view

    @property
    def stale(self) -> int:
        v = self._view()
        return int(sum(v[i * _SLOT + _STALE] for i in range(self.n_envs)))

    def sync(self) -> int:
        """Feed the outcomes reported since the last sync to the curriculum and refill the bands.

        Returns
        -------
        int
            The number of outcomes applied.
        """
        b = self._board
        v = self._view()
        applied = 0
        used = []
        for i in range(self.n_envs):
            w, r = int(v[b.written_at + i]), self._read[i]
            if w - r > self.ring:
                self.dropped += w - r - self.ring
                r = w - self.ring
            for k in range(r, w):
                at = b.records_at + (i * self.ring + k % self.ring) * _REC
                self.curriculum.update(bool(v[at + 2]), (v[at], v[at + 1]))
                applied += 1
            self._read[i] = w
            used.append(not v[i * _SLOT + _FRESH])
        stage = self.curriculum.stage
        for i in range(self.n_envs):
            if used[i] or stage != self._stage:
                self._fill(i)
        self._stage = stage
        return applied

    def close(self) -> None:
        """Free the shared memory (also done when the hub is garbage-collected or at exit)."""
        self._board.close()

    def wrap(self, envs: gymnasium.vector.VectorEnv) -> HubSync:
        """``envs`` with :meth:`sync` called after every ``reset`` and ``step``."""
        return HubSync(envs, self)


class HubSync(gymnasium.vector.VectorWrapper):
    """A vector env that calls :meth:`CurriculumHub.sync` after each ``reset`` and ``step``."""

    def __init__(self, env: gymnasium.vector.VectorEnv, hub: CurriculumHub):
        super().__init__(env)
        self.hub = hub

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        out = self.env.reset(seed=seed, options=options)
        self.hub.sync()
        return out

    def step(self, actions):
        out = self.env.step(actions)
        self.hub.sync()
        return out


class CurriculumWrapper(gymnasium.Wrapper):
    """Starts every episode in the curriculum's band and reports its success back.

    At each reset (autoresets of vector envs included) the wrapper asks the curriculum for a
    band, draws a task in it from the task source — the object's pose and, by default, the
    robot's pose next to it, as the env's own ``reset`` and the trainer do — and passes them on
    as ``reset(options={"object_pose": ..., "robot_pose": ...})``. When the episode ends it
    calls ``curriculum.update(success, band)`` with ``success = terminated and
    info["is_success"]`` (a time limit is never a success).

    Over many maps (a :class:`~dlmkit.many_maps.ManyMaps` source), a curriculum that chooses the
    map too (``next_map``: MLRN, FLRN, Syllabus's through ``SyllabusCurriculum``) is asked for
    the map before the band, the start is drawn on that map, and the outcome is reported with
    ``update(success, band, map_index=…)``; a curriculum over families is told each map's
    group first (``bind_groups``). Other curricula get a uniform map.

    Parameters
    ----------
    env : gymnasium.Env
        An env whose ``reset`` accepts ``object_pose`` (and ``robot_pose``) options.
    tasks : TaskSource or StartSampler
        Where starts are drawn (:mod:`dlmkit.task`; a pusher env's own is ``env.unwrapped.tasks``),
        or a sampler, whose map's :class:`~dlmkit.task.OneMap` places the robot by
        ``robot_options`` and ``tries``.
    curriculum : Curriculum or CurriculumClient
        The curriculum itself (one process) or a hub client (subprocess vector envs).
    place_robot : bool
        Also draw the robot's pose; False leaves it to the env.
    robot_options : mapping or None
        With a sampler: keyword arguments of :meth:`StartSampler.sample_robot` (``distance``,
        ``side``, …).
    tries : int
        With a sampler: object poses tried while no robot pose fits next to one.

    Attributes
    ----------
    rng : numpy.random.Generator or None
        The stream of the starts: seeded by ``reset(seed=...)``, mixed with a constant so that
        it differs from the env's own stream.

    Notes
    -----
    Sub-envs with different seeds draw different starts even when they hold copies of one
    source. A reset whose options already give ``object_pose`` or ``band`` is passed through
    untouched and its episode is not reported; an episode abandoned by a reset before it ended
    is not reported either. The reset info gains ``curriculum_band`` (low, high).
    """

    def __init__(
        self,
        env: gymnasium.Env,
        tasks: TaskSource | StartSampler,
        curriculum: Any,
        *,
        place_robot: bool = True,
        robot_options: Mapping[str, Any] | None = None,
        tries: int = 20,
    ):
        super().__init__(env)
        if isinstance(curriculum, CurriculumHub):
            raise ConfigError("curriculum: pass hub.client(i), not the hub itself")
        if not (hasattr(curriculum, "band") and hasattr(curriculum, "update")):
            raise ConfigError(
                f"curriculum: {curriculum!r} has no band()/update(); pass a "
                "dlmkit curriculum or a CurriculumHub client"
            )
        owner = getattr(curriculum, "owner_pid", None)
        if owner is not None and owner != os.getpid():
            warnings.warn(
                f"CurriculumWrapper: the curriculum was created in process {owner} and copied "
                f"into process {os.getpid()}; its updates will not reach the original. With "
                "subprocess vector envs, pass CurriculumHub(curriculum, n).client(i) instead",
                stacklevel=2,
            )
        if isinstance(tasks, StartSampler):
            tasks = OneMap.from_sampler(tasks, tries=tries, **dict(robot_options or {}))
        self.tasks = tasks
        self.curriculum = curriculum
        self.place_robot = bool(place_robot)
        self.rng: np.random.Generator | None = None
        self._band: Band | None = None
        self._map: int | None = None  # chosen by a curriculum over maps
        self._running = False
        groups = getattr(tasks, "groups", None)  # many maps
        self._n_maps = (
            None if groups is None or not hasattr(curriculum, "next_map") else len(groups)
        )
        bind = getattr(curriculum, "bind_groups", None)
        if self._n_maps is not None and bind is not None and curriculum.episode == 0:
            bind(groups)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            self.rng = np.random.default_rng([_SALT, int(seed)])
        elif self.rng is None:
            self.rng = np.random.default_rng()
        options = dict(options or {})
        self._band = None
        if "object_pose" not in options and "band" not in options:
            on = {}
            if self._n_maps is not None:
                self._map = int(self.curriculum.next_map(self._n_maps))
                on = {"map_index": self._map}
            lo, hi = self.curriculum.band()
            self._band = (float(lo), float(hi))
            task = self.tasks.draw(
                self._band,
                self.rng,
                layer=getattr(self.curriculum, "layer", None),
                mode=getattr(self.curriculum, "mode", None),
                robot=self.place_robot,
                **on,
            )
            options.update(task.options())
            if hasattr(self.tasks, "source_of"):  # many maps: the env plays the task's map
                options["map"] = task.map
        obs, info = self.env.reset(seed=seed, options=options)
        self._running = True
        if self._band is not None:
            info = {**info, "curriculum_band": np.array(self._band)}
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if (terminated or truncated) and self._running:
            self._running = False
            if self._band is not None:
                success = bool(terminated) and bool(info.get("is_success", False))
                on = {} if self._n_maps is None else {"map_index": self._map}
                self.curriculum.update(success, self._band, **on)
        return obs, reward, terminated, truncated, info
