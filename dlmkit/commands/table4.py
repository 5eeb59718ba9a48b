"""``dlmkit table4``: train, test and tabulate curriculum presets over seeds (the paper's
Table 4), one run after another, resuming whatever was left unfinished."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from . import HelpFormatter
from .map_options import MAP_FIELDS, add_map_arguments, flag_advice, load_run_map, map_changes

__all__ = ["add_parser", "run"]

HELP = "run the paper's Table 4 presets over seeds and tabulate their test success"
DESCRIPTION = (
    "Train, test and tabulate curriculum presets over seeds (the paper's Table 4). Runs go "
    "into OUT/SETTING-PRESET-sSEED, --jobs of them at once, each claimed before it starts (two "
    "sweeps over one OUT never train a run twice); finished runs (their tests written) are "
    "kept, unfinished ones resumed, so the command can be re-run after an interruption. Writes "
    "OUT/table.md, table.csv, table.json (with the dlmkit train and eval arguments of each "
    "row's runs), table.png (the rows with their intervals and the paper's values) and "
    "curves.png (grouped curves; a row per region partition as in the paper's Fig. 6 when "
    "manual curricula are among them), and appends the command, dlmkit commit and package "
    "versions of each sitting to OUT/sittings.jsonl. With --maps every run trains on many "
    "maps and is tested on one: "
    "--map, else the first map of the list (a generated one is written to OUT/NAME.yaml to "
    "be tested on); its result is RUN/eval-on-NAME.json."
)


def add_parser(sub) -> argparse.ArgumentParser:
    from ..rl.settings import SETTINGS, add_config_arguments

    p = sub.add_parser(
        "table4",
        help=HELP,
        description=DESCRIPTION,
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
        help="curriculum presets (ALL: NC, the 24 manual ones, PP1, PP2; ALL GS REV: those "
        "and two more)",
    )
    p.add_argument(
        "--seeds", nargs="+", type=int, default=[0, 1, 2], metavar="S", help="seeds of every preset"
    )
    p.add_argument(
        "--setting",
        default="tuned",
        choices=tuple(SETTINGS),
        help="named DQN settings of every run: tuned (one action per second; learns the "
        "warehouse in minutes) or paper (the paper's values literally); see docs/train.md",
    )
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
        "--collect",
        action="store_true",
        help="only tabulate what is already trained and tested (refused for runs trained or "
        "tested with other settings than these)",
    )
    p.add_argument(
        "--backend",
        choices=("local", "ray"),
        default="local",
        help="local: a process pool on this machine; ray: Ray tasks of one CPU each (extra "
        "'ray'), on --address or on a local cluster started for the sweep",
    )
    p.add_argument("--address", default=None, help="a Ray cluster's address (with --backend ray)")
    p.add_argument(
        "--jobs",
        type=int,
        default=None,
        metavar="N",
        help="runs trained at once, one core each (default: the cores of this machine)",
    )
    _add_map_flags(p)
    add_config_arguments(p, skip=("setting", "curriculum", "seed", *MAP_FIELDS), grid=True)
    return p


def _add_map_flags(p: argparse.ArgumentParser) -> None:
    """The runs' map, or many maps and the one the runs are tested on."""
    p.add_argument(
        "--maps",
        nargs="+",
        metavar="SPEC",
        help="many maps in every run, as dlmkit train --maps: map files, folders, globs or "
        "family specs (rooms,shelves:50@3); the runs are tested on --map, else on the first "
        "map of the list",
    )
    add_map_arguments(
        p,
        positional=False,
        map_help="the runs' map (with --maps: the map they are tested on, by default the first "
        "map of the list): a map YAML (dlmkit or ROS map_server), or a built-in map: warehouse "
        "(the paper's) or room (4 x 3 m, for quick probes); default: the warehouse",
    )


