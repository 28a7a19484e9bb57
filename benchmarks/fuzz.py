"""The long run of the property tests (issue 23): tens of thousands of generated inputs.

Runs ``tests/test_properties.py`` under the Hypothesis profile ``long`` (``PARKPLAN_HYPOTHESIS=long``:
about 22,000 examples: generated scenario files through the Python API and ``parkplan plan``,
TPCAP CSVs through the reader, ``plan`` and ``scenario``, requests through the serve API, plan files
through their reader) and prints, per test, how many cases passed, failed or were invalid, and the total.
The CI suite runs the same tests with the short ``ci`` profile (a few hundred examples).

    python benchmarks/fuzz.py [-- extra pytest arguments]
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    env = dict(os.environ, PARKPLAN_HYPOTHESIS="long")
    extra = sys.argv[1:]
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "pytest", str(ROOT / "tests" / "test_properties.py"), "-q",
                          "-p", "no:cacheprovider", "--hypothesis-show-statistics", *extra],
                         env=env, cwd=ROOT, capture_output=True, text=True, check=False)  # fmt: skip
    wall = time.perf_counter() - t0
    text = out.stdout + out.stderr
    totals = [0, 0, 0]
    # per test, the cases of its reuse and generate phases (the shrink phase re-runs variants)
    for name, block in re.findall(r"::(\w+):\n(.*?)(?=\n\S|\Z)", text, flags=re.S):
        counts = [0, 0, 0]
        phases = re.findall(r"during (\w+) phase.*?(\d+) passing, (\d+) failing, and (\d+) invalid", block,
                            flags=re.S)  # fmt: skip
        for phase, *nums in phases:
            if phase in ("reuse", "generate"):
                counts = [c + int(n) for c, n in zip(counts, nums, strict=True)]
        passing, failing, invalid = counts
        print(f"{name:58s} {passing:6d} passing {failing:3d} failing {invalid:5d} invalid")
        totals = [t + c for t, c in zip(totals, counts, strict=True)]
    print(f"{'total':58s} {totals[0]:6d} passing {totals[1]:3d} failing {totals[2]:5d} invalid "
          f"in {wall:.0f} s (pytest exit status {out.returncode})")
    if out.returncode != 0:
        print(text[-6000:])
    sys.exit(out.returncode)


if __name__ == "__main__":
    main()
