"""Syllabus interop: dlmkit's (map, DLM band) tasks for the curricula of Syllabus
(``pip install "dlmkit[syllabus]"``, syllabus-rl 0.7).

A *task* is (m, b): map m of a task source's list (:class:`dlmkit.many_maps.ManyMaps`, or the
one map of a :class:`dlmkit.task.OneMap`) and band b of the k equal bins of a DLM layer (the
total DLM by default, bins of equal area). Its index is m·k + b, the encoding of Syllabus's
``MultiDiscreteTaskSpace([M, k], flatten=True)`` (:class:`MapBands`).

* :class:`PusherTaskWrapper` is a Syllabus ``TaskWrapper`` round a
  :class:`~dlmkit.envs.PusherEnv`: ``reset(new_task=...)`` draws the start in that map and
  band with dlmkit's task source (``draw``), and every step reports ``info["task"]`` (the
  index) and ``info["task_completion"]`` (1 on success, -1 when the episode ends otherwise,
  0 meanwhile: the values Syllabus's evaluator counts).
* :class:`Learnability` is Syllabus's own ``Learnability`` (SFL's p(1 - p) over success rates
  that an ``Evaluator`` measures), with its distribution handed over as a list so that it
  samples under NumPy 2 (see Notes).
* :class:`GreedyEvaluator` measures those rates with dlmkit's Q-network, by Syllabus's own
  rollouts over every task (:func:`evaluation_envs`); :class:`TrainingOutcomes` reads them off
  the training episodes instead, for a trainer whose agent the curriculum cannot reach.

:class:`dlmkit.rl.syllabus.SyllabusCurriculum` turns a Syllabus curriculum of this task space
into a curriculum of dlmkit's trainer.

Notes
-----
Traps of syllabus-rl 0.7 that this module steps round:

* ``TaskWrapper.reset`` takes ``seed`` (else ``options``) as the new task when no ``new_task``
  is given, and the seed never reaches the env; :meth:`PusherTaskWrapper.reset` passes it on.
* ``TaskWrapper._task_completion`` is 1 at any episode end, a time-out included; here only a
  success is, and a failure is -1 (the evaluator counts an attempt only at 1 or below 0).
* ``Curriculum.sample`` tests ``task_dist != []``, which NumPy >= 2 rejects for the array that
  ``Learnability._sample_distribution`` returns (``ValueError: operands could not be
  broadcast``); and ``Learnability`` fails on the torch tensors that ``Evaluator`` returns
  (``np.argsort(tensor)[::-1]``). :class:`Learnability` and the evaluators here use lists and
  NumPy arrays.
* ``Learnability``'s default ``topk=1000`` puts equal weight on every task of a smaller space:
  it is then uniform sampling.
* Sampling (``Curriculum.sample``, ``GymnasiumEvaluationWrapper``'s task order) uses NumPy's
  global generator: seed it (``numpy.random.seed``) for repeatable runs.
* Importing ``syllabus.core`` makes a shared-memory block (``GymnasiumEvaluationWrapper``'s
  instance counter) that nothing unlinks, so the process ends with a resource_tracker warning
  of a leaked block. When this module is what first imports Syllabus, the block is unlinked
  at the process's exit.
"""

from __future__ import annotations

import atexit
import operator
import os
import sys
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium
import numpy as np

from ..curriculum.base import LAYERS, MODES, Band, check_choice, check_fraction, check_int
from ..errors import CheckpointError, ConfigError

_NUMPY_ERRORS = np.geterr()
_COUNTER_MADE_HERE = "syllabus.core.evaluator" not in sys.modules
from syllabus.core import Curriculum as SyllabusBase  # noqa: E402, F401  (for dlmkit.rl.syllabus)
from syllabus.core import Evaluator, GymnasiumEvaluationWrapper, TaskWrapper  # noqa: E402
from syllabus.curricula import Learnability as SyllabusLearnability  # noqa: E402
from syllabus.task_space import MultiDiscreteTaskSpace  # noqa: E402

# syllabus.curricula's PLR sampler calls np.seterr(all="raise") when it is imported, which
# would turn every harmless floating-point flag of the process (GEOS raises some) into an error
np.seterr(**_NUMPY_ERRORS)


def _unlink_counter(pid: int) -> None:
    """Unlink Syllabus's import-time counter block in the process that made it."""
    if os.getpid() != pid:
        return
    block = GymnasiumEvaluationWrapper.env_count.shm
    block.close()
    try:
        block.unlink()
    except FileNotFoundError:
        pass


