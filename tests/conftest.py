"""Small fixture maps shared by the tests; the tests' own DLM cache; the groups that keep
pytest-xdist from making a module's shared fixtures once per worker."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import cv2
import pytest
import yaml

from dlmkit.maps import load_map, map_from_dict

ROOT = Path(__file__).resolve().parents[1]
WAREHOUSE = ROOT / "examples" / "maps" / "warehouse.yaml"  # a link to dlmkit/data/warehouse.yaml


def pytest_configure(config):
    """One DLM cache for the whole run, not the user's: made by the process that starts the
    run and inherited by its xdist workers and the commands the tests start, so that a DLM is
    built once per run and never read from an earlier one."""
    if os.environ.get("PYTEST_XDIST_WORKER"):
        return
    config.dlm_cache = tempfile.mkdtemp(prefix="dlmkit-test-cache-")
    os.environ["DLMKIT_CACHE"] = config.dlm_cache


def pytest_unconfigure(config):
    if getattr(config, "dlm_cache", None):
        shutil.rmtree(config.dlm_cache, ignore_errors=True)


#: The modules of the longest tests (runs killed and resumed, sweeps, the physics soak), run
#: first so that no worker is left with one of them at the end while the others are idle.
SLOW_FIRST = ("test_kill", "test_sweep", "test_resume", "test_envs", "test_map_options")


def pytest_collection_modifyitems(config, items):
    """Tests that share a module-scoped fixture (a trained run, a built DLM) run in one
    xdist worker (``--dist loadgroup``), which makes the fixture once; the others are spread
    one by one, the modules of :data:`SLOW_FIRST` first."""
    slow = {name: k for k, name in enumerate(SLOW_FIRST)}
    items.sort(key=lambda item: slow.get(item.path.stem, len(slow)))
    for item in items:
        info = getattr(item, "_fixtureinfo", None)
        defs = info.name2fixturedefs.values() if info is not None else ()
        if any(d and d[-1].scope == "module" for d in defs):
            item.add_marker(pytest.mark.xdist_group(item.nodeid.partition("::")[0]))


def run_cli(*args, cwd=None, timeout: float = 300) -> subprocess.CompletedProcess:
    """``python -m dlmkit ARGS`` in a fresh process, its output captured."""
    return subprocess.run(
        [sys.executable, "-m", "dlmkit", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=timeout,
    )


@pytest.fixture(scope="session")
def warehouse():
    return load_map(WAREHOUSE)


def polygon_map_dict() -> dict:
    """Non-rectangular boundary, a non-convex obstacle, a rotated rectangle, a circle, and a
    pocket in the top-right corner that the object cannot reach."""
    return {
        "name": "polygons",
        "resolution": 0.05,
        "boundary": {"polygon": [[0, 0], [6, 0], [6, 4], [3.5, 4], [3.5, 3], [0, 3]]},
        "obstacles": [
            {"polygon": [[1.0, 0.8], [2.2, 0.8], [2.2, 1.0], [1.3, 1.0], [1.3, 2.0], [1.0, 2.0]]},
            {"rect": {"center": [3.0, 1.5], "size": [0.9, 0.4], "angle_deg": 30}},
            {"circle": {"center": [4.6, 0.9], "radius": 0.3}},
            # a wall across the top-right part leaves a pocket above it
            {"rect": {"center": [4.75, 3.2], "size": [2.5, 0.1], "angle_deg": 0}},
            {"rect": {"center": [3.55, 3.5], "size": [0.1, 1.0], "angle_deg": 0}},
        ],
        "goal": [5.3, 1.8],
        "robot": {"radius": 0.15},
        "object": {"rect": {"size": [0.6, 0.4]}},
    }


@pytest.fixture(scope="session")
def polygon_map():
    return map_from_dict(polygon_map_dict(), source="polygons")


def aisle_map_dict(resolution: float, aisle: float = 0.6, footprint: dict | None = None) -> dict:
    """A 9 m x 8 m store: rows of 4 m x 1 m shelves with ``aisle``-wide aisles between them,
    their ends staggered, a slanted board and a pillar, the goal in the far corner."""
    obstacles, y, k = [], 0.8, 0
    while y + 1.0 < 7.2:
        x0 = 0.8 if k % 2 == 0 else 1.8
        obstacles.append({"rect": {"center": [x0 + 2.0, y + 0.5], "size": [4.0, 1.0]}})
        y, k = y + 1.0 + aisle, k + 1
    obstacles.append({"rect": {"center": [6.8, 4.0], "size": [0.4, 3.0], "angle_deg": 20}})
    obstacles.append({"circle": {"center": [7.6, 1.5], "radius": 0.35}})
    return {
        "name": f"aisles-{aisle:g}",
        "resolution": resolution,
        "boundary": {"rect": [0, 0, 9, 8]},
        "obstacles": obstacles,
        "goal": [8.3, 7.2],
        "object": footprint or {"radius": 0.2},
    }


def serpentine_map_dict(resolution: float, radius: float = 0.15) -> dict:
    """An 8 m x 7 m room with three 6.4 m x 0.4 m shelves whose free ends alternate, so that
    the route from the far side winds round all three to the goal (up to 26 m); a disc object.
    The 0.2 m slits between the shelves and the walls are too narrow for it."""
    obstacles = []
    for k, y in enumerate((1.75, 3.5, 5.25)):
        x0, x1 = (0.2, 6.6) if k % 2 == 0 else (1.4, 7.8)
        obstacles.append({"rect": {"center": [(x0 + x1) / 2, y], "size": [x1 - x0, 0.4]}})
    return {
        "name": "serpentine",
        "resolution": resolution,
        "boundary": {"rect": [0, 0, 8, 7]},
        "obstacles": obstacles,
        "goal": [0.6, 6.4],
        "object": {"circle": {"radius": radius}},
    }


def write_ros_map(folder: Path, img, name: str = "m", **meta) -> Path:
    """``NAME.pgm`` holding ``img`` and ``NAME.yaml`` for it as map_server reads it: 5 cm cells,
    the origin at (0, 0), Nav2's default thresholds; ``meta`` changes or adds keys (goal,
    object, ...)."""
    cv2.imwrite(str(folder / f"{name}.pgm"), img)
    data = {
        "image": f"{name}.pgm",
        "resolution": 0.05,
        "origin": [0.0, 0.0, 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
        **meta,
    }
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path
