"""Curricula: ADE's gate, the paper's presets against Tables 3 and 4, good starts, exact resume."""

from __future__ import annotations

import json
import math
import os
import pickle
import subprocess
import sys

import numpy as np
import pytest

from dlmkit.curriculum import (
    AdaptiveCurriculum,
    Curriculum,
    GoodStartsCurriculum,
    ManualCurriculum,
    NoCurriculum,
    preset,
    preset_names,
)
from dlmkit.errors import CheckpointError, ConfigError

# ----------------------------------------------------------------------------- the paper's tables

# Table 3: distance-ratio intervals per stage, rounded to two decimals as printed.
TABLE3 = {
    ("uniform", 2): [(0.0, 0.50), (0.50, 1.0)],
    ("convex", 2): [(0.0, 0.25), (0.25, 1.0)],
    ("concave", 2): [(0.0, 0.71), (0.71, 1.0)],
    ("uniform", 4): [(0.0, 0.25), (0.25, 0.50), (0.50, 0.75), (0.75, 1.0)],
    ("convex", 4): [(0.0, 0.06), (0.06, 0.25), (0.25, 0.56), (0.56, 1.0)],
    ("concave", 4): [(0.0, 0.50), (0.50, 0.71), (0.71, 0.87), (0.87, 1.0)],
}

# Table 4: index, region partition, episode lengths per stage.
TABLE4 = [
    ("UU1", "uniform", [500, 500]),
    ("UU2", "uniform", [250, 250, 250, 250]),
    ("UI1", "uniform", [300, 700]),
    ("UI2", "uniform", [50, 150, 300, 500]),
    ("UI3", "uniform", [100, 200, 300, 400]),
    ("UD1", "uniform", [700, 300]),
    ("UD2", "uniform", [500, 300, 150, 50]),
    ("UD3", "uniform", [400, 300, 200, 100]),
    ("CVU1", "convex", [500, 500]),
    ("CVU2", "convex", [250, 250, 250, 250]),
    ("CVI1", "convex", [300, 700]),
    ("CVI2", "convex", [50, 150, 300, 500]),
    ("CVI3", "convex", [100, 200, 300, 400]),
    ("CVD1", "convex", [700, 300]),
    ("CVD2", "convex", [500, 300, 150, 50]),
    ("CVD3", "convex", [400, 300, 200, 100]),
    ("CCU1", "concave", [500, 500]),
    ("CCU2", "concave", [250, 250, 250, 250]),
    ("CCI1", "concave", [300, 700]),
    ("CCI2", "concave", [50, 150, 300, 500]),
    ("CCI3", "concave", [100, 200, 300, 400]),
    ("CCD1", "concave", [700, 300]),
    ("CCD2", "concave", [500, 300, 150, 50]),
    ("CCD3", "concave", [400, 300, 200, 100]),
]


def _run_lengths(c, outcomes=None):
    """Drive a curriculum to the end; return [(band, episodes), ...] in order."""
    runs: list[list] = []
    k = 0
    while not c.done:
        band = c.band()
        if runs and runs[-1][0] == band:
            runs[-1][1] += 1
        else:
            runs.append([band, 1])
        c.update(True if outcomes is None else outcomes[k])
        k += 1
        assert k < 100_000
    return [(b, n) for b, n in runs]


@pytest.mark.parametrize("name, partition, lengths", TABLE4, ids=[r[0] for r in TABLE4])
def test_manual_preset_matches_tables_3_and_4(name, partition, lengths):
    c = preset(name)
    assert isinstance(c, ManualCurriculum) and c.partition == partition
    assert c.layer == "euclidean" and c.mode == "value"
    runs = _run_lengths(c)
    assert [n for _, n in runs] == lengths
    assert sum(lengths) == c.episode == 1000
    expected = TABLE3[(partition, len(lengths))]
    for (band, _), (lo, hi) in zip(runs, expected, strict=True):
        assert band[0] == pytest.approx(lo, abs=0.005) and band[1] == pytest.approx(hi, abs=0.005)


