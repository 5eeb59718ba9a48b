"""Sweep wall time: the same 8 equal runs with ``--jobs 1``, ``--jobs 2`` and the Ray backend,
measured side by side in one run (each into a fresh folder, so nothing is kept).

    python benchmarks/sweep.py                 # 8 runs of 150 episodes on the tiny room map
    python benchmarks/sweep.py --episodes 40   # shorter: start-up then weighs on the ratios

(about 10 minutes on 2 cores at the default; at 40 episodes a run is mostly start-up, which
two jobs cannot halve).

Targets on a 2-core machine: ``--jobs 2`` within 0.6x the time of ``--jobs 1``, and Ray within
10 % of ``--jobs 2``. Ray needs the extra (``pip install "dlmkit[ray]"``); without it that
line says so.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def sweep(out: Path, episodes: int, extra: list[str]) -> float:
    args = ["table4", "--out", str(out), "--map", "room", "--presets", "NC", "band:0:0.5"]
    args += ["--seeds", "0", "1", "2", "3", "--episodes", str(episodes), "--test-episodes", "5"]
    args += ["--max-steps", "40", "--no-progress", *extra]
    t = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "dlmkit", *args], capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(r.stderr.strip().splitlines()[-1] if r.stderr else "failed")
    return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=150, help="episodes per run")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        one = sweep(Path(tmp) / "one", args.episodes, ["--jobs", "1"])
        print(f"--jobs 1:      {one:6.1f} s for 8 runs", flush=True)
        two = sweep(Path(tmp) / "two", args.episodes, ["--jobs", "2"])
        verdict = "met" if two <= 0.6 * one else "MISSED"
        print(
            f"--jobs 2:      {two:6.1f} s = {two / one:.2f}x --jobs 1 (target <= 0.6x: {verdict})"
        )
        try:
            import ray  # noqa: F401
        except ImportError:
            print('--backend ray: not measured (pip install "dlmkit[ray]")')
            return
        ray_s = sweep(Path(tmp) / "ray", args.episodes, ["--backend", "ray", "--jobs", "2"])
        verdict = "met" if ray_s <= 1.1 * two else "MISSED"
        print(
            f"--backend ray: {ray_s:6.1f} s = {ray_s / two:.2f}x --jobs 2 "
            f"(target <= 1.1x: {verdict}; includes starting Ray)"
        )


if __name__ == "__main__":
    main()
