"""The (map, band) learnability curriculum (MLRN): its draws and credit on their own, and on the
real trainer over two tiny maps, where it chooses each episode's map."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dlmkit.curriculum import MapLearnability, preset
from dlmkit.errors import ConfigError


def test_fresh_draws_cover_the_maps_and_bins_and_the_buffer_holds_what_was_tried():
    c = MapLearnability(bins=3, fresh=1.0, seed=0)
    seen = set()
    for _ in range(300):
        m = c.next_map(4)
        lo, hi = c.band()
        seen.add((m, round(lo * 3)))
        c.update(False)
    assert seen == {(m, b) for m in range(4) for b in range(3)}
    assert sorted(c.tasks) == sorted(seen) and c.episode == 300


def test_without_fresh_draws_the_buffer_is_sampled_by_learnability():
    c = MapLearnability(bins=2, fresh=0.0, explore=0.0, seed=1)
    for key, outcomes in {(0, 0): [1] * 10, (1, 1): [1, 0] * 5, (2, 0): [0] * 10}.items():
        c.add_task(key)
        for s in outcomes:
            c.record(key, s)
    draws = [(c.next_map(3), c.band()) for _ in range(2000)]
    counts = {k: sum(1 for m, b in draws if (m, round(b[0] * 2)) == k) for k in c.tasks}
    w = {k: v for k, v in zip(c.tasks, c.weights(), strict=True)}
    expected = {k: 2000 * w[k] / sum(w.values()) for k in w}
    for k in counts:  # binomial: within 4 standard deviations
        p = expected[k] / 2000
        assert abs(counts[k] - expected[k]) < 4 * np.sqrt(2000 * p * (1 - p)) + 1
    assert counts[(1, 1)] > counts[(0, 0)] and counts[(1, 1)] > counts[(2, 0)]


def test_outcomes_are_credited_to_the_map_given_not_the_last_handed_out():
    c = MapLearnability(bins=2, fresh=1.0, seed=2)
    first = (c.next_map(50), c.band())
    second = (c.next_map(50), c.band())
    assert first != second
    c.update(True, first[1], map_index=first[0])  # the first episode ends second
    c.update(False, second[1], map_index=second[0])
    s, n = c.counts()
    got = {k: (int(a), int(b)) for k, a, b in zip(c.tasks, s, n, strict=True)}
    assert got[(first[0], round(first[1][0] * 2))] == (1, 1)
    assert got[(second[0], round(second[1][0] * 2))] == (0, 1)


def test_past_capacity_the_least_learnable_task_leaves():
    c = MapLearnability(bins=1, fresh=1.0, capacity=2, seed=0)
    c.add_task((7, 0))
    for _ in range(10):
        c.record((7, 0), True)  # mastered: p = 11/12, the least learnable
    c.add_task((8, 0))
    c.record((8, 0), False)
    c.update(True, (0.0, 1.0), map_index=9)  # a third task: the buffer is over capacity
    assert sorted(c.tasks) == [(8, 0), (9, 0)]


def play(c, n_maps: int, k: int) -> list:
    """k episodes of a curriculum over maps, every third a success: the (map, band) drawn."""
    out = []
    for i in range(k):
        m = c.next_map(n_maps)
        out.append((m, c.band()))
        c.update(i % 3 == 0, map_index=m)
    return out


def test_state_round_trips_through_json_mid_draw_and_resumes_the_same_draws():
    a = MapLearnability(seed=5, capacity=8)
    play(a, 20, 40)
    a.next_map(20)  # chosen, not yet handed out: the checkpoint must keep it
    b = MapLearnability(seed=5, capacity=8)
    b.load_state_dict(json.loads(json.dumps(a.state_dict())))
    assert b.band() == a.band()
    assert play(b, 20, 30) == play(a, 20, 30)
    with pytest.raises(ConfigError, match="the run has 3 maps"):
        c = MapLearnability(seed=5, fresh=0.0)
        c.load_state_dict(json.loads(json.dumps(a.state_dict())) | {"config": c.config()})
        while True:
            c.next_map(3)


def test_the_preset_takes_the_budget_and_seed():
    c = preset("MLRN", episodes=50, seed=[3, 1])
    assert isinstance(c, MapLearnability) and c.episodes == 50 and c.layer == "total"
    same, other = preset("MLRN", seed=[3, 1]), preset("MLRN", seed=[4, 1])
    draws = [c.next_map(1000) for _ in range(5)]
    assert draws == [same.next_map(1000) for _ in range(5)]
    assert draws != [other.next_map(1000) for _ in range(5)]


def test_on_the_real_trainer_it_chooses_each_episodes_map_and_resumes_exactly(
    tmp_path, monkeypatch
):
    pytest.importorskip("torch")
    pytest.importorskip("pymunk")
    from dlmkit.rl.trainer import train
    from tests.test_many_maps import assert_resume_is_exact, config, rows, write_two_maps

    monkeypatch.setenv("DLMKIT_CACHE", str(tmp_path / "cache"))
    folder = write_two_maps(tmp_path / "maps")
    cfg = config(folder, curriculum="MLRN", episodes=9)
    train(cfg, tmp_path / "whole")
    log = rows(tmp_path / "whole")
    # the maps logged are the ones the curriculum chose, drawn again from its seed
    from dlmkit.rl.schedule import curriculum_seed

    c = preset("MLRN", episodes=9, seed=curriculum_seed(cfg.seed))
    chosen = []
    for r in log:
        chosen.append("ab"[c.next_map(2)])
        lo, hi = c.band()
        assert (float(r["band_low"]), float(r["band_high"])) == pytest.approx((lo, hi))
        c.update(r["success"] == "1")
    assert [r["map"] for r in log] == chosen
    assert_resume_is_exact(cfg, tmp_path / "cut", log, at=5)
