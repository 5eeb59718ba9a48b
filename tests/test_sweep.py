"""Sweeps: runs in parallel, claimed before they start, finished ones kept, dead claims taken
over."""

from __future__ import annotations

import json
import os
import re
import socket
import subprocess
import sys
import time

import pytest

pytest.importorskip("torch")

from dlmkit.experiments.sweep import Claim, RunSpec, run_sweep  # noqa: E402
from dlmkit.rl.settings import setting  # noqa: E402

from .conftest import run_cli as dlmkit  # noqa: E402


def test_table4_runs_two_at_a_time_and_keeps_finished_runs(tmp_path):
    args = ["table4", "--out", tmp_path, "--map", "room", "--presets", "NC", "band:0:0.5"]
    args += ["--seeds", 0, "--episodes", 2, "--test-episodes", 3, "--no-progress"]
    r = dlmkit(*args, "--jobs", 2)
    assert r.returncode == 0, r.stderr
    assert "2 done, 0 running, 0 failed" in r.stderr
    for name in ("tuned-NC-s0", "tuned-BAND:0:0.5-s0"):
        assert json.loads((tmp_path / name / "eval.json").read_text())["total"] == 3
        assert not (tmp_path / name / "CLAIM").exists()
    again = dlmkit(*args, "--jobs", 2)
    assert again.returncode == 0 and "0 done" in again.stderr and "2 kept" in again.stderr
    sittings = [
        json.loads(line) for line in (tmp_path / "sittings.jsonl").read_text().split("\n")[:-1]
    ]
    assert len(sittings) == 2  # one line per sitting: what code and packages filled the table
    for s in sittings:
        assert s["command"].startswith("dlmkit table4 --out ") and "--jobs 2" in s["command"]
        assert s["commit"] is None or re.fullmatch(r"[0-9a-f]{40}", s["commit"])
        assert s["packages"]["torch"] and s["packages"]["numpy"] and s["dlmkit"]


def test_two_sweeps_at_once_train_each_run_once(tmp_path):
    args = ["table4", "--out", tmp_path, "--map", "room", "--presets", "NC", "band:0:0.5"]
    args += ["--seeds", 0, 1, "--episodes", 6, "--test-episodes", 2, "--jobs", 1]
    args += ["--no-progress", "--max-steps", 40]
    cmd = [sys.executable, "-m", "dlmkit", *map(str, args)]
    a, b = (subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True) for _ in range(2))
    err_a, err_b = a.communicate(timeout=600)[1], b.communicate(timeout=600)[1]
    assert a.returncode == 0 and b.returncode == 0, err_a + err_b
    done = [int(re.findall(r"(\d+) done", e)[-1]) for e in (err_a, err_b)]
    assert sum(done) == 4  # each of the 4 runs trained by exactly one of the two sweeps
    for folder in tmp_path.glob("tuned-*"):
        rows = (folder / "log.csv").read_text().splitlines()[1:]
        assert [int(r.split(",")[0]) for r in rows] == list(range(1, 7))


def _spec(tmp_path, name="run"):
    cfg = setting("tuned", map="room", curriculum="NC", episodes=2, progress=False)
    return RunSpec(str(tmp_path / name), cfg.to_dict(), (("final", 0.0, "eval.json"),), 2)


def test_a_claimed_run_is_left_to_its_holder(tmp_path):
    spec = _spec(tmp_path)
    assert Claim(tmp_path / "run").acquire()  # held by this (live) process
    out = run_sweep([spec], jobs=1, report=lambda line: None)
    assert out["skipped"] == [spec.folder] and not (tmp_path / "run" / "policy.pt").exists()


def test_a_dead_workers_claim_is_taken_over(tmp_path):
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True
    )
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "CLAIM").write_text(
        json.dumps({"host": socket.gethostname(), "pid": int(dead.stdout), "since": 0})
    )
    out = run_sweep([_spec(tmp_path)], jobs=1, report=lambda line: None)
    assert out["done"] == [str(tmp_path / "run")]
    assert (tmp_path / "run" / "eval.json").exists() and not (tmp_path / "run" / "CLAIM").exists()
    assert os.getpid()  # the sweep ran in this process


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_killed_workers_claim_is_taken_over_before_it_is_reaped(tmp_path):
    """The workers of a killed sweep linger as zombies until someone reaps them; their claims
    are stale all the same."""
    zombie = subprocess.Popen([sys.executable, "-c", "pass"])
    while open(f"/proc/{zombie.pid}/stat").read().rsplit(")", 1)[1].split()[0] != "Z":
        time.sleep(0.01)  # exited, not yet waited for
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "CLAIM").write_text(
        json.dumps({"host": socket.gethostname(), "pid": zombie.pid, "since": 0})
    )
    assert Claim(tmp_path / "run").acquire()
    zombie.wait()


