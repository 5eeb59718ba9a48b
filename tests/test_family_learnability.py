"""The (family, band) learnability curriculum (FLRN): a task is a group of maps and a bin, the
map is drawn uniformly within the group, outcomes are credited to the group of the map played;
and on the real trainer over generated maps of two families."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dlmkit.curriculum import FamilyLearnability, preset
from dlmkit.errors import CheckpointError, ConfigError

LABELS = ["rooms", "halls", "rooms", "halls", "rooms", "halls"]


def _bound(**kw):
    c = FamilyLearnability(seed=0, **kw)
    c.bind_groups(LABELS)
    return c


def test_the_tasks_are_groups_times_bins_and_maps_come_from_the_chosen_group():
    c = _bound(bins=3)
    assert c.groups == ("halls", "rooms") and len(c.tasks) == 6
    seen = set()
    for _ in range(600):
        m = c.next_map(6)
        key = c._chosen
        assert LABELS[m] == c.groups[key[0]]
        seen.add(m)
        c.band()
        c.update(False)
    assert seen == set(range(6))  # every map of each group is played


def test_draws_follow_the_learnability_of_each_groups_bins():
    c = _bound(bins=2, explore=0.0)
    for key, outcomes in {(0, 0): [1] * 20, (0, 1): [1, 0] * 10, (1, 0): [0] * 20}.items():
        for s in outcomes:
            c.record(key, s)
    draws = []
    for _ in range(4000):
        m = c.next_map(6)
        b = round(c.band()[0] * 2)
        draws.append((c.groups.index(LABELS[m]), b))
    w = dict(zip(c.tasks, c.weights(), strict=True))
    for k in c.tasks:  # binomial: within 4 standard deviations
        p = w[k] / sum(w.values())
        assert abs(draws.count(k) - 4000 * p) < 4 * np.sqrt(4000 * p * (1 - p)) + 1
    assert draws.count((0, 1)) > draws.count((0, 0))


def test_an_outcome_is_credited_to_the_group_of_the_map_given():
    c = _bound(bins=2)
    c.update(True, (0.5, 1.0), map_index=1)  # map 1 is a hall: group 0
    c.update(False, (0.0, 0.5), map_index=4)  # map 4 a room: group 1
    s, n = c.counts()
    got = {k: (int(a), int(b)) for k, a, b in zip(c.tasks, s, n, strict=True) if b}
    assert got == {(0, 1): (1, 1), (1, 0): (0, 1)}


def test_unbound_every_map_is_one_group():
    c = FamilyLearnability(bins=2, seed=1)
    assert len(c.tasks) == 2
    assert {c.next_map(5) for _ in range(200)} == set(range(5))


def test_binding_is_checked():
    c = _bound()
    with pytest.raises(ConfigError, match="bound to 6 maps, but the run has 3"):
        c.next_map(3)
    c.update(True, (0.0, 0.2), map_index=0)
    with pytest.raises(ConfigError, match="has started"):
        c.bind_groups(LABELS)


def test_state_round_trips_through_json_and_refuses_other_groups():
    from tests.test_map_learnability import play

    a = _bound()
    play(a, 6, 40)
    a.next_map(6)  # chosen, not yet handed out: the state keeps it
    b = _bound()
    b.load_state_dict(json.loads(json.dumps(a.state_dict())))
    assert b.band() == a.band()
    assert play(b, 6, 30) == play(a, 6, 30)
    other = FamilyLearnability(seed=0)
    other.bind_groups(["rooms", "corridors"])
    with pytest.raises(CheckpointError, match="groups"):
        other.load_state_dict(a.state_dict())


def test_on_the_real_trainer_it_draws_maps_of_the_chosen_family_and_resumes_exactly(
    tmp_path, monkeypatch
):
    pytest.importorskip("torch")
    pytest.importorskip("pymunk")
    from dlmkit.rl.schedule import curriculum_seed
    from dlmkit.rl.trainer import train
    from tests.test_many_maps import assert_resume_is_exact, config, rows

    monkeypatch.setenv("DLMKIT_CACHE", str(tmp_path / "cache"))
    cfg = config("rooms,halls:2@3", curriculum="FLRN", episodes=8)
    train(cfg, tmp_path / "whole")
    log = rows(tmp_path / "whole")
    c = preset("FLRN", episodes=8, seed=curriculum_seed(cfg.seed))
    names = ["rooms-s3-0000", "halls-s3-0000", "rooms-s3-0001", "halls-s3-0001"]
    c.bind_groups([n.split("-")[0] for n in names])
    for r in log:  # the trainer's draws are the curriculum's, drawn again from its seed
        assert r["map"] == names[c.next_map(4)]
        assert (float(r["band_low"]), float(r["band_high"])) == pytest.approx(c.band())
        c.update(r["success"] == "1", map_index=names.index(r["map"]))
    assert_resume_is_exact(cfg, tmp_path / "cut", log, at=4)


def test_fdr_draws_families_then_bins_uniformly_whatever_their_sizes_or_outcomes():
    labels = ["rooms"] * 9 + ["halls"]  # nine maps of one family, one of the other
    draws = {}
    for name in ("FDR", "FLRN"):
        c = preset(name, seed=4)
        c.bind_groups(labels)
        for _ in range(20):  # the rooms' easiest bin is mastered
            c.record((1, 0), True)
        got = []
        for _ in range(5000):
            m = c.next_map(10)
            got.append((labels[m], round(c.band()[0] * c.bins)))
        draws[name] = got
    fdr = draws["FDR"]
    n, p = len(fdr), 1 / 10  # 2 families × 5 bins, each drawn with probability 1/10
    for family in ("rooms", "halls"):
        for b in range(5):
            assert abs(fdr.count((family, b)) - n * p) < 4 * np.sqrt(n * p * (1 - p))
    # FLRN, on the same outcomes, turns away from the mastered task
    assert draws["FLRN"].count(("rooms", 0)) < 0.6 * fdr.count(("rooms", 0))
