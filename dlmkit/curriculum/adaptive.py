"""ADE, the paper's adaptive determining of training episodes (§VI-B, Algorithm 2).

Algorithm 2 as printed has slips (MOD where the text says quotient; it stops *before* the last
region). This follows the intent recorded in docs/design.md: the stage is ``i_ep div N_unit``; at
every stage boundary the stage is repeated while the mean of the last ``N_c`` outcomes is below
``P_success``; the bands are a uniform partition of the total DLM into ``N`` regions; training
ends when the last stage is passed.

Beyond the paper, ``gate="reachable"`` lowers the gate to what the stage has shown it can reach:
a fixed P that the learner cannot reach (a sparse reward) repeats the first stage for ever.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping
from typing import Any

from .base import (
    Band,
    CurriculumBase,
    check_choice,
    check_fraction,
    check_int,
    linear_epsilon,
    pack_state,
    unpack_state,
)

__all__ = ["AdaptiveCurriculum", "GATES"]

#: How a stage boundary is judged: the paper's fixed P, or P capped by the reachable success.
GATES = ("fixed", "reachable")

# The window mean is compared to P_success with this slack, so that 24/30 counts as reaching 0.8
# whatever the rounding of the two numbers.
_TOL = 1e-12


class AdaptiveCurriculum(CurriculumBase):
    """ADE: stages of ``n_unit`` episodes, each repeated until the recent success rate is high
    enough.

    Parameters
    ----------
    p_success : float
        Target success rate P_success in (0, 1]; the paper uses 0.8 (PP1) and 0.9 (PP2).
    n_unit : int
        Episodes per stage N_unit (paper: 500); also the period of the ε decay.
    n_c : int
        Number of most recent outcomes whose mean is compared to ``p_success`` (paper: 30).
        Before ``n_c`` outcomes exist, the missing ones count as failures, as the paper's
        zero-initialised array S_n does.
    regions : int
        Number N of equal bands of the layer, [n/N, (n+1)/N) for stage n (paper: 2).
    layer, mode : str
        How the sampler reads the bands (paper: the total DLM by value).
    epsilon : (float, float)
        ε decays linearly from the first to the second value over each unit of ``n_unit``
        episodes, and starts again when a stage starts or is repeated.
    max_episodes : int or None
        Stop after this many episodes even if the last stage was not passed (None: no cap, as in
        the paper; the presets cap PP1 at 1000 and PP2 at 2000, as the paper reports them).
    gate : {"fixed", "reachable"}
        ``"fixed"`` (the paper): a stage is passed when the window mean reaches ``p_success``.
        ``"reachable"``: it is passed at min(``p_success``, ``gate_ratio`` × best), where best
        is the highest window mean the stage has shown, over its repeats, once the window holds
        ``n_c`` of the stage's own outcomes. A stage is repeated only while the learner is below
        that share of its own best: in a slump, not merely short of a P it cannot reach. A
        stage that has shown no success at all (best 0) is passed.
    gate_ratio : float
        The share of the best in (0, 1] (``gate="reachable"`` only). A window of 30 outcomes is
        noisy and the best of a stage's windows is the luckiest of them, so a ratio near 1
        would repeat a stage at a steady success rate most of the time.

    Examples
    --------
    >>> ade = AdaptiveCurriculum(p_success=0.5, n_unit=4, n_c=2, regions=2)
    >>> ade.band(), ade.stage
    ((0.0, 0.5), 0)
    >>> for s in [0, 0, 0, 0]:  # the last two fail: stage 0 is repeated
    ...     ade.update(s)
    >>> ade.stage, ade.episode, ade.repeats
    (0, 4, 1)
    >>> for s in [0, 0, 1, 1]:  # the window is 1/1: on to stage 1
    ...     ade.update(s)
    >>> ade.stage, ade.band()
    (1, (0.5, 1.0))

    With the reachable gate a stage passes at half its best window mean (here 1/2 of 1/2),
    where P = 0.9 would repeat it:

    >>> ade = AdaptiveCurriculum(p_success=0.9, n_unit=4, n_c=2, gate="reachable")
    >>> for s in [1, 0, 1]:
    ...     ade.update(s)
    >>> ade.threshold()
    0.25
    >>> ade.update(0)
    >>> ade.stage, ade.repeats
    (1, 0)
    """

    restarts_exploration = True

    def __init__(
        self,
        *,
        p_success: float = 0.8,
        n_unit: int = 500,
        n_c: int = 30,
        regions: int = 2,
        layer: str = "total",
        mode: str = "value",
        epsilon: tuple[float, float] = (1.0, 0.1),
        max_episodes: int | None = None,
        gate: str = "fixed",
        gate_ratio: float = 0.5,
    ):
        self.p_success = check_fraction(p_success, "p_success", open_low=True)
        self.n_unit = check_int(n_unit, "n_unit")
        self.n_c = check_int(n_c, "n_c")
        self.regions = check_int(regions, "regions")
        super().__init__(layer, mode, epsilon, max_episodes)
        self._i_ep = 0  # the paper's episode index: rewound by n_unit when a stage repeats
        self._repeats = 0
        self._window: deque[bool] = deque(maxlen=self.n_c)
        self.gate = check_choice(gate, GATES, "gate")
        self.gate_ratio = check_fraction(gate_ratio, "gate_ratio", open_low=True)
        self._seen = 0  # outcomes since the stage began (its repeats included)
        self._best: float | None = None  # best window mean of the stage, once _seen >= n_c

    # -- protocol ---------------------------------------------------------------------------

    @property
    def stage(self) -> int:
        return min(self._i_ep // self.n_unit, self.regions - 1)

    @property
    def done(self) -> bool:
        return super().done or self._i_ep >= self.regions * self.n_unit

    def band(self) -> Band:
        n = self.stage
        return n / self.regions, (n + 1) / self.regions

    def update(self, success: bool, band: Band | None = None) -> None:
        # ``band`` is accepted for the protocol; ADE's gate looks at the last N_c outcomes
        # whatever band they came from, as in the paper.
        self._window.append(bool(success))
        self._episode += 1
        self._i_ep += 1
        self._seen += 1
        if self._seen >= self.n_c:
            self._best = max(self._best or 0.0, self.success_rate())
        if self._i_ep % self.n_unit == 0:
            if self.success_rate() < self.threshold() - _TOL:
                self._i_ep -= self.n_unit
                self._repeats += 1
            else:  # a new stage: its best is its own
                self._seen, self._best = 0, None

    def exploration(self) -> float:
        return linear_epsilon(self._i_ep % self.n_unit, self.n_unit, *self.epsilon)

    # -- extras -----------------------------------------------------------------------------

    @property
    def repeats(self) -> int:
        """How many times a stage was repeated."""
        return self._repeats

    def threshold(self) -> float:
        """The success rate that passes the current stage at its next boundary."""
        if self.gate == "fixed" or self._best is None:
            return self.p_success
        return min(self.p_success, self.gate_ratio * self._best)

    def success_rate(self) -> float:
        """Mean of the last ``n_c`` outcomes (missing ones count as failures)."""
        return sum(self._window) / self.n_c

    def config(self) -> dict[str, Any]:
        return {
            "p_success": self.p_success,
            "n_unit": self.n_unit,
            "n_c": self.n_c,
            "regions": self.regions,
            "layer": self.layer,
            "mode": self.mode,
            "epsilon": list(self.epsilon),
            "max_episodes": self.max_episodes,
            # only where it differs from the paper, so that older checkpoints still resume
            **({} if self.gate == "fixed" else {"gate": self.gate, "gate_ratio": self.gate_ratio}),
        }

    def state_dict(self) -> dict[str, Any]:
        return pack_state(
            type(self).__name__,
            self.config(),
            i_ep=self._i_ep,
            episode=self._episode,
            repeats=self._repeats,
            window=[int(s) for s in self._window],
            **({} if self.gate == "fixed" else {"seen": self._seen, "best": self._best}),
        )

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        s = unpack_state(state, type(self).__name__, self.config())
        self._i_ep = int(s["i_ep"])
        self._episode = int(s["episode"])
        self._repeats = int(s["repeats"])
        self._window = deque((bool(v) for v in s["window"]), maxlen=self.n_c)
        # only a reachable gate saves and reads these
        self._seen = int(s.get("seen", 0))
        self._best = None if s.get("best") is None else float(s["best"])

    def __repr__(self) -> str:
        return (
            f"AdaptiveCurriculum(p_success={self.p_success}, n_unit={self.n_unit}, "
            f"n_c={self.n_c}, regions={self.regions}, stage={self.stage}, "
            f"episode={self.episode})"
        )
