"""The long profile of the property tests: many more generated inputs than the test run's
fixed-seed profile, with hypothesis's statistics (inputs tried, outcomes) per property.

    python benchmarks/properties.py                # the long profile (300 inputs a property)
    python benchmarks/properties.py --examples 50  # shorter
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--examples", type=int, default=300, help="inputs per property")
    args = ap.parse_args()
    env = {**os.environ, "DLMKIT_PROPERTIES": "long"}
    out = subprocess.run(
        [sys.executable, "-m", "pytest", str(ROOT / "tests" / "test_properties.py"), "-q",
         "-p", "no:cacheprovider", "--hypothesis-show-statistics",
         f"--hypothesis-seed={args.examples}", "-o", "addopts="],
        env={**env, "DLMKIT_PROPERTIES_EXAMPLES": str(args.examples)},
        capture_output=True, text=True, cwd=ROOT,
    )  # fmt: skip
    print(out.stdout[-20000:], out.stderr[-2000:], sep="\n")
    tried = sum(int(n) for n in re.findall(r"(\d+) passing examples", out.stdout))
    failed = sum(int(n) for n in re.findall(r"(\d+) failing examples", out.stdout))
    print(f"== {tried} inputs passed, {failed} failing inputs found; pytest exit {out.returncode}")
    return out.returncode


if __name__ == "__main__":
    sys.exit(main())
