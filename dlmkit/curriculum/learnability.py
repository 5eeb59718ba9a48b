"""Sampling for learnability: tasks drawn in proportion to p(1 - p) of their recent success.

SFL ("No Regrets", Rutherford et al. 2024) trains on the levels whose success rate p makes
p(1 - p) large: those the agent solves sometimes, neither never nor always. Here a task is a key
with a window of its recent outcomes; p is estimated with a Beta prior, so an untried task
(p = 1/2 under the default prior) has the highest weight and is tried soon. A uniform share of
the draws keeps every task's estimate fresh.

:class:`LearnabilityCurriculum` keys its tasks on the bins of a DLM layer, so it drives the
same trainers as every other curriculum (``band()`` / ``update()``). Its task space is a dict
key -> outcomes with :meth:`~LearnabilityCurriculum.add_task`, :meth:`sample_task` and
:meth:`record`; a subclass may key on anything JSON can carry back, e.g. (map id, bin), and add
the keys of a fresh map as it arrives.
"""

from __future__ import annotations

import json
import math
from collections.abc import Hashable, Mapping
from typing import Any

import numpy as np

from ..errors import ConfigError
from .base import Band, check_fraction
from .binned import BinnedCurriculum, decode_key, encode_key

__all__ = ["LearnabilityCurriculum", "learnability"]


def learnability(successes: Any, trials: Any, prior: tuple[float, float] = (1.0, 1.0)) -> Any:
    """p(1 - p) with p = (successes + a) / (trials + a + b), the posterior mean under a
    Beta(a, b) prior.

    Parameters
    ----------
    successes, trials : int or ndarray
        Outcomes in each task's window.
    prior : (float, float)
        Pseudo-successes a and pseudo-failures b, both > 0.

    Returns
    -------
    float or ndarray
        The learnability of each task, in (0, 1/4].

    Examples
    --------
    >>> learnability([0, 3, 0], [0, 8, 8]).round(4).tolist()  # p = 1/2, 4/10, 1/10
    [0.25, 0.24, 0.09]
    """
    a, b = prior
    p = (np.asarray(successes, float) + a) / (np.asarray(trials, float) + a + b)
    return p * (1.0 - p)


