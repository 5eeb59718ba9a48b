"""Named curricula: the paper's Table 4 (NC, UU1 … CCD3, PP1, PP2) and dlmkit's own (PP1Q,
PP2Q, GS, PP1A, PP1QA, LRN, REV, MLRN, FLRN, FDR).

Manual names are partition + lengths: U / CV / CC (uniform, convex, concave region partition,
eq. 12) followed by U1, U2 (uniform lengths), I1–I3 (increasing), D1–D3 (decreasing).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ..errors import ConfigError
from .adaptive import AdaptiveCurriculum
from .base import Curriculum
from .binned import BinnedCurriculum
from .family_learnability import FamilyLearnability
from .goodstarts import GoodStartsCurriculum
from .learnability import LearnabilityCurriculum
from .manual import ManualCurriculum, NoCurriculum
from .map_learnability import MapLearnability
from .reverse import ReverseCurriculum

__all__ = ["PARTITION_CODES", "LENGTH_CODES", "preset", "preset_names"]

#: Table 4, "Region partition" column.
PARTITION_CODES: dict[str, str] = {"U": "uniform", "CV": "convex", "CC": "concave"}

#: Table 4, "Episode Type / Length" columns.
LENGTH_CODES: dict[str, tuple[int, ...]] = {
    "U1": (500, 500),
    "U2": (250, 250, 250, 250),
    "I1": (300, 700),
    "I2": (50, 150, 300, 500),
    "I3": (100, 200, 300, 400),
    "D1": (700, 300),
    "D2": (500, 300, 150, 50),
    "D3": (400, 300, 200, 100),
}

# The paper's training budget for every fixed schedule, and its ε unit (N_unit = 500).
_EPISODES = 1000
_N_UNIT = 500


#: dlmkit's own presets, after the paper's.
_OWN = ("PP1Q", "PP2Q", "GS", "PP1A", "PP1QA", "LRN", "REV", "MLRN", "FLRN", "FDR")

#: dlmkit's presets that are a curriculum at its defaults, seeded, with the paper's budget.
_SEEDED: dict[str, type[BinnedCurriculum]] = {
    "GS": GoodStartsCurriculum,
    "LRN": LearnabilityCurriculum,
    "REV": ReverseCurriculum,
    "MLRN": MapLearnability,
    "FLRN": FamilyLearnability,
}


def preset_names(*, paper_only: bool = False) -> list[str]:
    """All preset names, in the order of Table 4, then dlmkit's own (``paper_only``: Table 4's
    27 rows alone)."""
    manual = [p + code for p in PARTITION_CODES for code in LENGTH_CODES]
    paper = ["NC", *manual, "PP1", "PP2"]
    return paper if paper_only else [*paper, *_OWN]


def preset(
    name: str,
    *,
    episodes: int | None = None,
    epsilon: tuple[float, float] | None = None,
    seed: int | Sequence[int] | None = None,
    **overrides: Any,
) -> Curriculum:
    """The curriculum of a Table 4 row (or dlmkit's own), built afresh: the one place where a
    preset's bands, training budget and ε schedule are set.

    Parameters
    ----------
    name : str
        ``NC``, ``UU1`` … ``CCD3``, ``PP1``, ``PP2``, or one of dlmkit's own: ``PP1Q``,
        ``PP2Q``, ``GS``, ``PP1A``, ``PP1QA``, ``LRN``, ``REV``, ``MLRN``, ``FLRN``, ``FDR``.
    episodes : int, optional
        The training budget; default the paper's: 1000 episodes, 2000 for PP2 and PP2Q. A
        manual schedule shorter than the budget keeps its last band; ADE stops at the budget
        or when its last stage is passed, whichever comes first.
    epsilon : (float, float), optional
        Start and end of every linear ε decay (default 1.0 -> 0.1).
    seed : int or sequence of int, optional
        Seed of the curriculum's own random stream, for the presets that draw (``GS``,
        ``LRN``, ``REV``, ``MLRN``, ``FLRN``, ``FDR``); the others are deterministic and take none.
        None draws fresh entropy: give one for a run that can be remade (``dlmkit train``
        derives it from its ``--seed``).
    **overrides
        Keyword arguments passed on to the curriculum's constructor.

    Notes
    -----
    ``NC`` decays ε over each 500 episodes, the same schedule as PP1 when no stage repeats;
    manual presets restart ε with every stage. ``PP1Q`` and ``PP2Q`` are PP1 and PP2 with
    regions of equal area (quantiles of the total DLM) instead of equal value: the other
    reading of the paper's "uniformly partitioned by the size of the whole environment".
    ``GS`` is :class:`GoodStartsCurriculum`. ``PP1A`` and ``PP1QA`` are PP1 and PP1Q with the
    reachable gate of :class:`AdaptiveCurriculum` (``gate="reachable"``, ratio 0.5). ``LRN``
    is :class:`LearnabilityCurriculum` (10 equal-area bins of the total DLM sampled by
    p(1 - p)), ``REV`` is :class:`ReverseCurriculum` (10 equal-area bins of the DDLM opened from
    the goal outward). ``MLRN`` is :class:`MapLearnability`: (map, bin) tasks of a
    many-maps run by p(1 - p), with a share of fresh maps; ``FLRN`` is
    :class:`FamilyLearnability`: (family, bin) tasks by p(1 - p), a map of the family uniformly.
    ``FDR`` is FLRN drawing every task uniformly (``explore=1``): a family uniformly, a map of
    it uniformly, a start uniformly (the bins hold equal numbers of start cells). It is domain
    randomisation balanced over families, the control that tells FLRN's learnability apart
    from its balancing of families when a run's families have unequal numbers of maps.

    Raises
    ------
    ConfigError
        For an unknown name (the message lists the valid ones).

    Examples
    --------
    >>> c = preset("CVI2")
    >>> c.lengths, [round(b, 4) for b in c.bounds], c.layer, c.episodes
    ((50, 150, 300, 500), [0.0, 0.0625, 0.25, 0.5625, 1.0], 'euclidean', 1000)
    >>> preset("PP2").p_success, preset("PP2").episodes, preset("NC", episodes=2000).episodes
    (0.9, 2000, 2000)
    """
    key = name.strip().upper() if isinstance(name, str) else name
    common: dict[str, Any] = {} if epsilon is None else {"epsilon": tuple(epsilon)}
    if key == "NC":
        return NoCurriculum(
            **{"episodes": episodes or _EPISODES, "epsilon_period": _N_UNIT, **common, **overrides}
        )
    if key in ("PP1", "PP2", "PP1Q", "PP2Q"):
        p = 0.8 if key.startswith("PP1") else 0.9
        mode = "quantile" if key.endswith("Q") else "value"
        budget = episodes or (_EPISODES if key.startswith("PP1") else 2 * _EPISODES)
        return AdaptiveCurriculum(
            **{
                "p_success": p,
                "n_unit": _N_UNIT,
                "n_c": 30,
                "regions": 2,
                "mode": mode,
                "max_episodes": budget,
                **common,
                **overrides,
            }
        )
    if key in ("PP1A", "PP1QA"):
        return preset(
            key[:-1], episodes=episodes, epsilon=epsilon, **{"gate": "reachable", **overrides}
        )
    if key == "FDR":
        return preset(
            "FLRN", episodes=episodes, epsilon=epsilon, seed=seed, **{"explore": 1.0, **overrides}
        )
    if isinstance(key, str) and key in _SEEDED:
        return _SEEDED[key](
            **{"max_episodes": episodes or _EPISODES, "seed": seed, **common, **overrides}
        )
    for code, partition in PARTITION_CODES.items():
        if isinstance(key, str) and key.startswith(code) and key[len(code) :] in LENGTH_CODES:
            return ManualCurriculum(
                LENGTH_CODES[key[len(code) :]],
                partition,
                **{"episodes": episodes, **common, **overrides},
            )
    raise ConfigError(
        f"curriculum: unknown preset {name!r}; choose one of {', '.join(preset_names())}"
    )
