"""The scripts behind results/table4 against fabricated tables and run files: the comparison
with the paper's Table 4 and the export of per-start outcomes."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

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
    # the paper's partitions differ by less than its rows do: uniform 0.619, concave 0.530
    assert "Kruskal-Wallis over the row means p 0.37 (paper's rows: p 0.37)" in out
    assert "partition uniform - concave (mean of its rows): +8.9 [+8.9, +8.9] points" in out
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
    assert "rows: 3 of 27 (and 1 more: NC2000); manual curricula: 1 of 24" in r.stdout
    assert "PP2 - PP1: n/a (a row is missing)" in r.stdout
    assert "| NC2000 | 0.815 | — |" in r.stdout
    # t(1) = 12.706, SD of (5, 7) = sqrt(2): 6 ± 12.7
    assert "PP2 - NC2000: +6.0 [-6.7, +18.7] points (seeds +5.0, +7.0)" in r.stdout


def test_compare_on_one_seed_per_row_says_what_it_cannot_tell(tmp_path):
    names = ["NC", "UU1", "UU2", "UI1", "UD1", "GS"]
    (tmp_path / "table.json").write_text(json.dumps([_row(n, [100 + k]) for k, n in
                                                     enumerate(names)]))  # fmt: skip
    r = _script("compare.py", tmp_path / "table.json")
    assert r.returncode == 0 and "Warning" not in r.stderr, r.stderr
    assert "one-way ANOVA over their per-seed rates: n/a (one seed per row)" in r.stdout
    assert "no seed-to-seed SD (one seed per row)" in r.stdout and "nan" not in r.stdout
    assert "by stage lengths: decreasing: 0.520 (paper 0.705, 1 row);" in r.stdout
    assert "UD1 - NC: +2.0 (one seed)" in r.stdout  # the best manual row
    assert "rows: 5 of 27 (and 1 more: GS);" in r.stdout and "| GS | 0.525 | — |" in r.stdout
    assert "GS - NC: +2.5 (one seed)" in r.stdout  # dlmkit's own curricula against NC
    # every manual row is of the uniform partition, and two stage-length groups hold one row
    assert "partition uniform - convex" not in r.stdout and "Kruskal" not in r.stdout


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


# -- make.sh keeps the committed tables -------------------------------------------------------


def _result(seed, successes, total=200, test_seed=12345):
    """A test result as dlmkit eval writes it (the fields the table reads)."""
    return {
        "success_rate": successes / total,
        "successes": successes,
        "total": total,
        "seed": seed,
        "test_seed": test_seed,
        "policy": "final",
        "epsilon": 0.0,
        "band": [0.0, 1.0],
        "robot_travel": 7.0,
        "object_travel": 3.0,
    }


def _tuned_run(runs, preset, seed, successes, **changes):
    """A run folder as table4 leaves it: the run's config and its test result."""
    pytest.importorskip("torch")
    from dlmkit.experiments.report import folder_name
    from dlmkit.rl.settings import setting

    d = runs / folder_name("tuned", preset, seed, {})
    d.mkdir(parents=True)
    setting("tuned", curriculum=preset, seed=seed, **changes).save(d / "config.json")
    (d / "eval.json").write_text(json.dumps(_result(seed, successes)))
    return d


def _make(tmp_path, runs, **env):
    """results/table4/make.sh in a copy of the repository's results/table4 (the committed
    tables with it), on the runs folder ``runs``."""
    import os
    import shutil

    here = tmp_path / "repo" / "results" / "table4"
    if not here.exists():
        shutil.copytree(SCRIPTS, here)
    bin_dir = str(Path(sys.executable).parent)
    env = {**os.environ, "PATH": bin_dir + os.pathsep + os.environ["PATH"], "RUNS": str(runs),
           "PYTHONPATH": str(ROOT), **env}  # fmt: skip
    r = subprocess.run(["bash", str(here / "make.sh")], capture_output=True, text=True, env=env,
                       timeout=300)  # fmt: skip
    return r, here


