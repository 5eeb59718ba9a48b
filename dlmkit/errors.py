"""The error classes of dlmkit: one per kind of failure, all under :class:`DlmkitError`.

Each message is one line that names what is wrong, where (file and field), and how to fix it, so the
command line can print it as it is.
"""

from __future__ import annotations

__all__ = [
    "DlmkitError",
    "MapError",
    "ConfigError",
    "GridTooLargeError",
    "PlanningError",
    "SamplingError",
    "CheckpointError",
    "TrainingError",
]


class DlmkitError(Exception):
    """Base class of every error dlmkit raises on bad input.

    ``parameter``, where given, names the argument or setting of dlmkit's own API that the
    message's advice is about (``resume``, ``out``, ``eval_every``), so that a front end can
    phrase that advice its own way (a flag).
    """

    def __init__(self, *args: object, parameter: str | None = None):
        super().__init__(*args)
        self.parameter = parameter


class MapError(DlmkitError):
    """A map file is missing, unreadable, or has a wrong or inconsistent field.

    ``parameter`` names the argument of :func:`dlmkit.maps.load_map` that can supply a missing
    value (``goal``), so that a front end can phrase the advice its own way (a flag).
    """

    def __init__(
        self,
        message: str,
        *,
        source: str | None = None,
        field: str | None = None,
        parameter: str | None = None,
    ):
        where = ": ".join(p for p in (source, field) if p)
        super().__init__(f"{where}: {message}" if where else message)
        self.source = source
        self.field = field
        self.parameter = parameter


class ConfigError(DlmkitError):
    """An option value (resolution, weights, band, ...) is out of range."""


class GridTooLargeError(ConfigError):
    """The requested grid would need more memory than allowed."""


class PlanningError(DlmkitError):
    """The goal cannot be reached by the footprint, or a planner cannot run."""


class SamplingError(DlmkitError):
    """No start pose can be drawn, e.g. because the difficulty band is empty."""


class CheckpointError(DlmkitError):
    """A run directory or checkpoint is missing or inconsistent."""


class TrainingError(DlmkitError):
    """Training cannot go on, e.g. because the loss became NaN."""
