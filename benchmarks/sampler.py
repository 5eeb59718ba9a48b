"""Start sampler speed: 10 000 collision-free warehouse poses from ``StartSampler.sample``
beside a plain per-pose loop measured in the same run (draw a cell of the band, a pose inside
it, check the footprint with shapely, repeat), medians of interleaved repeats.

    python benchmarks/sampler.py [--poses 10000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dlmkit.dlm import build_dlm  # noqa: E402
from dlmkit.maps import WAREHOUSE, load_map  # noqa: E402
from dlmkit.sampler import StartSampler  # noqa: E402


def plain_loop(m, dlm, n: int, rng: np.random.Generator) -> np.ndarray:
    """One pose at a time: a random valid cell, a uniform pose in it, a shapely check."""
    from shapely.prepared import prep

    free = prep(m.boundary_polygon.difference(m.obstacle_union()))
    rows, cols = np.nonzero(dlm.valid)
    res, (ox, oy) = dlm.resolution, dlm.origin
    out = []
    while len(out) < n:
        k = rng.integers(rows.size)
        x = ox + (cols[k] + rng.uniform()) * res
        y = oy + (rows[k] + rng.uniform()) * res
        yaw = rng.uniform(-math.pi, math.pi)
        if free.contains(m.object.geometry(x, y, yaw)):
            out.append((x, y, yaw))
    return np.array(out)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--poses", type=int, default=10_000)
    p.add_argument("--repeats", type=int, default=3)
    a = p.parse_args()
    m = load_map(WAREHOUSE)
    dlm = build_dlm(m)
    sampler = StartSampler(dlm, m, seed=0)
    sampler.sample(0.0, 1.0, n=10)  # FCL set-up is not part of the rate
    ours, plain = [], []
    for r in range(a.repeats):
        t = time.perf_counter()
        poses = sampler.sample(0.0, 1.0, n=a.poses)
        ours.append(time.perf_counter() - t)
        assert poses.shape == (a.poses, 3)
        t = time.perf_counter()
        plain_loop(m, dlm, a.poses, np.random.default_rng(r))
        plain.append(time.perf_counter() - t)
    o, q = statistics.median(ours), statistics.median(plain)
    print(f"{a.poses} warehouse poses, band [0, 1], medians of {a.repeats}:")
    print(f"  StartSampler.sample (FCL)      {o:.3f} s")
    print(f"  plain per-pose loop (shapely)  {q:.3f} s")
    print(f"  ratio                          {q / o:.1f}x")


if __name__ == "__main__":
    main()
