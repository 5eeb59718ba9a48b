"""The Stable-Baselines3 example, where SB3 is installed (extra ``sb3``)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from .conftest import ROOT

pytest.importorskip("stable_baselines3")
pytest.importorskip("torch")


def test_sb3_with_a_curriculum_in_the_main_process():
    r = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "sb3_curriculum.py"), "--smoke"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr
    assert "4 episodes (NoCurriculum(episodes=4, episode=4))" in r.stdout  # every outcome seen
    assert "test success" in r.stdout and "/5 = " in r.stdout
    # every episode that ended in a worker reached the main-process curriculum exactly once
    assert "episodes ended in the workers: 4, outcomes the curriculum got: 4" in r.stdout