def preset_list(given: list[str]) -> list[str]:
    """The presets named, in order, each once; ``ALL`` stands for the paper's 27 rows where it
    appears (``ALL GS REV``: the 27, then GS and REV).

    Raises
    ------
    ConfigError
        For an unknown name (the message lists the valid ones).
    """
    from ..curriculum import preset_names

    names: list[str] = []
    for n in (n.upper() for n in given):
        for m in preset_names(paper_only=True) if n == "ALL" else [n]:
            if m not in names:
                names.append(m)
    known = set(preset_names())
    bad = [n for n in names if n not in known and not n.lower().startswith("band:")]
    if bad:
        raise ConfigError(
            f"--presets: unknown {', '.join(bad)}; choose from {', '.join(preset_names())} or ALL"
        )
    return names


def run(args: argparse.Namespace) -> int:
    from ..experiments.report import collect, curve_panels, folder_name, write_report
    from ..rl.settings import config_changes, setting

    names = preset_list(args.presets)
    if args.jobs is None:
        from ..experiments.sweep import default_jobs

        args.jobs = default_jobs()
    if args.jobs < 1:
        raise ConfigError(f"--jobs: need at least 1 run at a time, got {args.jobs}")
    out = Path(args.out)
    changes = {**config_changes(args), **map_changes(args)}
    test = _TestMap(args, changes, out)  # with --maps: the map the runs are tested on
    variants = _variants(test.train_changes)
    if not args.collect and not args.maps:  # a bad map gives its one line before anything else
        load_run_map(setting(args.setting, **variants[0][1]))
    specs = _specs(args, names, variants, out, test)  # every run checked before writing
    out.mkdir(parents=True, exist_ok=True)
    test.write()
    from ..experiments.provenance import record

    record(out)
    outcome: dict[str, list[str]] = {"failed": []}
    if not args.collect:
        import signal

        from ..experiments.sweep import run_sweep

        signal.signal(signal.SIGTERM, _raise_interrupt)
        outcome = run_sweep(specs, args.jobs, backend=args.backend, address=args.address)
        for line in outcome["failed"]:
            print(f"table4: failed: {line}", file=sys.stderr)
        for folder in outcome["skipped"]:
            print(f"table4: {folder} is held by another sweep; not tabulated", file=sys.stderr)
    rows = []
    main = _tests(args, test.tag)[0][2]
    for variant, _ in variants:
        for _, _, file in _tests(args, test.tag):
            rows += collect(
                out, names, args.seeds, args.setting, file=file, variant=variant, main=main
            )
    write_report(out, rows)
    runs = [
        out / folder_name(args.setting, name, seed, variant)
        for variant, _ in variants
        for name in names
        for seed in args.seeds
    ]
    runs = [d for d in runs if (d / "log.csv").exists()]
    if runs:  # the learning curves, one per preset (and varied field), the paper's Fig. 6
        from ..rl.plot import plot_runs

        plot_runs(runs, out / "curves.png", group=True, panels=curve_panels(names))
    print((out / "table.md").read_text())
    return 1 if not args.collect and outcome["failed"] else 0


def _specs(
    args: argparse.Namespace, names: list[str], variants: list, out: Path, test: _TestMap
) -> list:
    """The sweep's runs, each checked against what its folder holds: a run trained with other
    settings is refused, and so is (with ``--collect``, which cannot test it again) a test
    made on other starts."""
    from ..experiments.report import folder_name, read_result
    from ..experiments.sweep import RunSpec
    from ..rl.settings import setting

    specs = []
    for variant, changes in variants:
        for name in names:
            for seed in args.seeds:
                d = out / folder_name(args.setting, name, seed, variant)
                wanted = setting(args.setting, curriculum=name, seed=seed, **changes)
                _check_same_run(d, wanted, args.collect)
                if args.best and not wanted.eval_every:
                    raise ConfigError(
                        "--best: the runs keep no best policy without --eval-every N; add it "
                        "or drop --best"
                    )
                tests = tuple(_tests(args, test.tag))
                redo = tuple(f for _, _, f in tests if (d / f).exists() and _stale(d / f, args))
                if redo and args.collect:
                    saved = read_result(d / redo[0])  # one clear error for a foreign file
                    raise ConfigError(
                        f"{d / redo[0]}: tested on {saved.get('total')} starts of test seed "
                        f"{saved.get('test_seed')}, not the {args.test_episodes} of test seed "
                        f"{args.test_seed} asked; give those with --collect, or drop --collect "
                        "to test the run again"
                    )
                specs.append(
                    RunSpec(
                        str(d),
                        wanted.to_dict(),
                        tests,
                        test_episodes=args.test_episodes,
                        test_seed=args.test_seed,
                        redo=redo,
                        test_map=test.changes,
                    )
                )
    return specs


