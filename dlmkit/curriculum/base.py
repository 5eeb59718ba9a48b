"""The protocol every dlmkit curriculum follows, and the small helpers they share.

A curriculum decides, episode by episode, which difficulty band ``[low, high)`` of a DLM layer
the next start pose is drawn from, and learns from each episode's success. It is plain Python:
no torch, gymnasium or pymunk, and no global random state.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from typing import Any, Protocol, runtime_checkable

from ..choices import BAND_LAYERS, BAND_MODES
from ..errors import CheckpointError, ConfigError

__all__ = ["Band", "Curriculum", "CurriculumBase", "LAYERS", "MODES", "linear_epsilon"]

#: A difficulty band (low, high): start cells with ``low <= value < high`` (``high = 1`` closed).
Band = tuple[float, float]

#: The layers a curriculum's bands may refer to, and how the sampler reads a band.
LAYERS, MODES = BAND_LAYERS, BAND_MODES

_STATE_VERSION = 1
#: Settings that only set the training budget: a curriculum may be resumed with new values.
BUDGET_KEYS = ("episodes", "max_episodes")


@runtime_checkable
class Curriculum(Protocol):
    """What a training loop (or :class:`dlmkit.envs.curriculum.CurriculumWrapper`) drives.

    Call :meth:`band` once before each episode and :meth:`update` once after it; stop when
    :attr:`done`. :attr:`layer` and :attr:`mode` say how the band is to be read by the sampler;
    :attr:`episodes` is the training budget and :meth:`exploration` the ε schedule, so that a
    training loop needs nothing else to run a curriculum.

    Attributes
    ----------
    layer : str
        The DLM layer the bands refer to, one of :data:`LAYERS`.
    mode : str
        ``"value"`` or ``"quantile"``, see :class:`dlmkit.sampler.StartSampler`.
    restarts_exploration : bool
        Whether the ε schedule is part of the curriculum's method (ADE restarts ε with every
        unit, Algorithm 2 line 25), so a trainer should follow it rather than its own.

    Notes
    -----
    dlmkit's curricula also have ``owner_pid``, the id of the process that created them: the
    Gymnasium wrapper warns when it is handed a copy in another process, whose updates would
    never reach the original.
    """

    layer: str
    mode: str
    restarts_exploration: bool

    @property
    def episodes(self) -> int | None:
        """The training budget: :attr:`done` after this many episodes (None: no budget; the
        curriculum ends by its own rule)."""
        ...

    def band(self) -> Band:
        """The band (low, high) for the next episode."""
        ...

    def update(self, success: bool, band: Band | None = None) -> None:
        """Record the outcome of an episode; ``band`` is the band it was started in (default:
        the last one handed out)."""
        ...

    @property
    def done(self) -> bool:
        """Training is over."""
        ...

    @property
    def stage(self) -> int:
        """The current stage (0-based)."""
        ...

    @property
    def episode(self) -> int:
        """Episodes recorded so far (every :meth:`update`, repeats included)."""
        ...

    def exploration(self) -> float:
        """The ε of ε-greedy for the next episode, where the curriculum owns the schedule."""
        ...

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to resume exactly, as JSON-serialisable plain data."""
        ...

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore the state saved by :meth:`state_dict` of a curriculum with the same settings."""
        ...


class CurriculumBase:
    """The part of :class:`Curriculum` that dlmkit's curricula share: how the sampler reads the
    bands, the ends of the ε decay, the training budget, the episode count, and the process that
    created the curriculum.

    A subclass gives :meth:`band`, :meth:`update` (counting each episode in ``_episode``),
    ``stage``, ``exploration``, ``config``, ``state_dict`` and ``load_state_dict``, and extends
    :attr:`done` with its own end, if it has one.

    Parameters
    ----------
    layer, mode : str
        How the sampler reads the bands, one of :data:`LAYERS` and of :data:`MODES`.
    epsilon : (float, float)
        Start and end of the ε decay, both in [0, 1].
    max_episodes : int or None
        The training budget; None: none.
    """

    restarts_exploration = False

    def __init__(
        self, layer: str, mode: str, epsilon: tuple[float, float], max_episodes: int | None
    ):
        self.layer = check_choice(layer, LAYERS, "layer")
        self.mode = check_choice(mode, MODES, "mode")
        self.epsilon = check_epsilon(epsilon)
        self.max_episodes = (
            None if max_episodes is None else check_int(max_episodes, "max_episodes")
        )
        self.owner_pid = os.getpid()  # lets a wrapper notice a copy in another process
        self._episode = 0

    @property
    def episode(self) -> int:
        """Episodes recorded so far."""
        return self._episode

    @property
    def episodes(self) -> int | None:
        """The training budget (None: the curriculum ends by its own rule, if any)."""
        return self.max_episodes

    @property
    def done(self) -> bool:
        """The budget is spent."""
        return self.max_episodes is not None and self._episode >= self.max_episodes


def linear_epsilon(k: int, period: int, start: float, end: float) -> float:
    """ε after ``k`` episodes of a linear decay from ``start`` to ``end`` over ``period`` episodes:
    ``start`` at k = 0, ``end`` at k = period - 1 and after.

    Examples
    --------
    >>> [round(linear_epsilon(k, 4, 1.0, 0.1), 2) for k in range(5)]
    [1.0, 0.7, 0.4, 0.1, 0.1]
    """
    if period <= 1:
        return end
    t = min(k, period - 1) / (period - 1)
    return start + (end - start) * t


def check_choice(value: str, choices: tuple[str, ...], name: str) -> str:
    if value not in choices:
        raise ConfigError(f"{name}: unknown value {value!r}; choose one of {', '.join(choices)}")
    return value


def check_int(value: Any, name: str, *, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ConfigError(f"{name}: must be an integer >= {minimum}, got {value!r}")
    return int(value)


def check_fraction(value: Any, name: str, *, open_low: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"{name}: must be a number in [0, 1], got {value!r}")
    v = float(value)
    if not (0.0 < v <= 1.0 if open_low else 0.0 <= v <= 1.0):
        raise ConfigError(f"{name}: must be in {'(0' if open_low else '[0'}, 1], got {value!r}")
    return v


def check_epsilon(eps: Any) -> tuple[float, float]:
    if not (isinstance(eps, (tuple, list)) and len(eps) == 2):
        raise ConfigError(f"epsilon: expected (start, end), got {eps!r}")
    return check_fraction(eps[0], "epsilon[0]"), check_fraction(eps[1], "epsilon[1]")


def pack_state(kind: str, config: Mapping[str, Any], **state: Any) -> dict[str, Any]:
    """The common envelope of every ``state_dict``: type, version, settings, then the state."""
    return {"type": kind, "version": _STATE_VERSION, "config": dict(config), **state}


def unpack_state(state: Mapping[str, Any], kind: str, config: Mapping[str, Any]) -> Mapping:
    """Check that ``state`` was saved by a ``kind`` curriculum with these settings.

    Raises
    ------
    CheckpointError
        On another type, version, or settings: resuming would silently change the schedule.
    """
    if not isinstance(state, Mapping) or state.get("type") != kind:
        got = state.get("type") if isinstance(state, Mapping) else type(state).__name__
        raise CheckpointError(f"curriculum state: saved by {got!r}, cannot load into {kind}")
    if state.get("version") != _STATE_VERSION:
        raise CheckpointError(
            f"curriculum state: version {state.get('version')!r}, this dlmkit "
            f"reads {_STATE_VERSION}"
        )
    # the budget may change (a run is extended on resume); every other setting must match
    saved = {k: v for k, v in _plain(state.get("config", {})).items() if k not in BUDGET_KEYS}
    now = {k: v for k, v in _plain(config).items() if k not in BUDGET_KEYS}
    if saved != now:
        diff = sorted(k for k in set(saved) | set(now) if saved.get(k) != now.get(k))
        raise CheckpointError(
            f"curriculum state: settings differ in {', '.join(diff)}; build the "
            f"curriculum with the saved settings {saved}"
        )
    return state


def _plain(x: Any) -> Any:
    """Tuples and lists compare equal after a JSON round trip."""
    if isinstance(x, Mapping):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    return x
