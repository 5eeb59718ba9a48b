"""Every curriculum's draws, ε, stage and saved state stay what they were: a fixed seeded run of
band() / update() is compared, step by step, with the one recorded in
tests/data/curriculum_states.json, so that a checkpoint written by an earlier dlmkit still loads
and resumes exactly. The fixture was written once by :func:`drive` and is never rewritten by a
test; a change that alters it changes what old checkpoints resume to."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from dlmkit.curriculum import (
    FamilyLearnability,
    GoodStartsCurriculum,
    LearnabilityCurriculum,
    ManualCurriculum,
    MapLearnability,
    ReverseCurriculum,
    preset,
)

FIXTURE = Path(__file__).parent / "data" / "curriculum_states.json"
STEPS, SAVE_AT = 80, (0, 40, 80)
N_MAPS = 4

#: name -> how to build the curriculum (small bins and windows, so that a short run moves)
CASES: dict[str, Any] = {
    "GS": lambda: GoodStartsCurriculum(bins=4, window=6, min_trials=2, explore=0.3, seed=3),
    "GS-preset": lambda: preset("GS", seed=[3, 1]),
    "REV": lambda: ReverseCurriculum(bins=4, window=5, min_trials=2, replay=0.4, seed=5),
    "REV-preset": lambda: preset("REV", seed=5, min_trials=2),
    "LRN": lambda: LearnabilityCurriculum(bins=3, window=4, seed=7, max_episodes=60),
    "LRN-preset": lambda: preset("LRN", seed=7, epsilon=(0.5, 0.05)),
    "MLRN": lambda: MapLearnability(bins=2, window=3, capacity=5, seed=9),
    "MLRN-preset": lambda: preset("MLRN", seed=9),
    "FLRN": lambda: _grouped(FamilyLearnability(bins=2, window=3, seed=13)),
    "PP1": lambda: preset("PP1", n_unit=10, n_c=4),
    "PP1QA": lambda: preset("PP1QA", n_unit=10, n_c=4),
    "NC": lambda: preset("NC", episodes=50, epsilon_period=20),
    "manual": lambda: ManualCurriculum((10, 20, 30), "concave"),
}


def _grouped(c):
    c.bind_groups(["a", "b", "a", "b"])
    return c


def _success(outcomes: np.random.Generator, band: tuple[float, float]) -> bool:
    # easier near the goal, as a learner finds it
    return bool(outcomes.random() < 0.95 - 0.8 * band[0])


def _state(c) -> str:
    return json.dumps(c.state_dict(), sort_keys=True)


def drive(c, steps: range) -> dict[str, Any]:
    """Run ``steps`` episodes of ``c``: the trace of each step, and the state at SAVE_AT."""
    outcomes = np.random.default_rng([11, steps.start])
    trace, states = [], {}
    for i in steps:
        if i in SAVE_AT:
            states[str(i)] = _state(c)
        m = c.next_map(N_MAPS) if hasattr(c, "next_map") else None
        band = c.band()
        eps = c.exploration()
        s = _success(outcomes, band)
        if i % 5 == 4:  # now and then the band is given back, as a vector env's wrapper does
            c.update(s, band, **({} if m is None else {"map_index": m}))
        else:
            c.update(s)
        trace.append([list(band), m, s, round(eps, 12), c.stage, c.episode, c.done])
    if steps.stop in SAVE_AT:
        states[str(steps.stop)] = _state(c)
    return {"trace": trace, "states": states}


def _recorded() -> dict[str, Any]:
    return json.loads(FIXTURE.read_text())


@pytest.mark.parametrize("name", sorted(CASES))
def test_draws_and_saved_state_are_those_recorded(name):
    got = json.loads(json.dumps(drive(CASES[name](), range(STEPS))))
    want = _recorded()[name]
    for i, (g, w) in enumerate(zip(got["trace"], want["trace"], strict=True)):
        assert g == w, f"{name}: step {i} differs"
    assert got["states"] == want["states"]


@pytest.mark.parametrize("name", sorted(CASES))
def test_a_recorded_state_resumes_to_the_recorded_rest(name):
    want = _recorded()[name]
    c = CASES[name]()
    c.load_state_dict(json.loads(want["states"]["40"]))
    assert _state(c) == want["states"]["40"]
    # the outcomes of the resumed half are not the recorded ones (their stream restarts), so
    # compare the draws while the recorded outcomes are fed back
    for i, step in enumerate(want["trace"][40:], start=40):
        band, m, s = step[0], step[1], step[2]
        got_m = c.next_map(N_MAPS) if hasattr(c, "next_map") else None
        assert [list(c.band()), got_m] == [band, m], f"{name}: step {i} differs"
        if i % 5 == 4:
            c.update(s, tuple(band), **({} if m is None else {"map_index": m}))
        else:
            c.update(s)
    assert _state(c) == want["states"]["80"]
