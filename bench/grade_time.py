"""How long `python -m coursekit grade` takes over the solution, TensorFlow's imports included
(the bar: 5 minutes on 2 cores).

    python -m bench.grade_time [--runs 3] [--out reports/grade_time.csv]

Each run is the command as Gradescope's run_autograder starts it, in a fresh process, on
this tree's five files and policies/. The CSV has a row a run (wall and CPU seconds, the
score, the cores this machine has); the last line printed is the median wall time.
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

from carlo.files import write_atomically

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BAR = 300.0  # s: the limit for one grade on 2 cores


def children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def one_grade(out_dir: str) -> dict:
    """Grade the solution once; its wall and CPU seconds and its score."""
    results = os.path.join(out_dir, "results.json")
    cpu, start = children_cpu(), time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "coursekit", "grade", ROOT, "--out", results],
                          cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"bench.grade_time: error: the grade failed: {done.stderr.strip()[-500:]}")
    with open(results, encoding="utf-8") as file:
        score = json.load(file)["score"]
    return {"wall_s": round(wall, 1), "cpu_s": round(children_cpu() - cpu, 1), "score": score}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3, help="grades to time (default 3)")
    parser.add_argument("--out", default=os.path.join(ROOT, "reports", "grade_time.csv"),
                        help="the CSV to write (default reports/grade_time.csv)")
    args = parser.parse_args(argv)
    if args.runs < 1:
        parser.error(f"argument --runs: must be at least 1, got {args.runs}")
    rows = []
    with tempfile.TemporaryDirectory() as out_dir:
        for run in range(1, args.runs + 1):
            row = {"run": run, **one_grade(out_dir), "cores": os.cpu_count()}
            rows.append(row)
            print(f"run {run}: {row['wall_s']} s wall, {row['cpu_s']} s of CPU, score {row['score']:g}",
                  flush=True)

    def write(path):
        with open(path, "w", newline="", encoding="utf-8") as file:
            writer = csv.DictWriter(file, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    write_atomically(args.out, write, ".csv")
    median = statistics.median(row["wall_s"] for row in rows)
    print(f"wrote {args.out}")
    print(f"median {median:.1f} s a grade over {len(rows)} runs on {os.cpu_count()} cores "
          f"({'within' if median <= BAR else 'over'} the {BAR:.0f} s bar)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
