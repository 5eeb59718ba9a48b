"""A Syllabus curriculum (syllabus-rl 0.7, ``pip install "dlmkit[syllabus]"``) as a dlmkit
curriculum, for dlmkit's trainer: its tasks are the (map, band) tasks of
:mod:`dlmkit.envs.syllabus`.

:class:`SyllabusCurriculum` follows dlmkit's curriculum protocol (``band()`` / ``update()``) and
also says which map the next episode plays (``next_map()``), which the trainer asks before
each episode. With Syllabus's Learnability measured on the training episodes::

    from dlmkit.envs.syllabus import Learnability, MapBands, TrainingOutcomes
    from dlmkit.rl.starts import ManyMapsTask
    from dlmkit.rl.syllabus import SyllabusCurriculum
    from dlmkit.rl.trainer import train

    task = ManyMapsTask(config)                      # config.maps, e.g. ("rooms:4@1",)
    tasks = MapBands.of(task.source, bands=5)
    space = tasks.task_space()
    learn = Learnability(TrainingOutcomes(space), space, sampling="topk", topk=5,
                         learnable_prob=0.8, eval_interval=20)
    curriculum = SyllabusCurriculum(learn, tasks, seed=config.seed)
    train(config, out, curriculum=curriculum, starts=task, env_factory=task.env_factory)

Syllabus samples with NumPy's global generator; the curriculum gives it a stream of its own
(saved in its state, so that a resumed run draws the same tasks) and leaves the global one as
it was. Syllabus has no state API: the state saves ``Learnability``'s attributes by name.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from contextlib import contextmanager
from typing import Any

import numpy as np

from ..curriculum.base import (
    Band,
    CurriculumBase,
    check_int,
    linear_epsilon,
    pack_state,
    unpack_state,
)
from ..envs.syllabus import (  # first: it imports Syllabus with numpy's error state kept
    GreedyEvaluator,
    Learnability,
    MapBands,
    SyllabusBase,
    SyllabusLearnability,
    TrainingOutcomes,
    float_array,
)
from ..errors import ConfigError

__all__ = ["SyllabusCurriculum"]

# The attributes of Syllabus's Learnability that make its state (it has no state API).
_LEARNABILITY_STATE = (
    "completed_tasks",
    "completed_episodes",
    "current_steps",
    "task_rates",
    "random_baseline",
    "normalized_task_success_rates",
    "task_dist",
    "_stale_dist",
)


class SyllabusCurriculum(CurriculumBase):
    """A Syllabus curriculum over (map, band) tasks, as a dlmkit curriculum.

    Before each episode, :meth:`band` and :meth:`next_map` (in either order) read one task the
    Syllabus curriculum ``sample``\\ s; after it, :meth:`update` reports the outcome with
    Syllabus's ``update_task_progress(task, success)`` and ``update_on_episode(return, length,
    task, success)`` (and to a :class:`TrainingOutcomes` evaluator first).

    Parameters
    ----------
    curriculum : syllabus.core.Curriculum
        Over ``tasks.task_space()`` (e.g. :class:`Learnability`, ``DomainRandomization``).
    tasks : MapBands
    layer, mode : str
        How the trainer's sampler reads the bands.
    max_episodes : int or None
        Training budget (None: the trainer's).
    epsilon, epsilon_episodes
        ε decays linearly over ``epsilon_episodes`` episodes.
    seed : int or None
        Seed of the NumPy stream Syllabus samples with.
    """

    restarts_exploration = False

    def __init__(
        self,
        curriculum: SyllabusBase,
        tasks: MapBands,
        *,
        layer: str = "total",
        mode: str = "quantile",
        max_episodes: int | None = None,
        epsilon: tuple[float, float] = (1.0, 0.1),
        epsilon_episodes: int = 500,
        seed: int | None = None,
    ):
        _check_curriculum(curriculum, tasks)
        self.curriculum, self.tasks = curriculum, tasks
        super().__init__(layer, mode, epsilon, max_episodes)
        self.epsilon_episodes = check_int(epsilon_episodes, "epsilon_episodes")
        self._np_state = np.random.RandomState(seed).get_state()
        self._pending: list[list] = []  # [task, band read, map read] handed out, not reported
        self._warned = False

    # -- drawing --------------------------------------------------------------------------

    @contextmanager
    def _stream(self):
        """Run Syllabus on this curriculum's NumPy stream, the global one left as it was."""
        outer = np.random.get_state()
        np.random.set_state(self._np_state)
        try:
            yield
        finally:
            self._np_state = np.random.get_state()
            np.random.set_state(outer)

    def _next(self, slot: int) -> list:
        """The handed-out task whose band (slot 1) or map (slot 2) is still to be read, else a
        newly sampled one."""
        if self._pending and not self._pending[-1][slot]:
            entry = self._pending[-1]
        else:
            with self._stream():
                task = self.tasks.encode(self.curriculum.sample(k=1)[0])
            entry = [task, False, False]
            self._pending.append(entry)
        entry[slot] = True
        return entry

    def band(self) -> Band:
        """The band of the next episode's task."""
        return self.tasks.band(self.tasks.task(self._next(1)[0])[1])

    def next_map(self, n_maps: int | None = None) -> int:
        """The map index (in the task source's list of ``n_maps``) of the next episode's
        task."""
        if n_maps is not None and n_maps != self.tasks.maps:
            raise ConfigError(
                f"next_map: the run has {n_maps} maps, the curriculum's tasks {self.tasks.maps}; "
                "build MapBands of the run's task source"
            )
        return self.tasks.task(self._next(2)[0])[0]

    def update(
        self,
        success: bool,
        band: Band | None = None,
        *,
        map_index: int | None = None,
        steps: int = 0,
        ret: float | None = None,
    ) -> None:
        """Report an episode: its band and map (default: the oldest handed-out task of that
        band, or the last one handed out), its length and return where known."""
        task = self._match(band, map_index)
        ev = getattr(self.curriculum, "evaluator", None)
        with self._stream():
            if isinstance(ev, TrainingOutcomes):
                ev.record(task, success)
            self.curriculum.update_task_progress(task, float(success))
            r = float(success) if ret is None else float(ret)
            self.curriculum.update_on_episode(r, int(steps), task, float(success))
        self._episode += 1

    def _match(self, band: Band | None, m: int | None) -> int:
        if band is None and m is None:
            if not self._pending:
                raise ConfigError("update: no task was handed out; call band() first")
            entry = self._pending.pop()
        else:
            b = None if band is None else self.tasks.band_index(band)
            found = [
                e
                for e in self._pending
                if (b is None or self.tasks.task(e[0])[1] == b)
                and (m is None or self.tasks.task(e[0])[0] == m)
            ]
            if not found:
                if b is None or m is None:
                    raise ConfigError(f"update: no handed-out task has band {band}, map {m}")
                return self.tasks.index(m, b)
            entry = found[0]
            self._pending.remove(entry)
        if not entry[2] and not self._warned and self.tasks.maps > 1:
            self._warned = True
            warnings.warn(
                "SyllabusCurriculum: the map of a task was never read (next_map()), so its "
                "outcome is credited to a map the episode may not have played; call next_map() "
                "before each episode, as dlmkit's trainer does",
                stacklevel=2,
            )
        return entry[0]

    def attach(self, q: Any) -> None:
        """Hand the learner's Q-network to a :class:`GreedyEvaluator` (a no-op otherwise)."""
        ev = getattr(self.curriculum, "evaluator", None)
        if isinstance(ev, GreedyEvaluator):
            ev.bind(q)

    # -- reading --------------------------------------------------------------------------

    def probabilities(self) -> np.ndarray:
        """ndarray of shape (tasks,): the Syllabus curriculum's sampling distribution (uniform
        where it keeps none)."""
        with self._stream():
            try:
                p = np.asarray(self.curriculum._sample_distribution(), float)
            except NotImplementedError:
                p = np.array([])
        return p if p.size == self.tasks.size else np.full(self.tasks.size, 1 / self.tasks.size)

    @property
    def stage(self) -> int:
        """The most probable task."""
        return int(np.argmax(self.probabilities()))

    def exploration(self) -> float:
        return linear_epsilon(self._episode, self.epsilon_episodes, *self.epsilon)

    # -- state ----------------------------------------------------------------------------

    def config(self) -> dict[str, Any]:
        return {
            "curriculum": type(self.curriculum).__name__,
            "maps": self.tasks.maps,
            "bands": self.tasks.bands,
            "layer": self.layer,
            "mode": self.mode,
            "epsilon": list(self.epsilon),
            "epsilon_episodes": self.epsilon_episodes,
            "max_episodes": self.max_episodes,
        }

    def state_dict(self) -> dict[str, Any]:
        c = self.curriculum
        ev = getattr(c, "evaluator", None)
        name, keys, pos, has_gauss, cached = self._np_state
        return pack_state(
            type(self).__name__,
            self.config(),
            episode=self._episode,
            pending=[[int(t), bool(a), bool(b)] for t, a, b in self._pending],
            stream=[name, [int(k) for k in keys], int(pos), int(has_gauss), float(cached)],
            syllabus={k: _plain(getattr(c, k)) for k in _LEARNABILITY_STATE if hasattr(c, k)},
            outcomes=ev.state() if isinstance(ev, TrainingOutcomes) else None,
        )

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        s = unpack_state(state, type(self).__name__, self.config())
        name, keys, pos, has_gauss, cached = s["stream"]
        self._np_state = (name, np.array(keys, np.uint32), pos, has_gauss, cached)
        self._pending = [[int(t), bool(a), bool(b)] for t, a, b in s["pending"]]
        self._episode = int(s["episode"])
        for k, v in s["syllabus"].items():
            setattr(self.curriculum, k, _unplain(v))
        ev = getattr(self.curriculum, "evaluator", None)
        if s["outcomes"] is not None and isinstance(ev, TrainingOutcomes):
            ev.load_state(s["outcomes"])

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}({type(self.curriculum).__name__}, tasks={self.tasks.size}, "
            f"episode={self.episode})"
        )


