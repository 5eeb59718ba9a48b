"""Curricula over difficulty bands: which band ``[low, high)`` of a DLM layer each episode's
start is drawn from.

Every curriculum follows :class:`Curriculum`: ``band()`` before an episode, ``update(success)``
after it, ``done``, ``stage``, ``episode``, ``exploration()``, and ``state_dict()`` /
``load_state_dict()`` for exact resume. ``layer`` and ``mode`` tell the sampler how to read the
band. Plain Python and NumPy only: no torch, gymnasium or pymunk.

- :class:`NoCurriculum`: the whole map every episode (paper: NC).
- :class:`ManualCurriculum`: fixed bands and stage lengths (paper: UU1 … CCD3).
- :class:`AdaptiveCurriculum`: ADE, stages repeated until the success rate reaches P (PP1, PP2),
  or P capped by the success the stage has shown (PP1A, PP1QA).
- :class:`GoodStartsCurriculum`: bins whose success rate is strictly between 0.1 and 0.9 (GS).
- :class:`LearnabilityCurriculum`: bins (or any task keys) drawn by learnability p(1 - p) of
  their recent success (LRN).
- :class:`ReverseCurriculum`: bins of the path length opened from the goal outward as the
  frontier becomes solvable, with a replay of the bins behind it (REV).
- :class:`MapLearnability`: (map, bin) tasks of a many-maps run by learnability, with a share
  of fresh maps (MLRN).
- :class:`FamilyLearnability`: (family, bin) tasks of a many-maps run by learnability, a map of
  the family uniformly (FLRN); with every task drawn uniformly, domain randomisation balanced
  over families (FDR).

Examples
--------
>>> from dlmkit.curriculum import preset
>>> ade = preset("PP1")
>>> ade.band(), ade.layer, round(ade.exploration(), 2)
((0.0, 0.5), 'total', 1.0)
"""

from .adaptive import AdaptiveCurriculum
from .base import LAYERS, MODES, Band, Curriculum, linear_epsilon
from .family_learnability import FamilyLearnability
from .goodstarts import GoodStartsCurriculum
from .learnability import LearnabilityCurriculum, learnability
from .manual import PARTITIONS, FixedBand, ManualCurriculum, NoCurriculum, partition_bounds
from .map_learnability import MapLearnability
from .presets import LENGTH_CODES, PARTITION_CODES, preset, preset_names
from .reverse import ReverseCurriculum

__all__ = [
    "Band",
    "Curriculum",
    "FamilyLearnability",
    "LAYERS",
    "MODES",
    "AdaptiveCurriculum",
    "ManualCurriculum",
    "NoCurriculum",
    "FixedBand",
    "GoodStartsCurriculum",
    "LearnabilityCurriculum",
    "ReverseCurriculum",
    "MapLearnability",
    "learnability",
    "PARTITIONS",
    "partition_bounds",
    "linear_epsilon",
    "preset",
    "preset_names",
    "PARTITION_CODES",
    "LENGTH_CODES",
]