if _COUNTER_MADE_HERE:
    atexit.register(_unlink_counter, os.getpid())

__all__ = [
    "MapBands",
    "PusherTaskWrapper",
    "Learnability",
    "GreedyEvaluator",
    "TrainingOutcomes",
    "evaluation_envs",
]

# Mixed into the wrapper's seed so that its draws differ from the env's own np_random stream.
_SALT = 0x5B11AB5


@dataclass(frozen=True)
class MapBands:
    """The (map, band) task space: ``maps`` maps times ``bands`` equal bins of a DLM layer.

    Examples
    --------
    >>> tasks = MapBands(maps=2, bands=3)
    >>> tasks.size, tasks.index(1, 2), tasks.task(5), tasks.band(1)
    (6, 5, (1, 2), (0.3333333333333333, 0.6666666666666666))
    >>> tasks.encode((0, 1)), tasks.encode(4)
    (1, 4)
    """

    maps: int
    bands: int
    names: tuple[str, ...] | None = None

    def __post_init__(self):
        check_int(self.maps, "maps")
        check_int(self.bands, "bands")
        if self.names is not None and len(self.names) != self.maps:
            raise ConfigError(f"names: {len(self.names)} names for {self.maps} maps")

    @classmethod
    def of(cls, source: Any, bands: int) -> MapBands:
        """The tasks of a :class:`~dlmkit.many_maps.ManyMaps` (its list of maps) or of a
        :class:`~dlmkit.task.OneMap` (one map)."""
        refs = getattr(source, "refs", None)
        if refs is not None:
            return cls(len(refs), bands, tuple(r.name for r in refs))
        return cls(1, bands, (source.map.name,))

    @property
    def size(self) -> int:
        """Number of tasks."""
        return self.maps * self.bands

    def index(self, m: int, b: int) -> int:
        """The index of task (m, b)."""
        if not (0 <= m < self.maps and 0 <= b < self.bands):
            raise ConfigError(
                f"task ({m}, {b}): not in the {self.maps} maps x {self.bands} bands of this space"
            )
        return int(m) * self.bands + int(b)

    def task(self, index: int) -> tuple[int, int]:
        """(map, band) of a task index."""
        index = int(index)
        if not 0 <= index < self.size:
            raise ConfigError(
                f"task {index}: not one of the {self.size} tasks (0..{self.size - 1})"
            )
        return divmod(index, self.bands)

    def encode(self, task: Any) -> int:
        """The index of a task given as an index or as a pair (map, band)."""
        if isinstance(task, (int, np.integer)) and not isinstance(task, bool):
            return self.index(*self.task(task))
        try:
            m, b = (operator.index(v) for v in task)
        except (TypeError, ValueError):
            raise ConfigError(
                f"task {task!r}: expected an index or a pair (map, band) of integers"
            ) from None
        return self.index(m, b)

    def band(self, b: int) -> Band:
        """The band [b / k, (b + 1) / k) of bin b."""
        return b / self.bands, (b + 1) / self.bands

    def band_index(self, band: Band) -> int:
        """The bin whose band is ``band``."""
        b = int(round(float(band[0]) * self.bands))
        if not (0 <= b < self.bands and np.isclose(float(band[1]), (b + 1) / self.bands)):
            raise ConfigError(f"band: {tuple(band)} is not one of the {self.bands} bins")
        return b

    def name(self, index: int) -> str:
        """``map-name [low, high)`` of a task."""
        m, b = self.task(index)
        lo, hi = self.band(b)
        label = self.names[m] if self.names is not None else f"map {m}"
        return f"{label} [{lo:.2f}, {hi:.2f})"

    def task_space(self) -> MultiDiscreteTaskSpace:
        """The Syllabus task space with the same indices (flattened: task i is index i)."""
        return MultiDiscreteTaskSpace([self.maps, self.bands], flatten=True)


def one_map(source: Any, m: int):
    """The one-map source of map m (a ManyMaps' :meth:`source`, or a OneMap itself)."""
    if hasattr(source, "source"):
        return source.source(m)
    if m != 0:
        raise ConfigError(f"map {m}: this task source has one map (0)")
    return source


