"""``dlmkit table4``: train, test and tabulate curriculum presets over seeds (the paper's
Table 4), one run after another, resuming whatever was left unfinished."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from . import HelpFormatter

__all__ = ["add_parser", "run", "collect"]

HELP = "run the paper's Table 4 presets over seeds and tabulate their test success"


def add_parser(sub) -> argparse.ArgumentParser:
    from ..rl.settings import SETTINGS, add_config_arguments

    p = sub.add_parser(
        "table4",
        help=HELP,
        description="Train, test and tabulate curriculum presets over "
        "seeds (the paper's Table 4). Runs go into OUT/SETTING-PRESET-sSEED, --jobs of them at "
        "once, each claimed before it starts (two sweeps over one OUT never train a run twice); "
        "finished runs are kept, unfinished ones resumed, so the command can be re-run after "
        "an interruption. Writes OUT/table.md, table.csv and table.json.",
        formatter_class=HelpFormatter,
        epilog="Example: dlmkit table4 --presets NC PP1 --seeds 0 1 2 --setting tuned "
        "--out runs/table4",
    )
    p.add_argument("--out", default="runs/table4", help="directory of the runs and the table")
    p.add_argument(
        "--presets",
        nargs="+",
        default=["NC", "PP1"],
        metavar="NAME",
        help="curriculum presets (ALL: NC, the 24 manual ones, PP1, PP2)",
    )
    p.add_argument(
        "--seeds", nargs="+", type=int, default=[0, 1, 2], metavar="S", help="seeds of every preset"
    )
    p.add_argument("--setting", default="tuned", choices=tuple(SETTINGS))
    p.add_argument(
        "--test-episodes", type=int, default=200, help="test episodes per run (paper: 200)"
    )
    p.add_argument(
        "--test-seed",
        type=int,
        default=12345,
        help="seed of the test starts (the same for every run)",
    )
    p.add_argument(
        "--best",
        action="store_true",
        help="also test each run's best_policy.pt (runs trained with --eval-every) "
        "and tabulate it as PRESET/best",
    )
    p.add_argument(
        "--test-epsilon",
        type=float,
        default=0.0,
        metavar="EPS",
        help="also test the final policy with this share of random actions and "
        "tabulate it as PRESET/epsEPS (the greedy policy can loop where a "
        "little noise escapes)",
    )
    p.add_argument(
        "--collect", action="store_true", help="only tabulate what is already trained and tested"
    )
    p.add_argument(
        "--jobs",
        type=int,
        default=None,
        metavar="N",
        help="runs trained at once, one core each (default: the cores of this machine)",
    )
    add_config_arguments(p, skip=("setting", "curriculum", "seed"), grid=True)
    return p


def run(args: argparse.Namespace) -> int:
    from ..curriculum import preset_names
    from ..rl.settings import config_changes

    names = [n.upper() for n in args.presets]
    if names == ["ALL"]:
        names = [n for n in preset_names() if n not in ("PP1Q", "PP2Q", "GS")]  # the paper's
    known = set(preset_names())
    bad = [n for n in names if n not in known and not n.lower().startswith("band:")]
    if bad:
        raise ConfigError(
            f"--presets: unknown {', '.join(bad)}; choose from {', '.join(preset_names())} or ALL"
        )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.jobs is None:
        from ..experiments.sweep import default_jobs

        args.jobs = default_jobs()
    outcome: dict[str, list[str]] = {"failed": []}
    if not args.collect:
        import signal

        from ..experiments.sweep import RunSpec, run_sweep
        from ..rl.settings import setting

        signal.signal(signal.SIGTERM, _raise_interrupt)
        specs = []
        for variant, changes in _variants(config_changes(args)):
            for name in names:
                for seed in args.seeds:
                    d = out / _folder(args.setting, name, seed, variant)
                    wanted = setting(args.setting, curriculum=name, seed=seed, **changes)
                    _check_same_run(d, wanted)
                    if args.best and not wanted.eval_every:
                        raise ConfigError(
                            "--best: the runs keep no best policy without --eval-every N; add it "
                            "or drop --best"
                        )
                    tests = tuple(_tests(args))
                    redo = tuple(f for _, _, f in tests if (d / f).exists() and _stale(d / f, args))
                    specs.append(
                        RunSpec(
                            str(d),
                            wanted.to_dict(),
                            tests,
                            test_episodes=args.test_episodes,
                            test_seed=args.test_seed,
                            redo=redo,
                        )
                    )
        outcome = run_sweep(specs, args.jobs)
        for line in outcome["failed"]:
            print(f"table4: failed: {line}", file=sys.stderr)
        for folder in outcome["skipped"]:
            print(f"table4: {folder} is held by another sweep; not tabulated", file=sys.stderr)
    rows = []
    for variant, _ in _variants(config_changes(args)):
        for _, _, file in _tests(args):
            rows += collect(out, names, args.seeds, args.setting, file=file, variant=variant)
    _write(out, rows)
    print((out / "table.md").read_text())
    return 1 if not args.collect and outcome["failed"] else 0


def _tests(args: argparse.Namespace) -> list[tuple[str, float, str]]:
    """(policy, test epsilon, result file) of every test asked for."""
    tests = [("final", 0.0, "eval.json")]
    if args.best:
        tests.append(("best", 0.0, "best-eval.json"))
    if args.test_epsilon > 0:
        tests.append(("final", args.test_epsilon, f"eps{args.test_epsilon:g}-eval.json"))
    return tests


def _stale(f: Path, args: argparse.Namespace) -> bool:
    """The saved test used another number of episodes or test seed."""
    saved = json.loads(f.read_text())
    return saved.get("total") != args.test_episodes or saved.get("test_seed") != args.test_seed


def _variants(changes: dict[str, Any]) -> list[tuple[dict[str, Any], dict[str, Any]]]:
    """(what varies, all the changes) for each combination of the fields given several values
    (``--reward euclidean geodesic``); one combination, with nothing varying, when none is."""
    import itertools

    fixed = {k: v for k, v in changes.items() if not (isinstance(v, list) and len(v) > 1)}
    fixed = {k: (v[0] if isinstance(v, list) and _scalar(k) else v) for k, v in fixed.items()}
    grid = {k: v for k, v in changes.items() if k not in fixed}
    out = []
    for combo in itertools.product(*grid.values()):
        variant = dict(zip(grid, combo, strict=True))
        out.append((variant, {**fixed, **variant}))
    return out


def _scalar(name: str) -> bool:
    """Whether a config field holds one value (its grid flag takes a list of them)."""
    import dataclasses
    import typing

    from ..rl.config import DQNConfig, field_type

    f = {f.name: f for f in dataclasses.fields(DQNConfig)}[name]
    return typing.get_origin(field_type(f)[0]) is not tuple


def _folder(setting: str, name: str, seed: int, variant: dict[str, Any]) -> str:
    """``SETTING-PRESET-sSEED``, then ``-field-value`` for each field the sweep varies."""
    extra = "".join(f"-{k.replace('_', '-')}-{v}" for k, v in variant.items())
    return f"{setting}-{name}-s{seed}{extra}"


def collect(
    out: Path,
    names: list[str],
    seeds: list[int],
    setting: str,
    file: str = "eval.json",
    variant: dict[str, Any] | None = None,
) -> list[dict[str, Any]]:
    """Per preset: every seed's test result and their aggregate (mean of the per-seed rates
    with a t interval over seeds, and the pooled successes with a Wilson interval)."""
    from ..rl.evaluation import wilson_interval

    rows = []
    for name in names:
        runs = []
        for seed in seeds:
            f = out / _folder(setting, name, seed, variant or {}) / file
            if f.exists():
                runs.append(_read_result(f))
        if not runs:
            continue
        rates = [r["success_rate"] for r in runs]
        s, n = sum(r["successes"] for r in runs), sum(r["total"] for r in runs)
        mean = sum(rates) / len(rates)
        half = _t95(len(rates)) * _sd(rates) / math.sqrt(len(rates)) if len(rates) > 1 else math.nan
        lo, hi = wilson_interval(s, n)
        rows.append(
            {
                "preset": (name if file == "eval.json" else f"{name}/{file[:-10]}")
                + "".join(f" {k}={v}" for k, v in (variant or {}).items()),
                "setting": setting,
                "seeds": [r["seed"] for r in runs],
                "per_seed": [f"{r['successes']}/{r['total']}" for r in runs],
                "mean_rate": mean,
                # a rate stays in [0, 1]; one seed gives no interval over seeds
                "seed_ci": (
                    [max(0.0, mean - half), min(1.0, mean + half)]
                    if len(rates) > 1
                    else [None, None]
                ),
                "pooled": f"{s}/{n}",
                "pooled_rate": s / n,
                "pooled_ci": [lo, hi],
                "robot_travel": sum(r["robot_travel"] for r in runs) / len(runs),
                "object_travel": sum(r["object_travel"] for r in runs) / len(runs),
                "train_episodes": [r.get("train_episodes") for r in runs],
                "wall_time_min": [round((r.get("train_wall_time") or 0) / 60, 1) for r in runs],
            }
        )
    return rows


#: Fields that do not change what a run learns: a finished run is reused whatever they are.
_FREE_FIELDS = ("progress", "tensorboard", "threads", "checkpoint_every")


def _check_same_run(d: Path, wanted: Any) -> None:
    """Refuse a run folder whose saved config differs from the one this command would train."""
    from ..rl.config import DQNConfig

    if not (d / "config.json").exists():
        return
    saved = DQNConfig.load(d / "config.json").to_dict()
    want = wanted.to_dict()
    diff = [k for k in want if k not in _FREE_FIELDS and saved.get(k) != want[k]]
    if diff:
        shown = ", ".join(f"{k} {saved.get(k)!r} (asked {want[k]!r})" for k in diff[:4])
        raise ConfigError(
            f"{d}: holds a run with other settings: {shown}; use another --out for these settings"
        )


#: Keys of a test result that the table reads.
_RESULT_KEYS = ("success_rate", "successes", "total", "seed", "robot_travel", "object_travel")
_MAX_RESULT_BYTES = 64 * 2**20


def _read_result(f: Path) -> dict[str, Any]:
    """A test result (``eval.json``) as the table needs it; one clear error for a file that is
    too large, not JSON, or not a dlmkit test result."""
    from ..errors import CheckpointError

    if f.stat().st_size > _MAX_RESULT_BYTES:
        raise CheckpointError(f"{f}: {f.stat().st_size / 2**20:.0f} MB is not a test result")
    try:
        res = json.loads(f.read_text())
    except (UnicodeDecodeError, ValueError) as e:
        raise CheckpointError(f"{f}: not a JSON test result ({str(e)[:80]})") from None
    numbers = isinstance(res, dict) and all(
        isinstance(res.get(k), (int, float)) and not isinstance(res.get(k), bool)
        for k in _RESULT_KEYS
    )
    if not numbers:
        raise CheckpointError(
            f"{f}: not a dlmkit test result (needs numbers {', '.join(_RESULT_KEYS)}); "
            "rerun 'dlmkit eval' on the run or remove the file"
        )
    return res


def _sd(x: list[float]) -> float:
    m = sum(x) / len(x)
    return math.sqrt(sum((v - m) ** 2 for v in x) / (len(x) - 1))


def _t95(n: int) -> float:
    """Two-sided 95 % Student t quantile for n - 1 degrees of freedom (n <= 11 tabulated)."""
    table = {
        2: 12.706,
        3: 4.303,
        4: 3.182,
        5: 2.776,
        6: 2.571,
        7: 2.447,
        8: 2.365,
        9: 2.306,
        10: 2.262,
        11: 2.228,
    }
    return table.get(n, 1.96)


def _write(out: Path, rows: list[dict[str, Any]]) -> None:
    import csv

    from ..io import atomic_path

    lines = [
        "| preset | setting | per seed | mean rate (95 % CI over seeds) | pooled (Wilson "
        "95 %) | robot / object travel (m) | episodes | wall time (min) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lo, hi = r["seed_ci"]
        ci = f"[{lo:.2f}, {hi:.2f}]" if lo is not None else "(one seed: n/a)"
        plo, phi = r["pooled_ci"]
        lines.append(
            f"| {r['preset']} | {r['setting']} | {', '.join(r['per_seed'])} | "
            f"{r['mean_rate']:.3f} {ci} | {r['pooled']} = {r['pooled_rate']:.3f} "
            f"[{plo:.3f}, {phi:.3f}] | {r['robot_travel']:.1f} / {r['object_travel']:.1f} | "
            f"{', '.join(str(e) for e in r['train_episodes'])} | "
            f"{', '.join(str(w) for w in r['wall_time_min'])} |"
        )
    with atomic_path(out / "table.md") as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    with atomic_path(out / "table.json") as tmp:
        tmp.write_text(json.dumps(rows, indent=2) + "\n")
    with atomic_path(out / "table.csv") as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            [
                "preset",
                "setting",
                "seeds",
                "mean_rate",
                "seed_ci_low",
                "seed_ci_high",
                "pooled_successes",
                "pooled_rate",
                "pooled_ci_low",
                "pooled_ci_high",
                "robot_travel",
                "object_travel",
            ]
        )
        for r in rows:
            w.writerow(
                [
                    r["preset"],
                    r["setting"],
                    " ".join(map(str, r["seeds"])),
                    f"{r['mean_rate']:.4f}",
                    *("" if v is None else f"{v:.4f}" for v in r["seed_ci"]),
                    r["pooled"],
                    f"{r['pooled_rate']:.4f}",
                    f"{r['pooled_ci'][0]:.4f}",
                    f"{r['pooled_ci'][1]:.4f}",
                    f"{r['robot_travel']:.3f}",
                    f"{r['object_travel']:.3f}",
                ]
            )


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt
