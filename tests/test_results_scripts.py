"""The scripts behind results/table4 against fabricated tables and run files: the comparison
with the paper's Table 4 and the export of per-start outcomes."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import pytest

from dlmkit.experiments.report import PAPER_TABLE4

from .conftest import ROOT

SCRIPTS = ROOT / "results" / "table4"


def _script(name, *args):
    return subprocess.run(
        [sys.executable, str(SCRIPTS / name), *map(str, args)],
        capture_output=True,
        text=True,
        timeout=120,
    )


def _row(preset, successes):
    return {
        "preset": preset,
        "seeds": list(range(len(successes))),
        "per_seed": [f"{k}/200" for k in successes],
        "mean_rate": sum(successes) / 200 / len(successes),
        "train_env_steps": [100 * k for k in successes],  # more training, more success
    }


def test_compare_orders_the_rows_against_the_papers(tmp_path):
    # every row's seeds score the paper's successes -1, +0, +1: the same ordering as Table 4
    rows = [_row(n, [k - 1, k, k + 1]) for n, (k, _, _) in PAPER_TABLE4.items()]
    rows.append(_row("NC/best", [1, 2, 3]))  # other tests of a row are left out
    (tmp_path / "table.json").write_text(json.dumps(rows))
    r = _script("compare.py", tmp_path / "table.json")
    assert r.returncode == 0, r.stderr
    out = r.stdout
    assert "rows: 27 of 27; manual curricula: 24 of 24" in out
    assert "Spearman rho +1.00" in out and "Kendall tau +1.00" in out
    assert "env steps against test success over 27 rows: Spearman rho +1.00" in out
    assert "| manual rows below NC | 24 of 24 | 24 |" in out
    assert "| best manual | UI1 0.725 (paper's UI1: 0.725) | UI1 0.725" in out
    assert "| worst manual | CCI3 0.235" in out
    # PP2 - PP1 = (181 - 174) / 200 at every seed: 3.5 points, no spread
    assert "PP2 - PP1: +3.5 [+3.5, +3.5] points (seeds +3.5, +3.5, +3.5)" in out
    assert "by partition: concave: 0.530 (paper 0.530, 8 rows)" in out
    # the seeds of a row differ by 1 success: far less than the rows do
    assert "seed-to-seed SD within a row 0.5 points" in out


def test_compare_on_a_partial_table(tmp_path):
    (tmp_path / "table.json").write_text(
        json.dumps([_row("NC", [150, 160]), _row("UU1", [120]), _row("PP2", [170, 180])])
    )
    (tmp_path / "nc2000.json").write_text(json.dumps([_row("NC", [160, 166])]))
    extra = f"NC2000={tmp_path / 'nc2000.json'}"
    r = _script("compare.py", tmp_path / "table.json", "--extra", extra)
    assert r.returncode == 0, r.stderr
    assert "rows: 4 of 27; manual curricula: 1 of 24" in r.stdout
    assert "PP2 - PP1: n/a (a row is missing)" in r.stdout
    assert "| NC2000 | 0.815 | nan |" in r.stdout
    # t(1) = 12.706, SD of (5, 7) = sqrt(2): 6 ± 12.7
    assert "PP2 - NC2000: +6.0 [-6.7, +18.7] points (seeds +5.0, +7.0)" in r.stdout


@pytest.fixture
def two_runs(tmp_path):
    pytest.importorskip("torch")
    from dlmkit.rl.settings import setting

    starts = [[1.0, 1.5, 0.0], [3.0, 1.5, 0.5], [2.0, 2.0, -1.0]]
    runs = tmp_path / "runs"
    for preset, won in (("NC", [1, 0, 1]), ("UU1", [0, 0, 1])):
        d = runs / f"tuned-{preset}-s0"
        d.mkdir(parents=True)
        setting("tuned", map="room", curriculum=preset).save(d / "config.json")
        episodes = [
            {
                "object_pose": p,
                "robot_pose": [0.5, 0.5, 0.0],
                "start_difficulty": 0.1 * i,
                "start_clearance": 0.2,
                "success": bool(w),
            }
            for i, (p, w) in enumerate(zip(starts, won, strict=True))
        ]
        test = {"curriculum": preset, "seed": 0, "successes": sum(won), "episodes": episodes}
        (d / "eval.json").write_text(json.dumps(test))
    return runs


def test_export_starts_writes_each_runs_outcome_per_start(two_runs, tmp_path):
    r = _script("export_starts.py", two_runs, "--out", tmp_path)
    assert r.returncode == 0, r.stderr
    with open(tmp_path / "starts.csv") as fh:
        starts = list(csv.DictReader(fh))
    assert [float(s["x"]) for s in starts] == [1.0, 3.0, 2.0]
    ratio = [float(s["euclidean_ratio"]) for s in starts]
    assert all(0 <= v <= 1 for v in ratio) and ratio[1] < ratio[0]  # (3, 1.5) is nearer the goal
    with open(tmp_path / "outcomes.csv") as fh:
        outcomes = {r["preset"]: r["outcomes"] for r in csv.DictReader(fh)}
    assert outcomes == {"NC": "101", "UU1": "001"}
    both = _script("compare.py", _table(tmp_path), "--starts", tmp_path)
    assert both.returncode == 0, both.stderr
    assert (
        "2 of 3 starts are failed by at least half of the 2 runs and hold 100% of all"
        in both.stdout
    )


def test_export_starts_refuses_runs_tested_on_other_starts(two_runs, tmp_path):
    f = two_runs / "tuned-UU1-s0" / "eval.json"
    test = json.loads(f.read_text())
    test["episodes"][0]["object_pose"] = [1.1, 1.5, 0.0]
    f.write_text(json.dumps(test))
    r = _script("export_starts.py", two_runs, "--out", tmp_path)
    assert r.returncode != 0 and "tested on different starts" in r.stderr


def _table(folder):
    (folder / "table.json").write_text(json.dumps([_row("NC", [150]), _row("UU1", [120])]))
    return folder / "table.json"


def test_training_counts_the_episodes_that_started_at_the_goal(tmp_path):
    for preset, steps in (("UU1", [1, 1, 30, 12]), ("NC", [5, 1, 40, 40])):
        d = tmp_path / f"tuned-{preset}-s0"
        d.mkdir()
        won = [1, 1, 0, 1] if preset == "UU1" else [1, 0, 1, 1]
        rows = "".join(
            f"{i + 1},{n},{w}\n" for i, (n, w) in enumerate(zip(steps, won, strict=True))
        )
        (d / "log.csv").write_text("episode,steps,success\n" + rows)
        (d / "eval.json").write_text("{}")
    (tmp_path / "tuned-PP1-s0").mkdir()  # unfinished: left out
    (tmp_path / "tuned-PP1-s0" / "log.csv").write_text("episode,steps,success\n1,1,1\n")
    r = _script("training.py", tmp_path)
    assert r.returncode == 0, r.stderr
    lines = [line for line in r.stdout.splitlines() if line.startswith("| ") and "runs" not in line]
    assert lines == [
        "| NC | 1 | 4 | 86 | 0 (0%) | 0.75 |",  # a first-step failure does not count
        "| UU1 | 1 | 4 | 44 | 2 (50%) | 0.75 |",
    ]