class LearnabilityCurriculum(BinnedCurriculum):
    """Draw each episode's task (a bin of a DLM layer) with probability ∝ p(1 - p).

    Each draw is uniform over the tasks with probability ``explore``, else in proportion to the
    learnability p(1 - p) of the task's windowed success rate (see :func:`learnability`)::

        P(task k) = explore / K + (1 - explore) * w_k / sum(w),   w = p (1 - p)

    Parameters
    ----------
    bins : int
        Number of equal bins of [0, 1]: the tasks 0 … bins - 1 of :meth:`band`. A resolution of
        the difficulty axis, not a schedule.
    window : int
        Outcomes kept per task; older ones are forgotten, so p follows the learner.
    prior : (float, float)
        Beta(a, b) pseudo-counts added to each window's successes and failures. (1, 1) rates an
        untried task at p = 1/2, the largest weight: new tasks are tried first, and no task's
        weight is ever 0.
    explore : float
        Share of draws that are uniform over the tasks (0.2, as GS and ALP-GMM): it revisits
        tasks whose estimate is stale, e.g. one given up as hopeless that has become learnable.
    layer, mode : str
        How the sampler reads the bins; quantile bins hold equal numbers of start cells.
    epsilon : (float, float)
        ε decays linearly from the first to the second value over ``epsilon_episodes``.
    epsilon_episodes : int
    max_episodes : int or None
        Training budget; None: no end of its own (the caller's budget decides).
    seed : int or None
        Seed of the curriculum's own ``numpy.random.Generator``; the draws depend on nothing
        else.

    Examples
    --------
    >>> c = LearnabilityCurriculum(bins=2, window=4, explore=0.0, seed=0)
    >>> c.weights().round(4).tolist()  # nothing tried yet: p = 1/2 everywhere
    [0.25, 0.25]
    >>> for s in (1, 1, 1, 1):
    ...     c.record(0, s)
    >>> c.probabilities().round(4).tolist()  # bin 0 mastered: p = 5/6, w = 5/36
    [0.3571, 0.6429]
    >>> c.band_of(1)
    (0.5, 1.0)
    """

    def __init__(
        self,
        *,
        bins: int = 10,
        window: int = 20,
        prior: tuple[float, float] = (1.0, 1.0),
        explore: float = 0.2,
        layer: str = "total",
        mode: str = "quantile",
        epsilon: tuple[float, float] = (1.0, 0.1),
        epsilon_episodes: int = 500,
        max_episodes: int | None = None,
        seed: int | None = None,
    ):
        super().__init__(bins, window, layer, mode, epsilon, epsilon_episodes, max_episodes, seed)
        self.prior = _check_prior(prior)
        self.explore = check_fraction(explore, "explore")
        for b in range(self.bins):
            self.add_task(b)

    # -- the task space ---------------------------------------------------------------------

    @property
    def tasks(self) -> list[Hashable]:
        """The task keys, in the order they were added."""
        return list(self._windows)

    def add_task(self, key: Hashable) -> None:
        """Add a task with no outcomes yet (its weight is the prior's).

        Raises
        ------
        ConfigError
            If the key is already there, or JSON cannot carry it back unchanged (keys are ints,
            strings, or tuples of them, so that the state resumes exactly).
        """
        if not _json_key(key):
            raise ConfigError(
                f"task key {key!r}: use ints, strings or tuples of them (the curriculum state is "
                "saved as JSON)"
            )
        if key in self._windows:
            raise ConfigError(f"task key {key!r}: already a task of this curriculum")
        self._windows[key] = self._new_window()

    def success_estimates(self) -> np.ndarray:
        """ndarray of shape (K,): each task's p = (s + a) / (n + a + b)."""
        s, n = self.counts()
        a, b = self.prior
        return (s + a) / (n + a + b)

    def weights(self) -> np.ndarray:
        """ndarray of shape (K,): each task's learnability p(1 - p)."""
        return learnability(*self.counts(), self.prior)

    def probabilities(self) -> np.ndarray:
        """ndarray of shape (K,): the probability that the next draw is each task."""
        w = self.weights()
        return self.explore / w.size + (1.0 - self.explore) * w / w.sum()

    def sample_task(self) -> Hashable:
        """Draw a task key (one uniform number from the curriculum's generator)."""
        if not self._windows:
            raise ConfigError("sample_task: the curriculum has no tasks; add_task() first")
        cdf = np.cumsum(self.probabilities())
        k = int(np.searchsorted(cdf, self._rng.random() * cdf[-1], side="right"))
        return self.tasks[min(k, len(cdf) - 1)]

    def record(self, key: Hashable, success: bool) -> None:
        """Record an episode's outcome for task ``key``."""
        if key not in self._windows:
            raise ConfigError(f"record: {key!r} is not a task of this curriculum; add_task() it")
        self._record(key, success)

    # -- protocol ---------------------------------------------------------------------------

    @property
    def stage(self) -> int:
        """The position of the most learnable task (the first of equals)."""
        return int(np.argmax(self.weights()))

    def band(self) -> Band:
        self._last = self.sample_task()
        return self.band_of(self._last)

    def update(self, success: bool, band: Band | None = None) -> None:
        self.record(self._key(band), success)  # through record(), which a subclass may extend

    # -- state ------------------------------------------------------------------------------

    def config(self) -> dict[str, Any]:
        return {
            "bins": self.bins,
            "window": self.window,
            "prior": list(self.prior),
            "explore": self.explore,
            **super().config(),
        }

    def state_dict(self) -> dict[str, Any]:
        saved = zip(self._windows, self._saved_windows(), strict=True)
        return self._pack(tasks=[[encode_key(k), o] for k, o in saved])

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        s = self._unpack(state)
        windows = {decode_key(k): self._loaded_window(f"task {k!r}", o) for k, o in s["tasks"]}
        self._resume(s, windows)

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(bins={self.bins}, tasks={len(self._windows)}, "
            f"episode={self.episode})"
        )


def _json_key(key: Any) -> bool:
    """Whether JSON carries ``key`` back as the same key."""
    if not isinstance(key, Hashable):
        return False
    try:
        back = decode_key(json.loads(json.dumps(encode_key(key))))
    except (TypeError, ValueError):
        return False
    return type(back) is type(key) and back == key


def _check_prior(prior: Any) -> tuple[float, float]:
    ok = isinstance(prior, (tuple, list)) and len(prior) == 2
    if ok:
        ok = all(
            not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v) and v > 0
            for v in prior
        )
    if not ok:
        raise ConfigError(f"prior: expected two pseudo-counts (a, b), both > 0, got {prior!r}")
    return float(prior[0]), float(prior[1])
