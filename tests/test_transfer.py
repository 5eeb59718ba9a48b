"""The transfer test (dlmkit.experiments.transfer): a real trained policy and the scripted
pusher played on map files, rows kept across an interruption, and the summary's figures
against hand computations."""

from __future__ import annotations

import pytest

from dlmkit.errors import ConfigError
from dlmkit.experiments.transfer import TestMap, paired, play_maps, read_rows, summarise


def _rows(rates):
    """Rows of one policy per (label, family, map, successes of 10)."""
    return [
        {"policy": p, "map": m, "family": f, "successes": s, "episodes": 10, "spl": s / 20,
         "rate": s / 10}
        for p, f, m, s in rates
    ]  # fmt: skip


def test_the_summary_figures_match_a_hand_computation():
    rates = [("a-s0", "rooms", f"r{k}", k) for k in range(10)]  # 0 … 9 of 10
    rates += [("a-s0", "halls", f"h{k}", 10) for k in range(10)]
    rates += [("a-s0", "", "hall", 7), ("a-s1", "rooms", "r0", 5), ("a-s1", "", "hall", 9)]
    s = summarise(_rows(rates))
    a0 = s["policies"]["a-s0"]
    assert a0["generated"] == pytest.approx((45 / 10 + 100 / 10) / 20)
    assert a0["worst_10"] == pytest.approx((0 + 0.1) / 2)  # the 2 lowest of 20 maps
    assert a0["family:rooms"] == pytest.approx(0.45) and a0["family:halls"] == 1.0
    assert a0["hall"] == 0.7 and a0["spl"] == pytest.approx(a0["generated"] / 2)
    arm = s["arms"]["a"]
    assert arm["seeds"] == ["0", "1"]
    m, lo, hi = arm["figures"]["hall"]
    # the t interval of 0.7 and 0.9 is 0.8 ± 12.706 * 0.1: cut to the rates' [0, 1]
    assert m == pytest.approx(0.8) and (lo, hi) == (0.0, 1.0)
    m, lo, hi = arm["figures"]["family:rooms"]  # 0.45 and 0.5: 0.475 ± 12.706 * 0.025
    assert m == pytest.approx(0.475)
    assert hi - m == pytest.approx(12.706205 * 0.025, rel=1e-6) and m - lo == pytest.approx(hi - m)


def test_a_policy_tested_on_named_maps_only_has_no_generated_figures():
    s = summarise(_rows([("depot-nc-s0", "", "depot", 6), ("depot-nc-s1", "", "depot", 8)]))
    assert s["policies"]["depot-nc-s0"] == {"generated_maps": 0, "depot": 0.6}
    assert s["arms"]["depot-nc"]["figures"]["depot"][0] == pytest.approx(0.7)
    assert "generated" not in s["arms"]["depot-nc"]["figures"]


def test_paired_differences_use_the_shared_seeds_only():
    rates = [("a-s0", "rooms", "r", 8), ("a-s1", "rooms", "r", 6), ("a-s2", "rooms", "r", 9)]
    rates += [("b-s0", "rooms", "r", 5), ("b-s1", "rooms", "r", 5)]
    m, lo, hi = paired(_rows(rates), "a", "b")
    assert m == pytest.approx(0.2) and lo < 0.2 < hi  # seeds 0 and 1: +0.3, +0.1
    with pytest.raises(ConfigError, match="share no training seed"):
        paired(_rows(rates), "a", "c")


def test_a_real_policy_and_the_scripted_pusher_on_map_files_resume_where_they_stopped(
    tmp_path, monkeypatch
):
    pytest.importorskip("torch")
    pytest.importorskip("pymunk")
    from dlmkit.rl.trainer import train
    from tests.test_many_maps import config, write_two_maps

    monkeypatch.setenv("DLMKIT_CACHE", str(tmp_path / "cache"))
    folder = write_two_maps(tmp_path / "maps", second="rooms-s9-0000")
    train(config(folder, episodes=4), tmp_path / "run")
    maps = [TestMap(str(folder / "a.yaml")), TestMap(str(folder / "rooms-s9-0000.yaml"), "rooms")]
    rows_path = tmp_path / "rows.csv"

    calls = []

    def stop_after_two(line):
        calls.append(line)
        if len(calls) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        play_maps({"x-s0": tmp_path / "run"}, maps, rows_path, episodes=3,
                  references=["scripted"], log=stop_after_two)  # fmt: skip
    assert len(read_rows(rows_path)) == 2
    play_maps({"x-s0": tmp_path / "run"}, maps, rows_path, episodes=3, references=["scripted"],
              log=calls.append)  # fmt: skip
    rows = read_rows(rows_path)
    assert len(calls) == 4 and len(rows) == 4  # the two kept rows were not played again
    assert {(r["policy"], r["map"]) for r in rows} == {
        (p, m) for p in ("x-s0", "scripted") for m in ("a", "rooms-s9-0000")
    }
    assert all(r["episodes"] == 3 and 0 <= r["spl"] <= r["rate"] + 1e-5 for r in rows)
    # the same starts for every player: a second test of the same policy gives the same row
    again = tmp_path / "again.csv"
    play_maps({"x-s0": tmp_path / "run"}, maps[:1], again, episodes=3, log=lambda s: None)
    first = next(r for r in rows if r["policy"] == "x-s0" and r["map"] == "a")
    assert read_rows(again)[0]["successes"] == first["successes"]
    with pytest.raises(ConfigError, match="unknown"):
        play_maps({"x-s0": tmp_path / "run"}, maps, rows_path, references=["oracle"])
