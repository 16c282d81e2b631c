"""What the student's starter holds: its Python files and lines, and its size on disk.

    python -m bench.starter_size [--root TREE ...] [--out reports/starter_size.csv]

Each TREE (default: this checkout) builds its starter with its own kit (`python -m
coursekit starter`, run in TREE) into a temporary folder; the CSV has a row a tree: its
commit, the starter's Python files and lines, the lines under each top-level folder, and
the megabytes of every file. A line is printed a tree, in the order given.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile

import pandas as pd

from carlo.files import write_atomically

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FOLDERS = ("carlo", "hri", "coursekit")  # the lines under each, besides the root's


def measure(tree: str) -> dict:
    """Build `tree`'s starter and count what it holds."""
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=tree, capture_output=True,
                            text=True).stdout.strip() or "?"
    with tempfile.TemporaryDirectory() as scratch:
        out = os.path.join(scratch, "starter")
        built = subprocess.run([sys.executable, "-m", "coursekit", "starter", out], cwd=tree,
                               capture_output=True, text=True)
        if built.returncode != 0:
            raise SystemExit(f"the starter of {tree} did not build: {built.stderr.strip()}")
        row = {"commit": commit, "python_files": 0, "python_lines": 0, "megabytes": 0.0}
        row.update({f"lines_{folder}": 0 for folder in FOLDERS + ("root",)})
        for folder, _, files in os.walk(out):
            for name in files:
                path = os.path.join(folder, name)
                row["megabytes"] += os.path.getsize(path) / 1e6
                if name.endswith(".py"):
                    with open(path, encoding="utf-8", errors="replace") as source:
                        lines = len(source.read().splitlines())
                    top = os.path.relpath(path, out).split(os.sep)[0]
                    row["python_files"] += 1
                    row["python_lines"] += lines
                    row[f"lines_{top if top in FOLDERS else 'root'}"] += lines
        row["megabytes"] = round(row["megabytes"], 1)
    return row


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--root", nargs="+", default=[ROOT], metavar="TREE",
                        help="the solution trees whose starters to measure (default: this one)")
    parser.add_argument("--out", default=os.path.join(ROOT, "reports", "starter_size.csv"),
                        help="the CSV to write")
    args = parser.parse_args(argv)
    rows = [measure(os.path.abspath(tree)) for tree in args.root]
    write_atomically(args.out, lambda path: pd.DataFrame(rows).to_csv(path, index=False), ".csv")
    for row in rows:
        print(f"the starter of {row['commit']}: {row['python_files']} Python files, "
              f"{row['python_lines']} lines, {row['megabytes']} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