def test_make_keeps_the_tables_when_collect_finds_runs_of_other_settings(tmp_path):
    """The README's rehearsal (a short sweep into runs/table4), then COLLECT=1 make.sh: the
    rehearsal's runs are refused, the 27-row table stays."""
    runs = tmp_path / "runs"
    _tuned_run(runs, "NC", 0, 120, episodes=30)
    _tuned_run(runs, "PP1", 0, 130, episodes=30)
    r, here = _make(tmp_path, runs, COLLECT="1")
    assert (here / "table.json").read_bytes() == (SCRIPTS / "table.json").read_bytes()
    assert (here / "table.md").read_bytes() == (SCRIPTS / "table.md").read_bytes()
    assert r.returncode != 0
    assert "holds a run with other settings: episodes 30 (asked None)" in r.stderr


def test_make_keeps_the_tables_when_the_new_one_has_fewer_rows_or_seeds(tmp_path):
    runs = tmp_path / "runs"
    _tuned_run(runs, "NC", 0, 170)  # trained the same way, but one run of 81
    r, here = _make(tmp_path, runs, COLLECT="1")
    assert (here / "table.json").read_bytes() == (SCRIPTS / "table.json").read_bytes()
    assert (here / "table.csv").read_bytes() == (SCRIPTS / "table.csv").read_bytes()
    assert r.returncode == 1
    assert "26 of its 27 rows are missing (UU1, UU2, UI1" in r.stderr
    assert "NC lacks seeds 1 2" in r.stderr and "FORCE=1" in r.stderr


def test_may_replace_wants_every_row_and_seed_made_the_same_way(tmp_path):
    old = json.loads((SCRIPTS / "table.json").read_text())
    assert all(r["train_args"][:2] == ["--setting", "tuned"] for r in old)

    def check(new):
        (tmp_path / "new.json").write_text(json.dumps(new))
        return _script("may_replace.py", SCRIPTS / "table.json", tmp_path / "new.json")

    more = [dict(r, seeds=[*r["seeds"], 3]) for r in old] + [dict(old[0], preset="GS")]
    assert check(old).returncode == 0 and check(more).returncode == 0
    other = [dict(r, eval_args=["--episodes", "100", "--seed", "12345"]) for r in old]
    r = check(other)
    assert r.returncode == 1 and "NC has eval_args ['--episodes', '100'" in r.stderr


def test_run_args_derives_what_table4_records(tmp_path):
    """The arguments added to the committed table.json are those that dlmkit table4 records
    for runs of its sittings' settings."""
    pytest.importorskip("torch")
    from dlmkit.experiments.report import collect

    committed = {r["preset"]: r for r in json.loads((SCRIPTS / "table.json").read_text())}
    runs = tmp_path / "runs"
    for preset in ("NC", "PP2"):
        _tuned_run(runs, preset, 1, 170)
    for row in collect(runs, ["NC", "PP2"], [0, 1, 2], "tuned"):
        want = committed[row["preset"]]
        assert (row["train_args"], row["eval_args"]) == (want["train_args"], want["eval_args"])


def test_paired_cuts_an_interval_at_zero_as_table4_does(tmp_path):
    pytest.importorskip("torch")
    from dlmkit.experiments.report import collect

    for seed, k in enumerate([0, 0, 30]):  # mean 0.05, t half-width 0.215
        _tuned_run(tmp_path, "NC", seed, k)
    for seed, k in enumerate([200, 200, 170]):
        _tuned_run(tmp_path, "PP1", seed, k)
    r = subprocess.run([sys.executable, str(ROOT / "results" / "paired.py"), str(tmp_path), "NC",
                        "PP1"], capture_output=True, text=True, timeout=120)  # fmt: skip
    assert r.returncode == 0, r.stderr
    rows = {row["preset"]: row for row in collect(tmp_path, ["NC", "PP1"], [0, 1, 2], "tuned")}
    assert rows["NC"]["seed_ci"][0] == 0.0 and rows["PP1"]["seed_ci"][1] == 1.0
    assert f"| NC | 0, 0, 30 | 0.050 [0.00, {rows['NC']['seed_ci'][1]:.2f}] |" in r.stdout
    assert f"| PP1 | 200, 200, 170 | 0.950 [{rows['PP1']['seed_ci'][0]:.2f}, 1.00] |" in r.stdout