def _tests(args: argparse.Namespace, on: str = "") -> list[tuple[str, float, str]]:
    """(policy, test epsilon, result file) of every test asked for; ``on`` is the tag of the
    test map of a many-maps sweep (:func:`~dlmkit.rl.evaluation.map_tag`)."""
    from ..rl.evaluation import result_name

    whole = (0.0, 1.0)
    tests = [("final", 0.0, result_name(whole, 0.0, "final", on))]
    if args.best:
        tests.append(("best", 0.0, result_name(whole, 0.0, "best", on)))
    if args.test_epsilon > 0:
        eps = args.test_epsilon
        tests.append(("final", eps, result_name(whole, eps, "final", on)))
    return tests


class _TestMap:
    """The map that the runs of a ``--maps`` sweep are tested on: ``--map``, else the first
    map of the list (a generated one is written to ``OUT/NAME.yaml``, the file it is tested
    on). Without ``--maps``, nothing: the runs are tested on their own map.

    Attributes
    ----------
    train_changes : dict
        The runs' config changes: ``maps`` in place of ``map``.
    changes : dict or None
        The test's map options (:func:`~dlmkit.rl.evaluation.evaluate`'s ``map_changes``).
    tag : str
        The test map's part of the result file name ("" without ``--maps``).
    """

    def __init__(self, args: argparse.Namespace, changes: dict[str, Any], out: Path):
        self.train_changes, self.changes, self.tag, self._made = dict(changes), None, "", None
        if not args.maps:
            return
        from ..many_maps import resolve_maps
        from ..maps import map_overrides
        from ..rl.evaluation import map_tag
        from ..rl.settings import setting

        given = self.train_changes.pop("map", None)
        self.train_changes["maps"] = tuple(args.maps)
        bodies = {k: v for k, v in changes.items() if k in MAP_FIELDS and k != "map"}
        with flag_advice():  # every map checked (a bad one named) before anything is written
            refs = resolve_maps(args.maps, map_overrides(**bodies))
            if given is None and refs[0].path is None:
                from ..families import generate_map

                first_run = setting(args.setting, **_variants(self.train_changes)[0][1])
                wall = first_run.env.wall_band
                first = refs[0]
                self._made = generate_map(first.family, first.seed, first.index, wall_band=wall)
                given = str(out / f"{self._made.name}.yaml")
            elif given is None:
                given = refs[0].path
            self.changes = {"map": given, **{k: v for k, v in bodies.items() if v is not None}}
            m = self._made or load_run_map(setting(args.setting, **self.changes))
        self.tag = map_tag(m.name, {k: v for k, v in self.changes.items() if k != "map"})

    def write(self) -> None:
        """Write the generated test map where the runs' tests read it."""
        if self._made is not None and not Path(self.changes["map"]).exists():
            from ..mapfile import write_map

            write_map(self._made, self.changes["map"])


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
    import typing

    from ..rl.config import DQNConfig, field_type

    f = DQNConfig.flat_fields()[name]
    return typing.get_origin(field_type(f)[0]) is not tuple


def _check_same_run(d: Path, wanted: Any, collect: bool = False) -> None:
    """Refuse a run folder whose saved config differs from the one this command would train
    (or, with ``collect``, tabulate)."""
    from ..experiments.report import FREE_FIELDS
    from ..rl.config import DQNConfig

    if not (d / "config.json").exists():
        return
    saved = DQNConfig.load(d / "config.json").to_dict()
    want = wanted.to_dict()
    diff = [k for k in want if k not in FREE_FIELDS and saved.get(k) != want[k]]
    if diff:
        shown = ", ".join(f"{k} {saved.get(k)!r} (asked {want[k]!r})" for k in diff[:4])
        fix = (
            "give --collect the settings the runs were trained with, or another --out"
            if collect
            else "use another --out for these settings"
        )
        raise ConfigError(f"{d}: holds a run with other settings: {shown}; {fix}")


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt
