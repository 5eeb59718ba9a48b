"""Benchmark of the exact and OMPL distance fields on the bundled warehouse.

Run ``python benchmarks/planners_exact_ompl.py``. For each resolution (5 cm, 1 cm) and each
footprint (the robot's disc, r = 0.15 m, and the 1.2 x 0.8 m pallet at 16 yaws) it prints the
time and the peak memory of each planner, and how far the OMPL field lies from the exact one.
"""

from __future__ import annotations

import os
import resource
import threading
import time
import tracemalloc
from pathlib import Path

import numpy as np

from dlmkit.cspace import build_cspace
from dlmkit.grid import Grid
from dlmkit.maps import load_map
from dlmkit.planners import exact, ompl

WAREHOUSE = Path(__file__).resolve().parents[1] / "examples" / "maps" / "warehouse.yaml"


def _rss() -> int:
    """Resident set size in bytes (Linux), 0 where /proc is missing."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except OSError:
        return 0


def _measure(fn, *args, **kwargs):
    """(result, seconds, MiB of resident memory added, MiB tracemalloc peak) of a call.

    The call runs twice: once untraced, for the time and for the resident set size sampled
    every 5 ms by a thread (it sees numpy, OpenCV and OMPL alike, but memory freed by earlier
    calls is reused, so it can read low), and once under tracemalloc, whose peak counts
    numpy's and Python's allocations of this call alone (not OpenCV's or OMPL's C++ heap).
    """
    base = _rss()
    peak = [base]
    done = threading.Event()

    def watch() -> None:
        while not done.wait(0.005):
            peak[0] = max(peak[0], _rss())

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    t0 = time.perf_counter()
    out = fn(*args, **kwargs)
    dt = time.perf_counter() - t0
    done.set()
    watcher.join()
    added = (max(peak[0], _rss()) - base) / 2**20
    tracemalloc.start()
    fn(*args, **kwargs)
    traced = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    return out, dt, added, traced


def _accuracy(d: np.ndarray, e: np.ndarray) -> str:
    far = np.isfinite(e) & np.isfinite(d) & (e > 0.5)
    rel = (d[far] - e[far]) / e[far]
    lost = int((np.isfinite(e) & ~np.isfinite(d)).sum())
    return (
        f"rel. error on {far.sum()} cells > 0.5 m from the goal: mean {rel.mean():.2%}, "
        f"median {np.median(rel):.2%}, p99 {np.percentile(rel, 99):.2%}, "
        f"max {rel.max():.2%}, min {rel.min():.2%}; reachable cells without a value: {lost}"
    )


def report(
    resolutions: tuple[float, ...] = (0.05, 0.01),
    milestones: int = 1000,
    k: int = 10,
    seed: int = 0,
) -> None:
    """Print time, peak memory and OMPL-vs-exact accuracy on the warehouse."""
    m = load_map(WAREHOUSE)
    print(
        f"warehouse {m.bounds}, goal {m.goal}; OMPL: PRM* with {milestones} milestones, "
        f"k = {k}, seed {seed}"
    )
    print("memory: tracemalloc peak of the call (numpy + Python) / resident memory it added")
    for res in resolutions:
        grid = Grid.covering(m.bounds, res)
        for name, fp, orientations in (
            ("robot disc r=0.15", m.robot, 1),
            ("pallet 1.2x0.8, 16 yaws", m.object, 16),
        ):
            t0 = time.perf_counter()
            cs = build_cspace(m, grid, fp, orientations)
            t_cs = time.perf_counter() - t0
            e, t_e, rss_e, mem_e = _measure(exact.distance_field, m, cs)
            d, t_o, rss_o, mem_o = _measure(
                ompl.distance_field, m, cs, milestones=milestones, k=k, seed=seed
            )
            print(
                f"\n{res * 100:g} cm, {grid.shape[0]} x {grid.shape[1]} cells "
                f"({int(cs.free.sum())} free), {name}; C-space {t_cs:.2f} s"
            )
            print(f"  exact: {t_e:6.2f} s, memory {mem_e:6.1f} / {rss_e:6.1f} MiB")
            print(f"  ompl : {t_o:6.2f} s, memory {mem_o:6.1f} / {rss_o:6.1f} MiB")
            print(f"  ompl vs exact: {_accuracy(d, e)}")
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"\nprocess peak RSS over the whole run: {rss:.0f} MiB")


if __name__ == "__main__":
    import argparse

    argparse.ArgumentParser(description=__doc__.split("\n\n")[0]).parse_args()
    report()