def float_array(x: Any) -> Any:
    """An array-like (a torch tensor too) as a float ndarray; None stays None."""
    if x is None:
        return None
    if hasattr(x, "detach"):
        x = x.detach().cpu().numpy()
    return np.asarray(x, dtype=float)


class PusherTaskWrapper(TaskWrapper):
    """A Syllabus task env of the pusher: each task is a (map, band) of :class:`MapBands`.

    Parameters
    ----------
    env : gymnasium.Env
        A :class:`~dlmkit.envs.PusherEnv` (possibly wrapped) whose task source is ``source``.
    source : ManyMaps or OneMap, optional
        Where the starts are drawn (default: the env's own, ``env.unwrapped.tasks``).
    bands : int
        Equal bins of ``layer``.
    layer, mode : str
        How the sampler reads a band (:class:`dlmkit.sampler.StartSampler`); ``quantile`` bins
        hold equal numbers of start cells, so that none is empty on any map.
    seed : int, optional
        Seed of the start draws until ``reset(seed=...)``.

    Attributes
    ----------
    tasks : MapBands
    task_space : syllabus.task_space.MultiDiscreteTaskSpace
    task : (int, int)
        The current task (map, band), (0, 0) until one is given: the task as Syllabus's sync
        wrapper reads it back; ``info["task"]`` is its index, which the evaluator counts by.
    """

    def __init__(
        self,
        env: gymnasium.Env,
        source: Any = None,
        *,
        bands: int = 5,
        layer: str = "total",
        mode: str = "quantile",
        seed: int | None = None,
    ):
        super().__init__(env)
        self.source = source if source is not None else env.unwrapped.tasks
        self.tasks = MapBands.of(self.source, bands)
        self.task_space = self.tasks.task_space()
        self.layer = check_choice(layer, LAYERS, "layer")
        self.mode = check_choice(mode, MODES, "mode")
        self.task = (0, 0)
        self._rng = np.random.default_rng(None if seed is None else [seed, _SALT])

    def reset(
        self,
        *,
        seed: int | None = None,
        options: Mapping[str, Any] | None = None,
        new_task: Any = None,
    ) -> tuple[Any, dict[str, Any]]:
        """Start an episode of ``new_task`` (an index or a pair (map, band); default: the
        current task): the start is drawn in that band of that map, and the env plays it.

        Raises
        ------
        ConfigError
            For reset options (the task decides the start) or a task outside the space.
        """
        if options:
            raise ConfigError(
                f"reset options {sorted(options)}: the task wrapper draws the start from its "
                "task; pass new_task=(map, band) or its index instead"
            )
        if seed is not None:
            self._rng = np.random.default_rng([seed, _SALT])
        if new_task is not None:
            self.change_task(new_task)
        m, b = self.task
        start = one_map(self.source, m).draw(
            self.tasks.band(b), self._rng, layer=self.layer, mode=self.mode
        )
        obs, info = self.env.reset(seed=seed, options={**start.options(), "map": start.map})
        self.task_completion = 0.0
        info.update(task=self.tasks.index(m, b), task_completion=0.0, map_index=m, band_index=b)
        return obs, info

    def change_task(self, new_task: Any) -> None:
        """Play ``new_task`` (an index, or a pair (map, band) as in ``task_space.tasks``) from
        the next reset."""
        self.task = self.tasks.task(self.tasks.encode(new_task))

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = super().step(action)
        info["task"] = self.tasks.index(*self.task)
        return obs, reward, terminated, truncated, info

    def _task_completion(self, obs, rew, term, trunc, info) -> float:
        if term and info.get("is_success", False):
            return 1.0
        return -1.0 if term or trunc else 0.0


class Learnability(SyllabusLearnability):
    """Syllabus's ``Learnability`` curriculum, unchanged but for the types it hands on: its
    sampling distribution as a list (``Curriculum.sample`` of syllabus-rl 0.7 fails on the
    array under NumPy 2) and the evaluator's rates as NumPy arrays (it fails on torch
    tensors). Arguments as Syllabus's: ``Learnability(evaluator, task_space, topk=...,
    learnable_prob=..., sampling="topk" | "dist", eval_interval=..., eval_eps=...)``."""

    def eval_and_update(self, eval_eps=1):
        super().eval_and_update(eval_eps)
        for name in ("task_rates", "random_baseline", "normalized_task_success_rates"):
            setattr(self, name, float_array(getattr(self, name)))
        return self.task_rates

    def _sample_distribution(self) -> list[float]:
        return [float(p) for p in super()._sample_distribution()]


