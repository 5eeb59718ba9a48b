"""Copy the records of a sweep's finished runs from one ``dlmkit table4 --out`` folder to
another: each run's config, log and test results (not its policy or checkpoints), and the
sweep's sittings. A run counts as finished once its test (``eval.json``) is written; a
folder that already holds a finished run is left as it is, so copying never undoes work.

    python results/records.py runs/table4-sparse results/table4-sparse/runs   # ship them
    python results/records.py results/table4-sparse/runs runs/table4-sparse   # start from them

A sweep over a folder that holds records trains only the runs not in it: ``dlmkit table4``
keeps every run whose tests are written.
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from dlmkit.io import atomic_path

RECORD = ("config.json", "log.csv")  # beside every test result, *eval*.json
SITTINGS = "sittings.jsonl"


def copy_records(src: Path, dst: Path) -> list[str]:
    """Copy each finished run of ``src`` that ``dst`` does not hold finished, and the sittings
    of ``src`` that ``dst`` lacks; the names of the runs copied."""
    copied = []
    for run in sorted(p.parent for p in src.glob("*/eval.json")):
        to = dst / run.name
        if (to / "eval.json").exists() or (run / "CLAIM").exists() or (to / "CLAIM").exists():
            continue  # finished there already, or still being written on either side
        to.mkdir(parents=True, exist_ok=True)
        tests = sorted(run.glob("*eval*.json"), key=lambda f: f.name == "eval.json")
        for f in [run / name for name in RECORD if (run / name).exists()] + tests:
            with atomic_path(to / f.name) as tmp:  # eval.json last: a record is whole or absent
                shutil.copy2(f, tmp)
        copied.append(run.name)
    if (src / SITTINGS).exists():
        have = (dst / SITTINGS).read_text().splitlines() if (dst / SITTINGS).exists() else []
        new = [s for s in (src / SITTINGS).read_text().splitlines() if s not in have]
        if new:
            dst.mkdir(parents=True, exist_ok=True)
            with atomic_path(dst / SITTINGS) as tmp:
                tmp.write_text("".join(f"{s}\n" for s in have + new))
    return copied


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("src", type=Path, help="the folder the finished runs are in")
    ap.add_argument("dst", type=Path, help="the folder to copy their records to")
    args = ap.parse_args()
    copied = copy_records(args.src, args.dst)
    print(f"{len(copied)} run records copied to {args.dst}")


if __name__ == "__main__":
    main()