def _transfer_rows(path: Path, rates: dict[str, dict[str, int]]) -> None:
    """A rows.csv of the generalist's test: policy -> map -> successes of 10 (a map with a
    family prefix is a held-out one)."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["policy", "arm", "seed", "map", "family", "successes", "episodes", "spl"])
        for policy, maps in rates.items():
            arm, _, seed = policy.rpartition("-s")
            for m, k in maps.items():
                family = m.split("-")[0] if "-" in m else ""
                w.writerow([policy, arm, seed, m, family, k, 10, k / 20])


def test_generalist_merge_pairs_arms_by_seed_and_draws_specialists_as_marks(tmp_path):
    held = {f"rooms-s2000-{k:04d}": k for k in range(10)}
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    _transfer_rows(
        a / "rows.csv",
        {
            "mlrn-s0": {**held, "depot": 8},
            "mlrn-s1": {**{m: min(k + 1, 10) for m, k in held.items()}, "depot": 9},
            "dr-s0": {**{m: max(k - 1, 0) for m, k in held.items()}, "depot": 6},
        },
    )
    _transfer_rows(b / "rows.csv", {"dr-s1": {**held, "depot": 7}, "spec-s0": {"depot": 5}})
    script = ROOT / "results" / "generalist" / "transfer.py"
    out = tmp_path / "merged"
    r = subprocess.run(
        [sys.executable, script, out, "--merge", a, b, "--paired", "mlrn:dr"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    m, lo, hi = summary["paired"]["mlrn-dr"]["generated"]
    # seed 0: +0.1 on 9 of 10 maps (map 0 is 0 for both) -> +0.09; seed 1: +0.1 on every map
    assert m == pytest.approx(0.095) and lo < 0.09 and hi > 0.1
    assert summary["paired"]["mlrn-dr"]["depot"][0] == pytest.approx((0.2 + 0.2) / 2)
    assert "mlrn − dr" in (out / "table.md").read_text()
    assert "generated" not in summary["arms"]["spec"]["figures"]  # tested on its map alone
    fig = tmp_path / "t.png"
    r = subprocess.run(
        [sys.executable, script.with_name("figure.py"), out / "summary.json", "-o", fig],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0 and fig.stat().st_size > 0, r.stderr
    some = tmp_path / "some.png"
    figure = [sys.executable, script.with_name("figure.py"), out / "summary.json", "-o", some]
    r = subprocess.run([*figure, "--arms", "dr"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and some.read_bytes() != fig.read_bytes(), r.stderr
    r = subprocess.run(
        [*figure, "--arms", "dr", "nope"], capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 2 and "no arm nope" in r.stderr.splitlines()[-1]


def test_by_difficulty_groups_maps_by_one_seed_and_compares_on_the_others(tmp_path):
    """A map's group comes from B's first seed, its scores from the other seeds: a map where B's
    seed 0 was lucky (10/10) but seeds 1 and 2 score 2 and 4 lands in the top group with B's
    mean 0.3 there, not 1.0."""
    lucky, hard = "rooms-s2000-0000", "rooms-s2000-0001"
    rows = tmp_path / "rows.csv"
    _transfer_rows(
        rows,
        {
            "dr-s0": {lucky: 10, hard: 3},
            "dr-s1": {lucky: 2, hard: 5},
            "dr-s2": {lucky: 4, hard: 7},
            "fl-s0": {lucky: 0, hard: 0},  # A's seed 0 is left out as well
            "fl-s1": {lucky: 6, hard: 6},
            "fl-s2": {lucky: 8, hard: 8},
            "dr-s3": {"warehouse": 10},  # named maps are not held-out maps
        },
    )
    script = ROOT / "results" / "generalist" / "by_difficulty.py"
    r = subprocess.run(
        [sys.executable, str(script), str(rows), "fl", "dr"], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert "| [0.00, 0.50) | 1 | 0.700 | 0.600 | +10.0 |" in lines
    assert "| [0.95, 1.00] | 1 | 0.700 | 0.300 | +40.0 |" in lines
    assert len(lines) == 4  # header, rule, the two groups that hold a map
    r = subprocess.run(
        [sys.executable, str(script), str(rows), "nope", "dr"], capture_output=True, text=True
    )
    assert r.returncode != 0 and "no held-out rows for nope" in r.stderr


def test_a_sweep_started_from_shipped_records_trains_only_the_runs_they_lack(tmp_path):
    """results/records.py ships each finished run's config, log and test (no policy, no
    checkpoint); a later sweep over them keeps those runs and trains the rest, and its table
    holds the shipped runs' rows as the first sweep wrote them."""
    pytest.importorskip("torch")
    from .conftest import run_cli as dlmkit

    def sweep(out, *presets):
        args = ["table4", "--out", out, "--map", "room", "--presets", *presets, "--seeds", 0]
        r = dlmkit(*args, "--episodes", 2, "--test-episodes", 3, "--no-progress", "--jobs", 1)
        assert r.returncode == 0, r.stderr
        return r.stderr

    def records(src, dst):
        script = ROOT / "results" / "records.py"
        r = subprocess.run([sys.executable, str(script), str(src), str(dst)], capture_output=True,
                           text=True, timeout=120)  # fmt: skip
        assert r.returncode == 0, r.stderr
        return r.stdout

    first, shipped, later = tmp_path / "first", tmp_path / "shipped", tmp_path / "later"
    sweep(first, "NC", "band:0:0.5")
    assert records(first, shipped) == f"2 run records copied to {shipped}\n"
    assert records(first, shipped) == f"0 run records copied to {shipped}\n"  # nothing undone
    for run in shipped.glob("tuned-*"):
        assert sorted(f.name for f in run.iterdir()) == ["config.json", "eval.json", "log.csv"]
    assert (shipped / "sittings.jsonl").read_text() == (first / "sittings.jsonl").read_text()

    records(shipped, later)
    err = sweep(later, "NC", "band:0:0.5", "band:0.5:1")
    assert "1 done, 0 running, 0 failed, 0 waiting, 2 kept" in err, err
    assert not (later / "tuned-NC-s0" / "policy.pt").exists()
    assert (later / "tuned-BAND:0.5:1-s0" / "policy.pt").exists()
    rows = {r["preset"]: r for r in json.loads((later / "table.json").read_text())}
    for row in json.loads((first / "table.json").read_text()):
        assert rows[row["preset"]] == row
    assert len((later / "sittings.jsonl").read_text().splitlines()) == 2  # the first's, its own


def test_paired_adds_the_seeds_of_a_committed_table_that_the_folder_lacks(tmp_path):
    pytest.importorskip("torch")
    runs = tmp_path / "runs"
    for preset, ks in {"NC": [80, 90], "REV": [100, 95]}.items():
        for seed, k in enumerate(ks):
            _tuned_run(runs, preset, seed, k)
    table = tmp_path / "table.json"
    table.write_text(json.dumps([_row("NC", [1, 2, 3]), _row("REV", [4, 5, 6])]))  # seeds 0-2
    r = subprocess.run([sys.executable, str(ROOT / "results" / "paired.py"), str(runs), "NC",
                        "REV", "--table", str(table)], capture_output=True, text=True,
                       timeout=120)  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "| NC | 80, 90, 3 |" in r.stdout and "| REV | 100, 95, 6 |" in r.stdout  # folder first
    assert "| REV − NC | 0, 1, 2 | +10.0, +2.5, +1.5 |" in r.stdout
