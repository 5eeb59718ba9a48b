"""dlmkit: difficulty level maps and automatic curricula for learning to push objects.

The core (maps, C-space, planners, DLM, sampler, curricula) needs no RL library; the pusher
environment and the DQN trainer live in ``dlmkit.envs`` and ``dlmkit.rl`` (extra ``rl``).
"""

from __future__ import annotations

__version__ = "0.1.0"

from .dlm import DifficultyMap, DlmOptions, build_dlm
from .errors import (
    CheckpointError,
    ConfigError,
    DlmkitError,
    GridTooLargeError,
    MapError,
    PlanningError,
    SamplingError,
)
from .maps import Footprint, Map, Obstacle, load_map, map_from_dict
from .sampler import StartSampler

__all__ = [
    "__version__",
    "load_map",
    "map_from_dict",
    "Map",
    "Footprint",
    "Obstacle",
    "build_dlm",
    "DifficultyMap",
    "DlmOptions",
    "StartSampler",
    "DlmkitError",
    "MapError",
    "ConfigError",
    "GridTooLargeError",
    "PlanningError",
    "SamplingError",
    "CheckpointError",
]
