"""Every program under examples/ runs with --smoke and does what it says."""

from __future__ import annotations

import subprocess
import sys

import pytest

from .conftest import ROOT

pytest.importorskip("gymnasium")


def run(script, *args, cwd=ROOT):
    return subprocess.run(
        [sys.executable, str(ROOT / "examples" / script), "--smoke", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=600,
    )


def test_own_loop_drives_a_curriculum_with_real_env_steps():
    r = run("own_loop.py")
    assert r.returncode == 0, r.stderr
    lines = [line for line in r.stdout.splitlines() if line.startswith("episode ")]
    assert len(lines) == 3 and all("band [0.00, 0.50)" in line for line in lines)
    assert "AdaptiveCurriculum" in r.stdout and "episode=3" in r.stdout


def test_train_pusher_trains_tests_plots_and_renders(tmp_path):
    pytest.importorskip("torch")
    r = run("train_pusher.py", "--out", tmp_path / "run")
    assert r.returncode == 0, r.stderr
    for name in ("policy.pt", "eval.json", "curves.png", "episode.gif"):
        assert (tmp_path / "run" / name).stat().st_size > 0
    assert "test success" in r.stdout


def test_ros_map_goes_from_a_map_server_map_to_images_starts_and_episodes(tmp_path):
    r = run("ros_map.py", "--out", tmp_path / "depot")
    assert r.returncode == 0, r.stderr
    for suffix in ("_dlm.png", "_dlm_color.png", "_starts.csv", "_episodes.gif"):
        assert (tmp_path / f"depot{suffix}").stat().st_size > 0
    rows = (tmp_path / "depot_starts.csv").read_text().splitlines()
    assert rows[0] == "x,y,yaw" and len(rows) == 21


def test_syllabus_learnability_picks_the_map_and_band_of_each_episode():
    pytest.importorskip("syllabus")
    pytest.importorskip("torch")
    r = run("syllabus_curriculum.py")
    assert r.returncode == 0, r.stderr
    assert "on 4 maps x 3 bands = 12 tasks" in r.stdout
    episodes = [line for line in r.stdout.splitlines() if line.startswith("episode ")]
    assert len(episodes) == 6 and all("rooms-s1-000" in line for line in episodes)
    # Syllabus's own rollouts: one before training, then one every 3 episodes
    assert "evaluations: 3 (36 test episodes" in r.stdout
    assert int(r.stdout.split("DQN updates: ")[1].split()[0]) > 0  # the learner learned
    table = r.stdout.split("success  probability\n")[1].splitlines()
    assert len(table) == 12 and len({row[:13] for row in table}) == 4
    probabilities = [float(row.split()[-1]) for row in table]
    assert abs(sum(probabilities) - 1) < 0.01 and max(probabilities) > 1 / 12


def test_any_map_pushes_with_the_shipped_generalist_on_a_map_it_never_trained_on():
    pytest.importorskip("torch")
    r = run("any_map.py", ROOT / "examples" / "maps" / "nav2" / "depot.yaml", "--goal", 5, 7.5)
    assert r.returncode == 0, r.stderr
    assert "geodesic observation" in r.stdout
    assert sum(line.startswith("episode ") for line in r.stdout.splitlines()) == 2
    assert "/2 pushed to the goal" in r.stdout
