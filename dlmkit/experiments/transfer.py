"""The transfer test: policies tested, unchanged, on maps they never trained on.

:func:`play_maps` plays each policy (a run directory, or a no-learning reference) on every map
of a list, the same starts for all of them (the test seed and the map's number fix the
starts), and appends one row per (policy, map) to a CSV file as it goes, so an interrupted
test goes on where it stopped. :func:`summarise` turns those rows into what the transfer table
shows: per policy the mean success over the generated maps, the mean over their worst 10 %,
the mean object-SPL, the success on each named map and on each family; then per arm (policies
that differ by training seed only) the mean over seeds with its 95 % t interval.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from ..metrics import mean_interval

__all__ = ["TestMap", "play_maps", "read_rows", "summarise", "paired", "REFERENCES", "FIELDS"]

#: The no-learning references :func:`play_maps` can play beside the policies.
REFERENCES = ("scripted", "field")
#: Columns of the rows file.
FIELDS = ("policy", "arm", "seed", "map", "family", "successes", "episodes", "spl")


@dataclass(frozen=True)
class TestMap:
    """One test map: a file, the family it belongs to ("" for a named map) and what its file
    lacks (a ROS map's goal)."""

    __test__ = False  # not a pytest class

    path: str
    family: str = ""
    changes: Mapping[str, Any] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return Path(self.path).stem


def _done(rows_path: Path) -> set[tuple[str, str]]:
    if not rows_path.exists():
        return set()
    with open(rows_path, newline="") as fh:
        return {(r["policy"], r["map"]) for r in csv.DictReader(fh)}


def play_maps(
    policies: Mapping[str, str | Path],
    maps: Sequence[TestMap],
    rows_path: str | Path,
    *,
    episodes: int = 10,
    seed: int = 12345,
    references: Iterable[str] = (),
    reference_run: str | Path | None = None,
    log=print,
) -> Path:
    """Test every policy on every map; append the rows to ``rows_path`` (kept ones skipped).

    Parameters
    ----------
    policies : mapping
        Label -> run directory of :func:`dlmkit.rl.trainer.train`. A label ``ARM-sSEED``
        puts the policy in arm ``ARM`` with training seed ``SEED``.
    maps : sequence of TestMap
    rows_path : path
        The CSV file of :data:`FIELDS`.
    episodes : int
        Starts per map (the same for every policy).
    seed : int
        Test seed; map k is tested with seed ``seed + k``.
    references : names in :data:`REFERENCES`
        No-learning pushers to test too, with the env settings of ``reference_run``.
    reference_run : path, optional
        Default: the first policy's run.
    log : callable
        Gets one line per policy and map.
    """
    from ..rl.evaluation import evaluate

    bad = sorted(set(references) - set(REFERENCES))
    if bad:
        raise ConfigError(f"references: unknown {bad}; choose from {', '.join(REFERENCES)}")
    rows_path = Path(rows_path)
    done = _done(rows_path)
    players = [(label, Path(run), None) for label, run in policies.items()]
    ref_run = Path(reference_run or next(iter(policies.values())))
    players += [(name, ref_run, name) for name in references]
    new = not rows_path.exists()
    with open(rows_path, "a", newline="") as fh:
        out = csv.DictWriter(fh, FIELDS)
        if new:
            out.writeheader()
        for k, tm in enumerate(maps):
            for label, run, ref in players:
                if (label, tm.name) in done:
                    continue
                res = evaluate(
                    run,
                    episodes=episodes,
                    seed=seed + k,
                    write=False,
                    map_changes={"map": tm.path, **tm.changes},
                    **_reference_kw(ref),
                )
                arm, s = _arm_seed(label)
                out.writerow(
                    {
                        "policy": label,
                        "arm": arm,
                        "seed": s,
                        "map": tm.name,
                        "family": tm.family,
                        "successes": res["successes"],
                        "episodes": res["total"],
                        "spl": f"{_spl(res):.6g}",
                    }
                )
                fh.flush()
                os.fsync(fh.fileno())
                log(f"{label} on {tm.name}: {res['successes']}/{res['total']}")
    return rows_path


def _reference_kw(ref: str | None) -> dict[str, Any]:
    if ref is None:
        return {}
    return {"scripted_policy": True} if ref == "scripted" else {"field_policy": True}


def _spl(res: Mapping[str, Any]) -> float:
    """The mean object-SPL of an eval result."""
    spl = res["spl"]
    return float(spl[0] if isinstance(spl, (list, tuple)) else spl)


def _arm_seed(label: str) -> tuple[str, str]:
    arm, sep, s = label.rpartition("-s")
    return (arm, s) if sep and s.isdigit() else (label, "")


def read_rows(rows_path: str | Path) -> list[dict[str, Any]]:
    with open(rows_path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    for r in rows:
        r["successes"], r["episodes"] = int(r["successes"]), int(r["episodes"])
        r["spl"] = float(r["spl"])
        r["rate"] = r["successes"] / r["episodes"]
    return rows


def _policy_summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    gen = sorted(r["rate"] for r in rows if r["family"])
    out: dict[str, Any] = {"generated_maps": len(gen)}
    if gen:  # a map's specialist is tested on its map alone
        worst = gen[: max(1, math.ceil(len(gen) / 10))]
        out["generated"] = sum(gen) / len(gen)
        out["worst_10"] = sum(worst) / len(worst)
        out["spl"] = _mean([r["spl"] for r in rows if r["family"]])
    for r in rows:
        if not r["family"]:
            out[r["map"]] = r["rate"]
    for fam in sorted({r["family"] for r in rows if r["family"]}):
        out[f"family:{fam}"] = _mean([r["rate"] for r in rows if r["family"] == fam])
    return out


def _mean(x: Sequence[float]) -> float:
    return sum(x) / len(x) if x else math.nan


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Per policy and per arm: the transfer table's figures.

    Returns
    -------
    dict
        ``policies``: label -> figures (``generated``, ``worst_10``, ``spl``, each named map,
        ``family:NAME``); ``arms``: arm -> figure -> [mean, low, high] over its seeds (the
        interval is None for one seed), and ``seeds``.
    """
    by_policy: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        by_policy.setdefault(r["policy"], []).append(r)
    policies = {p: _policy_summary(rs) for p, rs in by_policy.items()}
    arms: dict[str, dict[str, Any]] = {}
    for p, figures in policies.items():
        arm, s = _arm_seed(p)
        arms.setdefault(arm, {"seeds": [], "figures": {}})
        arms[arm]["seeds"].append(s)
        for k, v in figures.items():
            arms[arm]["figures"].setdefault(k, []).append(v)
    for a in arms.values():
        a["figures"] = {k: _interval(v) for k, v in a["figures"].items()}
    return {"policies": policies, "arms": arms}


def _interval(values: list[float], low: float = 0.0, high: float = 1.0) -> list[float | None]:
    """Mean and 95 % t interval, cut to [low, high] (rates and SPLs lie in [0, 1])."""
    if len(values) < 2:
        return [_mean(values), None, None]
    m, half = mean_interval(values)
    return [m, max(low, m - half), min(high, m + half)]


def paired(rows: list[dict[str, Any]], a: str, b: str, figure: str = "generated"):
    """Arm ``a`` minus arm ``b`` on one figure, paired by training seed: (mean, low, high) of
    the differences over the seeds both arms have (None bounds for one seed).

    Raises
    ------
    ConfigError
        If the arms share no seed.
    """
    pol = summarise(rows)["policies"]
    by = {}
    for label, figures in pol.items():
        if figure in figures:  # a specialist has no held-out figures
            by[_arm_seed(label)] = figures[figure]
    seeds = sorted({s for arm, s in by if arm == a} & {s for arm, s in by if arm == b})
    if not seeds:
        raise ConfigError(f"paired: arms {a!r} and {b!r} share no training seed on {figure}")
    return tuple(_interval([by[(a, s)] - by[(b, s)] for s in seeds], -1.0, 1.0))
