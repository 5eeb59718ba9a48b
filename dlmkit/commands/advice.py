"""The command line's phrasing of the library's advice about run directories: an error whose
advice names a parameter of :func:`~dlmkit.rl.train` or a run setting (``resume=``, ``out``,
``eval_every``) is re-raised with the flag that sets it, as :func:`.map_options.flag_advice`
does for a map's missing goal."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

from ..errors import CheckpointError, ConfigError

__all__ = ["run_flag_advice"]

#: The advice of the command line for each parameter that a run directory's error names: it
#: replaces the library's own, the part of the message after its last "; ".
_ADVICE = {
    "resume": "start it with --out instead of --resume",
    "out": "use --resume to continue it or choose another --out",
    "changes": "start a new run with --out instead",
    "eval_every": "train with --eval-every N to keep one",
}


@contextlib.contextmanager
def run_flag_advice() -> Iterator[None]:
    """Re-raise a run directory's error (:class:`CheckpointError`, :class:`ConfigError`)
    whose advice names a library parameter with the command line's advice instead.

    Examples
    --------
    >>> with run_flag_advice():
    ...     raise CheckpointError("x: no best policy; say so", parameter="eval_every")
    Traceback (most recent call last):
    ...
    dlmkit.errors.CheckpointError: x: no best policy; train with --eval-every N to keep one
    """
    try:
        yield
    except (CheckpointError, ConfigError) as e:
        advice = _ADVICE.get(e.parameter)
        what, sep, _ = str(e).rpartition("; ")
        if advice is None or not sep:
            raise
        raise type(e)(f"{what}; {advice}", parameter=e.parameter) from None