class GreedyEvaluator(Evaluator):
    """A Syllabus evaluator of a dlmkit Q-network: the greedy action of ``q(obs)``.

    Parameters
    ----------
    q : torch.nn.Module, optional
        Maps a batch of observations to Q-values (``DQNAgent.q``); may be bound later with
        :meth:`bind`. The evaluator reads the module as it is (no copy), between training
        steps.
    task_space : TaskSpace
    eval_envs : gymnasium.vector.VectorEnv
        Envs whose episodes report ``info["task"]`` and ``info["task_completion"]``
        (:func:`evaluation_envs`).

    Attributes
    ----------
    evaluations, episodes : int
        Evaluations run, and their test episodes in all.
    """

    def __init__(self, q: Any = None, *, task_space: Any, eval_envs: Any, device: str = "cpu"):
        super().__init__(
            q, device=device, copy_agent=False, task_space=task_space, eval_envs=eval_envs
        )
        self.evaluations = self.episodes = 0

    def bind(self, q: Any) -> None:
        """Evaluate ``q`` from now on."""
        self._agent_reference = self.agent = q

    def _get_action(self, state, recurrent_state=None, done=None):
        if self.agent is None:
            raise ConfigError("GreedyEvaluator: no Q-network to evaluate; call bind(q) first")
        return self.agent(state).argmax(1), None, {}

    def evaluate_agent(self, num_episodes=100, verbose=False, store_all=False):
        """Syllabus's rollouts (``num_episodes`` episodes over the eval envs), the success
        rates as NumPy arrays of shape (tasks,)."""
        returns, rates, final, data = super().evaluate_agent(num_episodes, False, store_all)
        self.evaluations += 1
        self.episodes += len(returns)
        return returns, float_array(rates), float_array(final), data


class TrainingOutcomes(Evaluator):
    """A Syllabus evaluator that runs nothing: each task's success rate is the mean of its last
    ``window`` training episodes (:meth:`record`), ``untried`` while it has none.

    For a trainer whose agent the curriculum cannot reach (dlmkit's); Syllabus's
    ``Learnability`` then re-reads the rates every ``eval_interval`` episodes, as it would
    after its own rollouts.
    """

    def __init__(self, task_space: Any, *, window: int = 20, untried: float = 0.5):
        super().__init__(None, copy_agent=False, task_space=task_space)
        self.window = check_int(window, "window")
        self.untried = check_fraction(untried, "untried")
        self._outcomes = [deque(maxlen=self.window) for _ in range(task_space.num_tasks)]

    def record(self, task: int, success: bool) -> None:
        """An episode of ``task`` ended."""
        self._outcomes[int(task)].append(bool(success))

    def rates(self) -> np.ndarray:
        """ndarray of shape (tasks,): each task's windowed success rate."""
        return np.array([np.mean(o) if o else self.untried for o in self._outcomes], float)

    def evaluate_agent(self, num_episodes=0, verbose=False, store_all=False):
        r = self.rates()
        return [], r, r.copy(), {}

    def state(self) -> list[list[int]]:
        return [[int(s) for s in o] for o in self._outcomes]

    def load_state(self, state: Sequence[Sequence[int]]) -> None:
        if len(state) != len(self._outcomes) or any(len(o) > self.window for o in state):
            raise CheckpointError(
                f"curriculum state: {len(state)} task windows do not fit {len(self._outcomes)} "
                f"tasks of window {self.window}"
            )
        self._outcomes = [deque((bool(s) for s in o), maxlen=self.window) for o in state]


def evaluation_envs(
    make_env: Callable[[], gymnasium.Env], task_space: Any, *, seed: int | None = None
) -> gymnasium.vector.SyncVectorEnv:
    """Syllabus's evaluation envs for :class:`GreedyEvaluator`: ``make_env()`` (a
    :class:`PusherTaskWrapper`) in Syllabus's ``GymnasiumEvaluationWrapper``, which plays the
    tasks in turn, in a one-env ``SyncVectorEnv``; ``seed`` fixes their start draws."""

    def make() -> gymnasium.Env:
        return GymnasiumEvaluationWrapper(make_env(), task_space=task_space, randomize_order=False)

    envs = gymnasium.vector.SyncVectorEnv([make])
    if seed is not None:
        envs.reset(seed=seed)
    return envs
