"""The core never imports the RL stack (DESIGN.md, 'Layers')."""

from __future__ import annotations

import pkgutil
import subprocess
import sys

import dlmkit

RL_PACKAGES = ("torch", "gymnasium", "pymunk", "ray", "stable_baselines3")
NOT_CORE = (
    "dlmkit.envs",
    "dlmkit.rl",
    "dlmkit.experiments",
    "dlmkit.commands",
    "dlmkit.cli",
    "dlmkit.__main__",
)


def core_modules() -> list[str]:
    names = [m.name for m in pkgutil.walk_packages(dlmkit.__path__, "dlmkit.")]
    return sorted(n for n in names if not n.startswith(NOT_CORE))


def test_core_imports_no_rl_library():
    modules = core_modules()
    assert {"dlmkit.maps", "dlmkit.cspace", "dlmkit.dlm", "dlmkit.planners.fmm"} <= set(modules)
    code = (
        f"import sys, importlib\nfor m in {modules!r}: importlib.import_module(m)\n"
        f"print(sorted(p for p in {RL_PACKAGES!r} if p in sys.modules))"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]"


def test_cli_help_imports_no_rl_library():
    code = (
        "import sys\nfrom dlmkit.cli import build_parser\nbuild_parser()\n"
        f"print(sorted(p for p in {RL_PACKAGES!r} if p in sys.modules))"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]"