def _check_curriculum(curriculum: Any, tasks: MapBands) -> None:
    if not isinstance(curriculum, SyllabusBase):
        raise ConfigError(
            f"curriculum: expected a Syllabus curriculum, got {type(curriculum).__name__}"
        )
    if curriculum.num_tasks != tasks.size:
        raise ConfigError(
            f"curriculum: its task space has {curriculum.num_tasks} tasks, the maps and bands "
            f"{tasks.size}; build it on tasks.task_space()"
        )
    if isinstance(curriculum, SyllabusLearnability):
        if not isinstance(curriculum, Learnability):
            raise ConfigError(
                "curriculum: syllabus.curricula.Learnability cannot sample under NumPy 2 "
                "(syllabus-rl 0.7); use dlmkit.envs.syllabus.Learnability, the same curriculum"
            )
        if curriculum.sampling == "topk" and curriculum.k >= tasks.size:
            warnings.warn(
                f"Learnability: topk={curriculum.k} of {tasks.size} tasks weighs every task "
                "alike, which is uniform sampling; pass a smaller topk or sampling='dist'",
                stacklevel=3,
            )


def _plain(x: Any) -> Any:
    """A Syllabus attribute as JSON data: arrays and tensors as {"array": [...]}."""
    if x is None or isinstance(x, (bool, int, float, str)):
        return x
    if isinstance(x, (np.integer, np.floating, np.bool_)):
        return x.item()
    return {"array": float_array(x).tolist()}


def _unplain(x: Any) -> Any:
    return np.array(x["array"], float) if isinstance(x, Mapping) else x
