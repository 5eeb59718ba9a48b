"""Lazy package namespaces: a package's public names are imported from their modules on first
use, so that importing the package (or a light submodule) loads nothing heavy."""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["attach"]


def attach(
    package: str, where: Mapping[str, str], public: list[str]
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``__getattr__`` and ``__dir__`` for ``package``: ``where[name]`` is the submodule that
    defines ``name``.

    Examples
    --------
    >>> getattr_, dir_ = attach("dlmkit", {"PathField": "field"}, ["PathField"])
    >>> getattr_("PathField").__name__, dir_()
    ('PathField', ['PathField'])
    """

    def __getattr__(name: str) -> Any:
        if name in where:
            return getattr(importlib.import_module(f".{where[name]}", package), name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        return sorted(public)

    return __getattr__, __dir__
