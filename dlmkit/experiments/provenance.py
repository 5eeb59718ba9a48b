"""What a sweep was run with: one JSON line per sitting (``OUT/sittings.jsonl``) with the
command, the dlmkit version and git commit, Python, the platform and the versions of the
packages that decide what a run learns. A table that took several sittings to fill says which
code filled it."""

from __future__ import annotations

import json
import os
import platform
import shlex
import subprocess
import sys
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any

__all__ = ["describe", "record", "PACKAGES"]

#: Distributions whose versions are recorded (those not installed are left out).
PACKAGES = (
    "numpy",
    "scipy",
    "shapely",
    "python-fcl",
    "scikit-fmm",
    "opencv-python-headless",
    "ompl",
    "torch",
    "gymnasium",
    "pymunk",
    "ray",
)


def _git(*args: str) -> str | None:
    here = Path(__file__).resolve().parent
    try:
        done = subprocess.run(
            ["git", "-C", str(here), *args], capture_output=True, text=True, timeout=10
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def describe(argv: list[str] | None = None) -> dict[str, Any]:
    """The sitting's command, code and packages as a JSON-ready dict.

    ``commit`` is the git commit of the dlmkit source when it runs from a checkout (None for an
    installed wheel); ``dirty`` lists the files changed against that commit.
    """
    from .. import __version__

    commit = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--untracked-files=no") if commit else None
    versions = {}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    return {
        "started": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "command": shlex.join(["dlmkit", *(sys.argv[1:] if argv is None else argv)]),
        "dlmkit": __version__,
        "commit": commit,
        "dirty": [line[3:] for line in status.splitlines()] if status else [],
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cores": os.cpu_count(),
        "packages": versions,
    }


def record(out: Path, argv: list[str] | None = None) -> dict[str, Any]:
    """Append :func:`describe` to ``out/sittings.jsonl`` and return it."""
    entry = describe(argv)
    with open(Path(out) / "sittings.jsonl", "a") as fh:
        fh.write(json.dumps(entry) + "\n")
    return entry