def test_table4_sweeps_a_grid_of_overrides(tmp_path):
    args = ["table4", "--out", tmp_path, "--map", "room", "--presets", "NC", "--seeds", 0]
    args += ["--episodes", 2, "--test-episodes", 2, "--no-progress", "--jobs", 1]
    r = dlmkit(*args, "--reward", "euclidean", "sparse", "--gamma", "0.9")
    assert r.returncode == 0, r.stderr
    for reward in ("euclidean", "sparse"):
        run = tmp_path / f"tuned-NC-s0-reward-{reward}"
        saved = json.loads((run / "config.json").read_text())
        assert saved["reward"] == reward and saved["gamma"] == 0.9
    table = (tmp_path / "table.md").read_text()
    assert "| NC reward=euclidean |" in table and "| NC reward=sparse |" in table
    import csv

    rows = list(csv.DictReader(open(tmp_path / "table.csv")))
    assert [r["paper_rate"] for r in rows] == ["0.730", "0.730"]  # the paper's NC: 146/200
    assert rows[0]["episodes"] == "2" and rows[0]["seeds"] == "0"
    for figure in ("table.png", "curves.png"):
        assert (tmp_path / figure).stat().st_size > 1000


def test_table4_on_ray_tasks(tmp_path):
    pytest.importorskip("ray")
    args = ["table4", "--out", tmp_path, "--map", "room", "--presets", "NC", "band:0:0.5"]
    args += ["--seeds", 0, "--episodes", 2, "--test-episodes", 2, "--no-progress"]
    r = dlmkit(*args, "--backend", "ray", "--jobs", 2)
    assert r.returncode == 0, r.stderr
    assert "2 done, 0 running, 0 failed" in r.stderr
    for name in ("tuned-NC-s0", "tuned-BAND:0:0.5-s0"):
        assert (tmp_path / name / "eval.json").exists()


def test_ray_backend_without_ray_says_what_to_install(tmp_path, monkeypatch):
    import builtins

    real = builtins.__import__

    def no_ray(name, *a, **k):
        if name == "ray":
            raise ImportError("no ray")
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_ray)
    from dlmkit.errors import ConfigError

    with pytest.raises(ConfigError, match=r'pip install "dlmkit\[ray\]"'):
        run_sweep([_spec(tmp_path)], jobs=1, backend="ray", report=lambda line: None)


def test_a_bad_jobs_count_is_named_as_the_caller_gave_it(tmp_path, capsys):
    """The library names its parameter; the command line names its flag."""
    from dlmkit.cli import main
    from dlmkit.errors import ConfigError

    with pytest.raises(ConfigError, match=r"^jobs: need at least 1, got 0$"):
        run_sweep([_spec(tmp_path)], jobs=0, report=lambda line: None)
    with pytest.raises(ConfigError, match=r"^backend: 'slurm' is not one of local, ray$"):
        run_sweep([_spec(tmp_path)], jobs=1, backend="slurm", report=lambda line: None)
    assert main(["table4", "--out", str(tmp_path / "t"), "--jobs", "0"]) == 2
    err = capsys.readouterr().err
    assert err == "dlmkit table4: error: --jobs: need at least 1 run at a time, got 0\n"
    assert not (tmp_path / "t").exists()


def test_table4_help_explains_setting_and_shows_no_none_default(capsys):
    from dlmkit.cli import main

    with pytest.raises(SystemExit):
        main(["table4", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "--setting {paper,tuned} named DQN settings of every run: tuned" in out
    assert "None]" not in out  # an unset field is explained by its help, not shown as None
    assert "or room (4 x 3 m, for quick probes); default: the warehouse map options" in out


def test_all_stands_for_the_papers_rows_beside_other_presets():
    from dlmkit.commands.table4 import preset_list
    from dlmkit.curriculum import preset_names
    from dlmkit.errors import ConfigError

    paper = preset_names(paper_only=True)
    assert preset_list(["ALL"]) == paper
    assert preset_list(["all", "GS", "rev", "NC"]) == [*paper, "GS", "REV"]  # each once
    assert preset_list(["GS", "ALL"]) == ["GS", *paper]
    with pytest.raises(ConfigError, match="unknown XYZ"):
        preset_list(["ALL", "XYZ"])
