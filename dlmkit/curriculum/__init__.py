"""Curricula over difficulty bands: which band ``[low, high)`` of a DLM layer each episode's
start is drawn from.

Every curriculum follows :class:`Curriculum`: ``band()`` before an episode, ``update(success)``
after it, ``done``, ``stage``, ``episode``, ``exploration()``, and ``state_dict()`` /
``load_state_dict()`` for exact resume. ``layer`` and ``mode`` tell the sampler how to read the
band. Plain Python and NumPy only: no torch, gymnasium or pymunk.

- :class:`NoCurriculum`: the whole map every episode (paper: NC).
- :class:`ManualCurriculum`: fixed bands and stage lengths (paper: UU1 … CCD3).
- :class:`AdaptiveCurriculum`: ADE, stages repeated until the success rate reaches P (PP1, PP2).
- :class:`GoodStartsCurriculum`: bins whose success rate is strictly between 0.1 and 0.9 (GS).

Examples
--------
>>> from dlmkit.curriculum import preset
>>> ade = preset("PP1")
>>> ade.band(), ade.layer, round(ade.exploration(), 2)
((0.0, 0.5), 'total', 1.0)
"""

from .adaptive import AdaptiveCurriculum
from .base import LAYERS, MODES, Band, Curriculum, linear_epsilon
from .goodstarts import GoodStartsCurriculum
from .manual import PARTITIONS, FixedBand, ManualCurriculum, NoCurriculum, partition_bounds
from .presets import LENGTH_CODES, PARTITION_CODES, preset, preset_names

__all__ = [
    "Band",
    "Curriculum",
    "LAYERS",
    "MODES",
    "AdaptiveCurriculum",
    "ManualCurriculum",
    "NoCurriculum",
    "FixedBand",
    "GoodStartsCurriculum",
    "PARTITIONS",
    "partition_bounds",
    "linear_epsilon",
    "preset",
    "preset_names",
    "PARTITION_CODES",
    "LENGTH_CODES",
]
