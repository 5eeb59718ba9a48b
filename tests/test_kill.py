"""SIGKILL at random moments: a training run and a sweep, killed ten times and resumed each
time, end complete, with every episode logged exactly once and a usable policy."""

from __future__ import annotations

import csv
import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

pytest.importorskip("torch")
pytest.importorskip("pymunk")

from .test_rl import TINY  # noqa: E402

KILLS = 10
SMALL = ["--max-steps", "25", "--hidden", "16 16", "--batch-size", "16", "--learning-starts"]
SMALL += ["16", "--checkpoint-every", "2", "--no-progress"]


def _dlmkit(*args) -> list[str]:
    return [sys.executable, "-m", "dlmkit", *map(str, args)]


def _kill_loop(command, done, seed: int) -> int:
    """Run ``command()`` and SIGKILL it after a random time, KILLS times; then run it to the
    end. Returns how many of the kills hit a running process."""
    rng = np.random.default_rng(seed)
    hits = 0
    for _ in range(KILLS):
        proc = subprocess.Popen(command(), stderr=subprocess.PIPE, text=True)
        time.sleep(float(rng.uniform(1.5, 6.0)))  # start-up (imports, DLM) is about 2 s
        if proc.poll() is None:
            proc.send_signal(signal.SIGKILL)
            hits += 1
        proc.wait()
        if done():
            break
    last = subprocess.run(command(), capture_output=True, text=True, timeout=600)
    assert last.returncode == 0, last.stderr
    return hits


def test_training_killed_ten_times_loses_nothing(tmp_path):
    m = tmp_path / "tiny.yaml"
    m.write_text(TINY)
    out = tmp_path / "run"
    episodes = 40
    first = _dlmkit("train", "--map", m, "--episodes", episodes, "--seed", 3, "--out", out, *SMALL)
    again = _dlmkit("train", "--resume", out, "--no-progress")

    def command():  # killed before it wrote its config, the run is started again, as a user would
        return again if (out / "config.json").exists() else first

    hits = _kill_loop(command, lambda: (out / "policy.pt").exists(), seed=0)
    assert hits >= 5  # most kills landed while it was training
    with open(out / "log.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [int(r["episode"]) for r in rows] == list(range(1, episodes + 1))
    r = subprocess.run(
        _dlmkit("eval", out, "--episodes", 3, "--json"), capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout.strip().splitlines()[-1])["total"] == 3


def test_sweep_killed_ten_times_loses_nothing(tmp_path):
    out = tmp_path / "sweep"
    args = ["table4", "--out", out, "--map", "room", "--presets", "NC", "band:0:0.5"]
    args += ["--seeds", 0, 1, "--episodes", 12, "--test-episodes", 3, "--jobs", 2]
    args += [a for a in SMALL if a != "--no-progress"] + ["--no-progress"]
    cmd = _dlmkit(*args)
    runs = [out / f"tuned-{p}-s{s}" for p in ("NC", "BAND:0:0.5") for s in (0, 1)]
    _kill_loop(lambda: cmd, lambda: all((r / "eval.json").exists() for r in runs), seed=1)
    for r in runs:
        with open(r / "log.csv", newline="") as fh:
            assert [int(row["episode"]) for row in csv.DictReader(fh)] == list(range(1, 13))
        assert json.loads((r / "eval.json").read_text())["total"] == 3
        assert not (r / "CLAIM").exists()
    table = (out / "table.csv").read_text()
    assert "NC" in table and "BAND:0:0.5" in table
