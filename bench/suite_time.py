"""How long the test suite takes: `python -m pytest -q` as the README and CI run it, timed
as a whole process.

    python -m bench.suite_time                          # the full suite, 3 runs
    python -m bench.suite_time --select "not slow"      # the quick loop (-m "not slow")
    python -m bench.suite_time --tree /path/to/checkout --runs 1   # another checkout's suite

Each run starts the suite afresh (pytest-xdist's workers, TensorFlow's import and every
fixture included) and reads pytest's last line for the number of tests that passed.
Appends one line per run to <out>/suite_time.csv (tree, selection, run, seconds, passed,
cores) and prints the median of the runs. Time it on a machine doing nothing else: the
suite fills both cores of a 2-core machine, so any other load shows in the figure.
"""
from __future__ import annotations

import argparse
import csv
import os
import re
import statistics
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
COLUMNS = ["tree", "selection", "run", "seconds", "passed", "cores"]


def time_suite(tree: str, selection: str | None) -> tuple[float, int]:
    """One run of the suite in `tree`: its wall seconds and the number of tests passed."""
    command = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider"]
    if selection:
        command += ["-m", selection]
    started = time.perf_counter()
    done = subprocess.run(command, cwd=tree, capture_output=True, text=True)
    seconds = time.perf_counter() - started
    last = done.stdout.strip().splitlines()[-1] if done.stdout.strip() else ""
    if done.returncode != 0:
        failed = [line for line in done.stdout.splitlines() if line.startswith(("FAILED", "ERROR"))]
        raise SystemExit("\n".join([f"suite_time: the suite in {tree} failed (exit {done.returncode}): "
                                     f"{last}"] + failed))
    passed = re.search(r"(\d+) passed", last)
    return seconds, int(passed.group(1)) if passed else 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3, help="runs of the suite (default 3)")
    parser.add_argument("--select", default=None, help='a -m expression, e.g. "not slow" (default: all)')
    parser.add_argument("--tree", default=ROOT, help="the checkout whose suite runs (default this one)")
    parser.add_argument("--out", default=os.path.join(ROOT, "reports"),
                        help="folder of suite_time.csv (default reports)")
    args = parser.parse_args(argv)
    if args.runs < 1:
        parser.error("--runs must be at least 1")
    path = os.path.join(args.out, "suite_time.csv")
    os.makedirs(args.out, exist_ok=True)
    new_file = not os.path.exists(path)
    tree = os.path.abspath(args.tree)
    seconds = []
    for run in range(1, args.runs + 1):
        wall, passed = time_suite(tree, args.select)
        seconds.append(wall)
        print(f"run {run}/{args.runs}: {wall:.0f} s, {passed} passed", flush=True)
        with open(path, "a", newline="") as file:  # a line per run: an interrupted bench keeps its runs
            writer = csv.DictWriter(file, COLUMNS)
            if new_file:
                writer.writeheader()
                new_file = False
            writer.writerow({"tree": tree, "selection": args.select or "all", "run": run,
                             "seconds": f"{wall:.1f}", "passed": passed, "cores": os.cpu_count()})
    print(f"median {statistics.median(seconds):.0f} s over {args.runs} run(s) of "
          f"`python -m pytest -q{f' -m {args.select!r}' if args.select else ''}` in {tree}; "
          f"appended to {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