def test_table3_is_the_partition_at_equal_lengths():
    """Table 3 lists the bands for the four 250-episode quarters of 1000 episodes."""
    for (partition, regions), bands in TABLE3.items():
        c = ManualCurriculum([1000 // regions] * regions, partition)
        seen = []
        for ep in range(1000):
            if ep % 250 == 0:
                seen.append(c.band())
            c.update(True)
        quarters = [b for b in bands for _ in range(4 // regions)]
        assert np.allclose(seen, quarters, atol=0.005)


def test_every_table4_row_is_a_preset():
    names = preset_names()
    assert names[0] == "NC" and {"PP1", "PP2"} <= set(names)
    assert [r[0] for r in TABLE4] == names[1:25]
    # Table 4's 27 rows (what `table4 --presets ALL` trains), then dlmkit's own
    assert preset_names(paper_only=True) == names[:27] == ["NC", *names[1:25], "PP1", "PP2"]
    for n in names:
        assert isinstance(preset(n), Curriculum)
    with pytest.raises(ConfigError, match="unknown preset 'XX1'.*UU1"):
        preset("XX1")


def test_nc_is_the_whole_map_for_1000_episodes():
    c = preset("NC")
    assert isinstance(c, NoCurriculum)
    assert _run_lengths(c) == [((0.0, 1.0), 1000)]


def test_quantile_ade_presets_split_the_map_by_area():
    c = preset("PP1Q")
    assert isinstance(c, AdaptiveCurriculum) and c.mode == "quantile" and c.p_success == 0.8
    assert c.band() == (0.0, 0.5) and preset("PP1").mode == "value"
    assert preset("PP2Q").p_success == 0.9


@pytest.mark.parametrize("name, p", [("PP1", 0.8), ("PP2", 0.9)])
def test_pp_presets_are_ade(name, p):
    c = preset(name)
    assert isinstance(c, AdaptiveCurriculum)
    assert (c.p_success, c.n_unit, c.n_c, c.regions, c.layer) == (p, 500, 30, 2, "total")
    # always successful: two stages of 500, done at 1000
    assert _run_lengths(c) == [((0.0, 0.5), 500), ((0.5, 1.0), 500)]


# ------------------------------------------------------------------------------------------ ADE


def _ade_reference(outcomes, p, n_unit, n_c, regions):
    """Algorithm 2 with its slips fixed (docs/design.md), written as plainly as possible: the stage
    of each episode, and where training ends."""
    s_n = [0] * n_c  # the paper's success array, zero-initialised
    i_ep = 0
    stages = []
    for k, success in enumerate(outcomes):
        if i_ep // n_unit >= regions:
            return stages, k
        stages.append(i_ep // n_unit)
        s_n[k % n_c] = int(success)
        i_ep += 1
        if i_ep % n_unit == 0 and sum(s_n) / n_c < p:
            i_ep -= n_unit
    return stages, None if i_ep // n_unit < regions else len(outcomes)


def test_ade_advances_at_the_boundary_when_the_window_reaches_p():
    c = AdaptiveCurriculum(p_success=0.8, n_unit=10, n_c=5, regions=2)
    script = [0] * 5 + [1, 1, 1, 1, 0]  # window 4/5 = 0.8: exactly P, which passes
    for k, s in enumerate(script):
        assert c.stage == 0 and c.band() == (0.0, 0.5), k
        c.update(bool(s))
    assert (c.stage, c.episode, c.repeats, c.done) == (1, 10, 0, False)
    assert c.band() == (0.5, 1.0)


def test_ade_repeats_the_stage_when_the_window_is_below_p():
    c = AdaptiveCurriculum(p_success=0.8, n_unit=10, n_c=5, regions=2)
    for s in [1] * 6 + [0, 0, 1, 1]:  # 3/5 in the window although 8/10 of the unit succeeded
        c.update(bool(s))
    assert (c.stage, c.episode, c.repeats) == (0, 10, 1)
    assert c.exploration() == 1.0  # the repeated unit restarts the ε decay
    for s in [1] * 10:
        c.update(bool(s))
    assert (c.stage, c.episode, c.repeats) == (1, 20, 1)
    for s in [1] * 9:
        c.update(bool(s))
        assert not c.done
    c.update(True)
    assert c.done and c.episode == 30


def test_ade_does_not_advance_mid_stage_and_counts_missing_outcomes_as_failures():
    c = AdaptiveCurriculum(p_success=0.8, n_unit=3, n_c=5, regions=2)
    for _ in range(3):
        c.update(True)  # 3 of 5 slots: 0.6 < 0.8
    assert (c.stage, c.repeats) == (0, 1)
    for _ in range(2):
        c.update(True)
        assert c.stage == 0  # the window is full of successes, but no boundary yet
    c.update(True)
    assert c.stage == 1


def test_ade_matches_the_reference_on_random_outcome_sequences():
    rng = np.random.default_rng(7)
    for trial in range(200):
        p = float(rng.choice([0.5, 0.8, 0.9]))
        n_unit, n_c, regions = (
            int(rng.integers(2, 12)),
            int(rng.integers(1, 8)),
            int(rng.integers(1, 4)),
        )
        rate = rng.uniform(0.3, 1.0)
        outcomes = (rng.random(300) < rate).tolist()
        ref_stages, ref_end = _ade_reference(outcomes, p, n_unit, n_c, regions)
        c = AdaptiveCurriculum(p_success=p, n_unit=n_unit, n_c=n_c, regions=regions)
        stages, end = [], None
        for k, s in enumerate(outcomes):
            if c.done:
                end = k
                break
            stages.append(c.stage)
            assert c.band() == (c.stage / regions, (c.stage + 1) / regions)
            c.update(s)
        else:
            end = len(outcomes) if c.done else None
        assert stages == ref_stages, trial
        assert end == ref_end, trial


def test_ade_epsilon_decays_linearly_within_each_unit():
    c = AdaptiveCurriculum(p_success=0.5, n_unit=4, n_c=1, regions=2)
    eps = []
    for _ in range(8):
        eps.append(round(c.exploration(), 6))
        c.update(True)
    assert eps == [1.0, 0.7, 0.4, 0.1] * 2


def test_ade_max_episodes_caps_training():
    c = AdaptiveCurriculum(p_success=0.9, n_unit=5, n_c=5, regions=2, max_episodes=12)
    for _ in range(12):
        assert not c.done
        c.update(False)
    assert c.done and c.stage == 0 and c.repeats == 2


# ------------------------------------------------------------------------------ manual and NC


def test_manual_epsilon_restarts_per_stage_or_per_period():
    c = ManualCurriculum([2, 4], "uniform")
    eps = []
    while not c.done:
        eps.append(round(c.exploration(), 6))
        c.update(True)
    assert eps == [1.0, 0.1, 1.0, 0.7, 0.4, 0.1]
    nc = preset("NC")
    seq = []
    for _ in range(1000):
        seq.append(nc.exploration())
        nc.update(False)
    assert seq[0] == seq[500] == 1.0 and seq[499] == pytest.approx(0.1)


def test_bad_settings_are_config_errors():
    with pytest.raises(ConfigError, match="partition"):
        ManualCurriculum([10], "linear")
    with pytest.raises(ConfigError, match="lengths"):
        ManualCurriculum([])
    with pytest.raises(ConfigError, match="p_success"):
        AdaptiveCurriculum(p_success=1.5)
    with pytest.raises(ConfigError, match="layer"):
        AdaptiveCurriculum(layer="odlm")


# -------------------------------------------------------------------------------- good starts


def test_good_starts_follows_the_frontier_and_skips_mastered_and_hopeless_bins():
    gs = GoodStartsCurriculum(bins=5, window=4, min_trials=4, explore=0.0, seed=1)
    skill = 1  # bins below this always succeed, bin == skill half the time, above never
    flip = 0
    bands = []
    for _ in range(400):
        if gs.done:
            break
        band = gs.band()
        b = round(band[0] * 5)
        bands.append(b)
        r = gs.rates()
        # explore = 0: only the frontier and good bins are ever chosen
        assert b == gs.stage or (0.1 < r[b] < 0.9), (b, r, gs.stage)
        if b < skill:
            ok = True
        elif b == skill:
            flip ^= 1
            ok = bool(flip)
        else:
            ok = False
        gs.update(ok, band)
        if gs.episode % 40 == 0:
            skill += 1  # the agent gets better
    assert gs.done, gs.rates()
    assert bands[:4] == [0, 0, 0, 0]  # starts at the easiest bin
    assert max(bands[:40]) <= 2  # far bins are not tried before the agent gets there


def test_good_starts_explores_uniformly_with_its_share():
    gs = GoodStartsCurriculum(bins=4, explore=1.0, seed=3)
    counts = np.bincount([round(gs.band()[0] * 4) for _ in range(4000)], minlength=4)
    assert counts.min() > 900


def test_good_starts_update_needs_its_own_bins():
    gs = GoodStartsCurriculum(bins=4, seed=0)
    with pytest.raises(ConfigError, match="band"):
        gs.update(True)  # nothing handed out yet
    with pytest.raises(ConfigError, match="not one of the 4 bins"):
        gs.update(True, (0.1, 0.3))


# ------------------------------------------------------------------------------ exact resume


def _trace(c, outcomes):
    out = []
    for s in outcomes:
        out.append((c.band(), c.stage, c.episode, round(c.exploration(), 12), c.done))
        c.update(bool(s))
    return out


@pytest.mark.parametrize(
    "factory",
    [
        lambda: AdaptiveCurriculum(p_success=0.7, n_unit=6, n_c=4, regions=3),
        lambda: preset("CVD2"),
        lambda: preset("NC", episodes=50),
        lambda: GoodStartsCurriculum(bins=6, window=5, min_trials=3, seed=11),
    ],
    ids=["ade", "manual", "nc", "goodstarts"],
)
def test_state_round_trips_exactly_mid_run(factory):
    rng = np.random.default_rng(5)
    outcomes = (rng.random(80) < 0.7).tolist()
    a = factory()
    _trace(a, outcomes[:37])
    state = json.loads(json.dumps(a.state_dict()))  # a checkpoint goes through JSON
    b = factory()
    b.load_state_dict(state)
    assert _trace(a, outcomes[37:]) == _trace(b, outcomes[37:])


def test_loading_state_of_other_settings_fails():
    a = AdaptiveCurriculum(p_success=0.8)
    with pytest.raises(CheckpointError, match="p_success"):
        AdaptiveCurriculum(p_success=0.9).load_state_dict(a.state_dict())
    with pytest.raises(CheckpointError, match="AdaptiveCurriculum"):
        preset("UU1").load_state_dict(a.state_dict())


@pytest.mark.parametrize("name", preset_names())
def test_every_preset_names_the_process_that_made_it(name):
    # the Gymnasium wrapper reads owner_pid to warn of a copy whose updates are lost
    c = preset(name)
    assert c.owner_pid == os.getpid()
    assert pickle.loads(pickle.dumps(c)).owner_pid == os.getpid()  # a copy keeps its maker


# ------------------------------------------------------------------------------- import rule


def test_core_imports_no_rl_libraries():
    code = (
        "import sys, dlmkit.curriculum, dlmkit.sampler; "
        "print(sorted(m for m in ('torch', 'gymnasium', 'pymunk', 'ray') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_linear_epsilon_endpoints():
    from dlmkit.curriculum import linear_epsilon

    assert linear_epsilon(0, 500, 1.0, 0.1) == 1.0
    assert math.isclose(linear_epsilon(499, 500, 1.0, 0.1), 0.1)
    assert linear_epsilon(10_000, 500, 1.0, 0.1) == pytest.approx(0.1)
