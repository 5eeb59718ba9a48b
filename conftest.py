"""Collection for the whole repository: the modules of optional extras are left out of the
doctest run where their library is not installed."""

from __future__ import annotations

import importlib.util

#: Modules that import a library of an optional extra at import time.
_EXTRAS = {"syllabus": ["dlmkit/envs/syllabus.py", "dlmkit/rl/syllabus.py"]}

collect_ignore = [
    path
    for module, paths in _EXTRAS.items()
    if importlib.util.find_spec(module) is None
    for path in paths
]
