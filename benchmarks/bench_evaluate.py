"""Wall time of the evaluator as a user runs it: ``python benchmarks/bench_evaluate.py``.

Times whole processes (start-up, imports and numba's cached kernels included) of
``python evaluate.py --policy lqr`` and ``python evaluate.py`` (the four classical policies
on the 200 default scenarios, ``--workers auto``), and prints min / median / max over the
runs. Targets on a 2-core machine: 5 s and 60 s. Quote medians: these machines are shared.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CASES = {
    "lqr": (["--policy", "lqr"], 5.0),
    "classical": ([], 60.0),
}


def time_command(args: list[str], runs: int) -> list[float]:
    cmd = [sys.executable, str(ROOT / "evaluate.py"), "--no-progress", *args]
    subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True)  # warm-up: numba's cache, the OS's
    walls = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True)
        walls.append(time.perf_counter() - t0)
    return walls


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3, help="counted runs per command, after one warm-up")
    ap.add_argument("--only", choices=list(CASES), default=None)
    args = ap.parse_args(argv)
    print(f"{os.cpu_count()} cores, Python {sys.version.split()[0]}")
    out = {}
    for name, (extra, target) in CASES.items():
        if args.only and name != args.only:
            continue
        w = time_command(extra, args.runs)
        out[name] = w
        cmd = "python evaluate.py " + " ".join(extra)
        print(
            f"{cmd:34s} wall s  min {min(w):6.1f}  median {statistics.median(w):6.1f}  max {max(w):6.1f}"
            f"   target {target:.0f} s"
        )
    return out


if __name__ == "__main__":
    main()
