"""The report of a sweep: per preset (and per combination of the fields a sweep varied), every
seed's test result and their aggregate, written as table.md, table.csv and table.json, with the
paper's Table 4 beside its rows, a bar chart of the rows with their intervals (table.png) and
the learning curves grouped by preset (curves.png). Each row records the ``dlmkit train`` and
``dlmkit eval`` arguments that remake any of its runs (``train_args``, ``--seed S --out DIR``
apart) and its test (``eval_args``, the run folder apart)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ..errors import CheckpointError, ConfigError
from ..metrics import mean_interval

__all__ = [
    "collect",
    "write_report",
    "folder_name",
    "mean_interval",
    "bounded_interval",
    "train_args",
    "eval_args",
    "read_result",
    "FREE_FIELDS",
    "curve_panels",
    "PAPER_TABLE4",
]

#: The paper's Table 4: successes of 200 test episodes, mean robot and pallet travel (m).
PAPER_TABLE4: dict[str, tuple[int, float, float]] = {
    "NC": (146, 208.15, 82.62),
    "UU1": (136, 128.27, 44.43),
    "UU2": (104, 328.04, 134.90),
    "UI1": (145, 168.77, 87.33),
    "UI2": (125, 155.62, 63.41),
    "UI3": (106, 177.20, 66.45),
    "UD1": (141, 185.27, 57.67),
    "UD2": (109, 300.51, 32.09),
    "UD3": (125, 226.08, 48.79),
    "CVU1": (105, 159.10, 53.11),
    "CVU2": (123, 318.35, 58.07),
    "CVI1": (129, 229.2, 75.65),
    "CVI2": (107, 157.75, 38.49),
    "CVI3": (131, 194.11, 68.71),
    "CVD1": (127, 169.23, 73.69),
    "CVD2": (115, 168.46, 59.99),
    "CVD3": (92, 174.59, 54.05),
    "CCU1": (100, 222.44, 80.62),
    "CCU2": (92, 317.27, 88.45),
    "CCI1": (112, 141.94, 53.76),
    "CCI2": (138, 178.49, 73.99),
    "CCI3": (47, 527.42, 78.39),
    "CCD1": (109, 189.22, 60.53),
    "CCD2": (125, 174.21, 41.03),
    "CCD3": (125, 178.21, 88.47),
    "PP1": (174, 169.68, 80.83),
    "PP2": (181, 160.35, 89.46),
}


#: Config fields that do not change what a run learns: a finished run is reused, and its row's
#: ``train_args`` are the same, whatever they are.
FREE_FIELDS = ("progress", "tensorboard", "threads", "checkpoint_every")


def folder_name(setting: str, name: str, seed: int, variant: dict[str, Any]) -> str:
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
    main: str = "eval.json",
) -> list[dict[str, Any]]:
    """Per preset: every seed's test result and their aggregate (mean of the per-seed rates
    with a t interval over seeds, and the pooled successes with a Wilson interval), and the
    arguments that remake its runs and their test.

    ``file`` is the result file read; a row of another file than the sweep's ``main`` test
    (``eval.json``, ``eval-on-MAP.json`` for a test on another map) is labelled
    ``PRESET/PREFIX`` by the file's prefix (``best``, ``eps0.3``).

    Raises
    ------
    CheckpointError
        For a test result that is not one.
    ConfigError
        If the runs of one row were trained or tested in different ways.
    """
    from ..rl.evaluation import wilson_interval

    rows = []
    for name in names:
        folders, runs = [], []
        for seed in seeds:
            d = out / folder_name(setting, name, seed, variant or {})
            if (d / file).exists():
                folders.append(d)
                runs.append(read_result(d / file))
        if not runs:
            continue
        rates = [r["success_rate"] for r in runs]
        s, n = sum(r["successes"] for r in runs), sum(r["total"] for r in runs)
        mean, lo_seed, hi_seed = bounded_interval(rates)
        lo, hi = wilson_interval(s, n)
        rows.append(
            {
                "preset": (name if file == main else f"{name}/{file[: -len(main) - 1]}")
                + "".join(f" {k}={v}" for k, v in (variant or {}).items()),
                "setting": setting,
                "seeds": [r["seed"] for r in runs],
                "per_seed": [f"{r['successes']}/{r['total']}" for r in runs],
                "mean_rate": mean,
                "seed_ci": [lo_seed, hi_seed],
                "pooled": f"{s}/{n}",
                "pooled_rate": s / n,
                "pooled_ci": [lo, hi],
                "robot_travel": sum(r["robot_travel"] for r in runs) / len(runs),
                "object_travel": sum(r["object_travel"] for r in runs) / len(runs),
                "train_episodes": [r.get("train_episodes") for r in runs],
                "train_env_steps": [r.get("train_env_steps") for r in runs],
                "wall_time_min": [round((r.get("train_wall_time") or 0) / 60, 1) for r in runs],
                "train_args": _one_way(folders, [_train_args_of(d) for d in folders], "trained"),
                "eval_args": _one_way(folders, [eval_args(r) for r in runs], "tested"),
            }
        )
    return rows


def _train_args_of(run: Path) -> list[str] | None:
    """The ``train_args`` of a run folder (None for one without its config)."""
    from ..rl.config import DQNConfig

    if not (run / "config.json").exists():
        return None
    return train_args(DQNConfig.load(run / "config.json"))


def _one_way(folders: list[Path], args: list[list[str] | None], how: str) -> list[str] | None:
    """The arguments shared by the runs of a row; one clear error if they differ."""
    for d, a in zip(folders[1:], args[1:], strict=True):
        if a != args[0]:
            raise ConfigError(
                f"{d}: {how} with {_shown(a)}, but {folders[0]} with {_shown(args[0])}; one "
                "row's runs must differ by their seed alone: retrain one of them, or move it "
                "to another folder"
            )
    return args[0]


def _shown(args: list[str] | None) -> str:
    return "unknown arguments" if args is None else " ".join(args) or "no arguments"


def train_args(config: Any) -> list[str]:
    """The ``dlmkit train`` arguments that make a run with this config, apart from
    ``--seed`` and ``--out``: its setting, its curriculum, and every field that differs from
    the setting's value (the fields of :data:`FREE_FIELDS` left out).

    Examples
    --------
    >>> from dlmkit.rl.settings import setting
    >>> train_args(setting("tuned", curriculum="PP1", seed=2, gamma=0.9, double_dqn=False))
    ['--setting', 'tuned', '--curriculum', 'PP1', '--gamma', '0.9', '--no-double-dqn']
    """
    from ..rl.settings import setting

    base = setting(config.setting).to_dict()
    args = ["--setting", config.setting, "--curriculum", config.curriculum]
    for k, v in config.to_dict().items():
        if k in ("setting", "curriculum", "seed", *FREE_FIELDS) or v == base.get(k):
            continue
        flag = "--" + k.replace("_", "-")
        if isinstance(v, bool):
            args.append(flag if v else "--no-" + k.replace("_", "-"))
        elif isinstance(v, list):
            args += [flag, *map(_word, v)]
        else:
            args += [flag, _word(v)]
    return args


def _word(v: Any) -> str:
    """A value as the command line reads it back (floats by repr, which round-trips)."""
    return "none" if v is None else repr(v) if isinstance(v, float) else str(v)


def eval_args(result: dict[str, Any]) -> list[str]:
    """The ``dlmkit eval`` arguments that repeat a saved test, apart from the run folder.

    Examples
    --------
    >>> eval_args({"total": 200, "test_seed": 12345, "policy": "best", "epsilon": 0.0})
    ['--episodes', '200', '--seed', '12345', '--best']
    >>> eval_args({"total": 50, "test_map": {"given": ["map"], "map": "maps/a.yaml"}})
    ['--episodes', '50', '--map', 'maps/a.yaml']
    """
    args = ["--episodes", str(result["total"])]
    if result.get("test_seed") is not None:
        args += ["--seed", str(result["test_seed"])]
    if list(result.get("band", [0.0, 1.0])) != [0.0, 1.0]:
        args += ["--band", *map(_word, result["band"])]
    if result.get("policy") == "best":
        args.append("--best")
    if result.get("epsilon"):
        args += ["--epsilon", _word(result["epsilon"])]
    test_map = result.get("test_map") or {}
    for k in test_map.get("given", ()):  # the map options the test was given
        v = test_map.get(k)
        args += ["--" + k.replace("_", "-"), *map(_word, v if isinstance(v, list) else [v])]
    return args


#: Keys of a test result that the table reads.
_RESULT_KEYS = ("success_rate", "successes", "total", "seed", "robot_travel", "object_travel")
_MAX_RESULT_BYTES = 64 * 2**20


def read_result(f: Path) -> dict[str, Any]:
    """A test result (``eval.json``) as the table needs it; one clear error for a file that is
    too large, not JSON, or not a dlmkit test result."""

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


def bounded_interval(
    x: list[float], low: float = 0.0, high: float = 1.0
) -> tuple[float, float | None, float | None]:
    """Mean of the values and the ends of its t 95 % interval (:func:`mean_interval`), cut to
    the range the quantity can take: [0, 1] for a rate, [-1, 1] for a difference of rates.
    One value gives no interval: (mean, None, None).

    Examples
    --------
    >>> [round(v, 3) for v in bounded_interval([1.0, 0.9, 1.0])]
    [0.967, 0.823, 1.0]
    >>> bounded_interval([0.5])
    (0.5, None, None)
    """
    m, half = mean_interval(x)
    if len(x) < 2:
        return m, None, None
    return m, max(low, m - half), min(high, m + half)


def write_report(out: Path, rows: list[dict[str, Any]]) -> None:
    import csv

    from ..io import atomic_path

    lines = [
        "| preset | setting | per seed | mean rate (95 % CI over seeds) | pooled (Wilson "
        "95 %) | robot / object travel (m) | episodes | wall time (min) | paper |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        paper = paper_rate(r["preset"])
        lo, hi = r["seed_ci"]
        ci = f"[{lo:.2f}, {hi:.2f}]" if lo is not None else "(one seed: n/a)"
        plo, phi = r["pooled_ci"]
        lines.append(
            f"| {r['preset']} | {r['setting']} | {', '.join(r['per_seed'])} | "
            f"{r['mean_rate']:.3f} {ci} | {r['pooled']} = {r['pooled_rate']:.3f} "
            f"[{plo:.3f}, {phi:.3f}] | {r['robot_travel']:.1f} / {r['object_travel']:.1f} | "
            f"{', '.join(str(e) for e in r['train_episodes'])} | "
            f"{', '.join(str(w) for w in r['wall_time_min'])} | "
            f"{'' if paper is None else f'{paper:.2f}'} |"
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
                "episodes",
                "env_steps",
                "wall_time_min",
                "paper_rate",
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
                    " ".join(str(e) for e in r["train_episodes"]),
                    " ".join(str(e) for e in r["train_env_steps"]),
                    " ".join(str(w) for w in r["wall_time_min"]),
                    "" if paper_rate(r["preset"]) is None else f"{paper_rate(r['preset']):.3f}",
                ]
            )
    if rows:
        bar_chart(rows, out / "table.png")


def curve_panels(names: list[str]) -> dict[str, list[str]] | None:
    """The rows of a Fig. 6-style figure for these presets: the manual curricula of each region
    partition beside NC and PP1, then every other preset (NC, PP1, PP2, ...) on its own row;
    None (one row of all) when no manual curriculum is among them.

    Examples
    --------
    >>> curve_panels(["NC", "UU1", "CVD2", "PP1", "PP2"])
    {'uniform partition': ['UU1', 'NC', 'PP1'], 'convex partition': ['CVD2', 'NC', 'PP1'], \
'no manual curriculum': ['NC', 'PP1', 'PP2']}
    """
    from ..curriculum.presets import LENGTH_CODES, PARTITION_CODES

    manual = {p + c for p in PARTITION_CODES for c in LENGTH_CODES}
    if not manual & set(names):
        return None
    beside = [n for n in ("NC", "PP1") if n in names]
    panels = {}
    for code, partition in PARTITION_CODES.items():
        members = [n for n in names if n in manual and n[:-2] == code]
        if members:
            panels[f"{partition} partition"] = members + beside
    others = [n for n in names if n not in manual]
    if others:
        panels["no manual curriculum"] = others
    return panels


def paper_rate(label: str) -> float | None:
    """The paper's success rate of a row's preset (final policies only), if Table 4 has it."""
    name = label.split()[0]
    return None if "/" in name or name not in PAPER_TABLE4 else PAPER_TABLE4[name][0] / 200


def bar_chart(rows: list[dict[str, Any]], path: Path) -> Path:
    """One bar per row: the mean over seeds with its t 95 % interval (the pooled Wilson
    interval for one seed), the paper's value marked where Table 4 has the preset."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..io import atomic_path

    labels = [r["preset"] for r in rows]
    means = [r["mean_rate"] for r in rows]
    lo = [r["seed_ci"][0] if r["seed_ci"][0] is not None else r["pooled_ci"][0] for r in rows]
    hi = [r["seed_ci"][1] if r["seed_ci"][1] is not None else r["pooled_ci"][1] for r in rows]
    err = [
        [m - a for m, a in zip(means, lo, strict=True)],
        [b - m for m, b in zip(means, hi, strict=True)],
    ]
    fig, ax = plt.subplots(figsize=(max(4.0, 0.45 * len(rows) + 1.5), 3.6))
    x = range(len(rows))
    ax.bar(x, means, yerr=err, capsize=3, color="#4c78a8", label="dlmkit (mean, 95 % CI)")
    marked = [(i, paper_rate(lab)) for i, lab in enumerate(labels) if paper_rate(lab) is not None]
    if marked:
        ax.scatter(
            *zip(*marked, strict=True),
            marker="_",
            s=300,
            color="#e45756",
            zorder=3,
            label="paper (Table 4)",
        )
    ax.set_xticks(list(x), labels, rotation=60, ha="right", fontsize=8)
    ax.set_ylim(0, 1)
    ax.set_ylabel("test success (200 starts)")
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return path
