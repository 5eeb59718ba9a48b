"""SIGKILL at random moments: a training run killed six times and a sweep killed four times,
resumed each time, end complete, with every episode logged exactly once and a usable policy."""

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

from dlmkit.experiments.claim import _running  # noqa: E402

from .test_rl import TINY  # noqa: E402

KILLS = 6  # twice during start-up, four times while training
#: A sweep's kills: twice during start-up, twice while training (each restart starts the sweep
#: and its two workers, the most costly start of these tests).
SWEEP_KILLS = 4
SMALL = ["--max-steps", "25", "--hidden", "16 16", "--batch-size", "16", "--learning-starts"]
SMALL += ["16", "--checkpoint-every", "2", "--no-progress"]


def _dlmkit(*args) -> list[str]:
    return [sys.executable, "-m", "dlmkit", *map(str, args)]


def _rows(logs) -> int:
    total = 0
    for log in logs:
        try:
            total += max(0, len(log.read_text().splitlines()) - 1)
        except OSError:
            pass
    return total


def _no_orphans(folders) -> None:
    """No worker of a killed sweep goes on training: every claim left names a dead process."""
    time.sleep(0.5)
    for f in folders:
        try:
            pid = json.loads((f / "CLAIM").read_text())["pid"]
        except (OSError, ValueError, KeyError):
            continue
        assert not _running(pid), f"{f.name}: worker {pid} outlived its sweep"


def _kill_loop(
    command, done, logs, episodes: int, seed: int, after_kill=None, kills: int = KILLS
) -> int:
    """Run ``command()`` and SIGKILL it, ``kills`` times: twice during start-up, then each time
    the logs have grown to a random number of episodes (and a random fraction of a second
    more); then run it to the end. Returns how many kills hit a running process."""
    rng = np.random.default_rng(seed)
    marks = np.sort(rng.integers(1, episodes, kills))
    hits = 0
    for k in range(kills):
        proc = subprocess.Popen(command(), stderr=subprocess.DEVNULL)
        if k < 2:
            time.sleep(float(rng.uniform(0.2, 1.5)))
        else:
            give_up = time.monotonic() + 120
            while proc.poll() is None and _rows(logs) < marks[k] and time.monotonic() < give_up:
                time.sleep(0.05)
            time.sleep(float(rng.uniform(0.0, 0.3)))
        if proc.poll() is None:
            proc.send_signal(signal.SIGKILL)
            hits += 1
        proc.wait()
        if after_kill is not None:
            after_kill()
        if done():
            break
    last = subprocess.run(command(), capture_output=True, text=True, timeout=600)
    assert last.returncode == 0, last.stderr
    return hits


def test_training_killed_six_times_loses_nothing(tmp_path):
    m = tmp_path / "tiny.yaml"
    m.write_text(TINY)
    out = tmp_path / "run"
    episodes = 60
    first = _dlmkit("train", "--map", m, "--episodes", episodes, "--seed", 3, "--out", out, *SMALL)
    again = _dlmkit("train", "--resume", out, "--no-progress")

    def command():  # killed before it wrote its config, the run is started again, as a user would
        return again if (out / "config.json").exists() else first

    hits = _kill_loop(command, lambda: (out / "policy.pt").exists(), [out / "log.csv"], episodes, 0)
    assert hits >= KILLS - 1  # the kills landed while it ran
    with open(out / "log.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [int(r["episode"]) for r in rows] == list(range(1, episodes + 1))
    r = subprocess.run(
        _dlmkit("eval", out, "--episodes", 3, "--json"), capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout.strip().splitlines()[-1])["total"] == 3


def test_sweep_killed_four_times_loses_nothing(tmp_path):
    out = tmp_path / "sweep"
    args = ["table4", "--out", out, "--map", "room", "--presets", "NC", "band:0:0.5"]
    args += ["--seeds", 0, 1, "--episodes", 12, "--test-episodes", 3, "--jobs", 2]
    args += [a for a in SMALL if a != "--no-progress"] + ["--no-progress"]
    cmd = _dlmkit(*args)
    runs = [out / f"tuned-{p}-s{s}" for p in ("NC", "BAND:0:0.5") for s in (0, 1)]
    done = lambda: all((r / "eval.json").exists() for r in runs)  # noqa: E731
    logs = [r / "log.csv" for r in runs]
    hits = _kill_loop(lambda: cmd, done, logs, 4 * 12, 1, lambda: _no_orphans(runs), SWEEP_KILLS)
    assert hits >= SWEEP_KILLS - 1
    for r in runs:
        with open(r / "log.csv", newline="") as fh:
            assert [int(row["episode"]) for row in csv.DictReader(fh)] == list(range(1, 13))
        assert json.loads((r / "eval.json").read_text())["total"] == 3
        assert not (r / "CLAIM").exists()
    table = (out / "table.csv").read_text()
    assert "NC" in table and "BAND:0:0.5" in table


def test_an_interrupted_sweep_stops_now_and_resumes(tmp_path):
    """Ctrl-C, then a kill (SIGTERM), each ends a sweep within seconds, its workers with it,
    not when the runs in progress end; the next sweep resumes those runs."""
    out = tmp_path / "sweep"
    episodes = 40
    args = ["table4", "--out", out, "--map", "room", "--presets", "NC", "--seeds", 0, 1]
    args += ["--episodes", episodes, "--test-episodes", 2, "--jobs", 2, *SMALL]
    runs = [out / f"tuned-NC-s{s}" for s in (0, 1)]
    logs = [r / "log.csv" for r in runs]
    # a shell's background job inherits SIGINT ignored; a user's Ctrl-C reaches a sweep that
    # was started in the foreground, so the test starts it with the default disposition
    default_sigint = lambda: signal.signal(signal.SIGINT, signal.SIG_DFL)  # noqa: E731
    for sig in (signal.SIGINT, signal.SIGTERM):
        rows = _rows(logs)
        proc = subprocess.Popen(
            _dlmkit(*args), stderr=subprocess.DEVNULL, preexec_fn=default_sigint
        )
        give_up = time.monotonic() + 120
        while _rows(logs) < rows + 6 and time.monotonic() < give_up:
            time.sleep(0.05)
        assert proc.poll() is None, "the sweep ended before it could be interrupted"
        proc.send_signal(sig)
        assert proc.wait(timeout=30) == 130
        _no_orphans(runs)
        # it stopped mid-run: a sweep that waited for its runs would have trained and tested
        # them
        assert _rows(logs) < 2 * episodes
        assert not any((r / "eval.json").exists() for r in runs)
    last = subprocess.run(_dlmkit(*args), capture_output=True, text=True, timeout=600)
    assert last.returncode == 0, last.stderr
    for r in runs:
        with open(r / "log.csv", newline="") as fh:
            assert [int(row["episode"]) for row in csv.DictReader(fh)] == list(range(1, 41))
        assert json.loads((r / "eval.json").read_text())["total"] == 2


def test_an_interrupted_training_says_how_to_resume_it(tmp_path, capsys):
    """Ctrl-C (SIGINT's KeyboardInterrupt, raised here by a timer) while ``dlmkit train``
    trains: the last line names the run's own folder to resume."""
    import shlex

    from dlmkit.cli import main

    out = tmp_path / "my runs" / "nc"
    episodes = 100_000  # far more than 2 s can train on any machine: the timer always cuts it
    args = ["train", "--out", out, "--map", "room", "--curriculum", "NC", "--episodes", episodes]

    def ctrl_c(signum, frame):
        raise KeyboardInterrupt

    before = signal.signal(signal.SIGALRM, ctrl_c)
    signal.setitimer(signal.ITIMER_REAL, 2.0)
    try:
        rc = main(list(map(str, [*args, *SMALL])))
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, before)
    err = capsys.readouterr().err
    assert rc == 130 and _rows([out / "log.csv"]) < episodes, err
    resume = f"dlmkit train --resume {shlex.quote(str(out))} goes on"
    assert err.splitlines()[-1].endswith(f"the last checkpoint is kept: {resume}")
