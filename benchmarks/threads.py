"""Training speed of the shipped generalist's settings on one and on two torch threads.

The update (a 9-256-256-256-6 network, batch 256, double DQN) is most of a step's time, so a
second intra-op thread is how one run uses the second core. Each measurement is a fresh
process that trains the settings of ``results/generalist/config.json`` on a few generated maps
(their DLMs built and cached first, not timed) for ``--steps`` env steps; the rate is env
steps per second of training after learning starts, read from the run's log. One and two
threads alternate, ``--repeats`` times, and the medians are compared.

    python benchmarks/threads.py                     # 3000 steps, 3 repeats (about 4 min)
    python benchmarks/threads.py --steps 1500 --repeats 1
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "results" / "generalist" / "config.json"
MAPS = "all:2@7"  # 10 generated maps, seeds apart from the training and held-out ones


def measure(threads: int, steps: int, cache: str) -> dict:
    """Env steps/s and updates/s of one run of ``steps`` env steps on ``threads`` threads."""
    from dlmkit.rl.config import DQNConfig
    from dlmkit.rl.trainer import train

    os.environ["DLMKIT_CACHE"] = cache
    saved = DQNConfig.from_dict(json.loads(CONFIG.read_text()))
    config = saved.replace(maps=(MAPS,), env_steps=steps, threads=threads, progress=False)
    with tempfile.TemporaryDirectory() as tmp:
        train(config, tmp)
        with open(Path(tmp) / "log.csv", newline="") as fh:
            rows = [r for r in csv.DictReader(fh) if int(r["updates"]) > 0]
    first, last = rows[0], rows[-1]
    seconds = float(last["wall_time"]) - float(first["wall_time"])
    return {
        "threads": threads,
        "steps_per_s": (int(last["env_steps"]) - int(first["env_steps"])) / seconds,
        "updates_per_s": (int(last["updates"]) - int(first["updates"])) / seconds,
    }


def _fresh(threads: int, steps: int, cache: str) -> dict:
    out = subprocess.run(
        [sys.executable, __file__, "--one", str(threads), "--steps", str(steps), "--cache", cache],
        check=True,
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=3000, help="env steps per measurement")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--one", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--cache", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one is not None:
        print(json.dumps(measure(args.one, args.steps, args.cache)))
        return
    with tempfile.TemporaryDirectory() as cache:
        print(f"building the DLMs of {MAPS} (not timed) ...", flush=True)
        t = time.perf_counter()
        _fresh(1, 600, cache)
        print(f"  {time.perf_counter() - t:.0f} s", flush=True)
        rates: dict[int, list[dict]] = {1: [], 2: []}
        for k in range(args.repeats):
            for threads in (1, 2):
                r = _fresh(threads, args.steps, cache)
                rates[threads].append(r)
                print(
                    f"repeat {k + 1}, {threads} thread(s): {r['steps_per_s']:.0f} env steps/s, "
                    f"{r['updates_per_s']:.0f} updates/s",
                    flush=True,
                )
    med = {t: statistics.median(r["steps_per_s"] for r in rs) for t, rs in rates.items()}
    print(f"\nmedian env steps/s: 1 thread {med[1]:.0f}, 2 threads {med[2]:.0f}")
    print(f"ratio 2 threads / 1 thread: {med[2] / med[1]:.2f}x")
    for t in (1, 2):
        print(f"120 000 env steps at that rate: {120_000 / med[t] / 60:.1f} min ({t} thread(s))")


if __name__ == "__main__":
    main()
