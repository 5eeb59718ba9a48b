"""The Stable-Baselines3 example, where SB3 is installed (extra ``sb3``)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from .conftest import ROOT

pytest.importorskip("stable_baselines3")
pytest.importorskip("torch")

EXAMPLE = ROOT / "examples" / "sb3_curriculum.py"


def test_sb3_with_a_curriculum_in_the_main_process():
    r = subprocess.run(
        [sys.executable, str(EXAMPLE), "--smoke"],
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


def _example():
    import importlib.util

    spec = importlib.util.spec_from_file_location("sb3_curriculum", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_same_seed_gives_the_example_the_same_bands():
    """The example's GS curriculum draws from a stream of --seed, the one that ``dlmkit
    train`` gives it: the same bands for the same outcomes, other bands for another seed."""
    from dlmkit.rl.schedule import make_curriculum

    example = _example()

    def bands(curriculum) -> list[tuple[float, float]]:
        drawn = []
        for k in range(40):
            drawn.append(curriculum.band())
            curriculum.update(k % 3 == 0)
        return drawn

    config, first = example.settings(example.parse(["--curriculum", "GS", "--seed", "1"]))
    _, again = example.settings(example.parse(["--curriculum", "GS", "--seed", "1"]))
    _, other = example.settings(example.parse(["--curriculum", "GS", "--seed", "2"]))
    drawn = bands(first)
    assert bands(again) == drawn == bands(make_curriculum(config))
    assert bands(other) != drawn
