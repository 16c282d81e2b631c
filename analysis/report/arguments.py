"""The report's command line: what `python report.py` measures, with which episodes and
folders; analysis.rerun reads its defaults to measure the same rows again."""
from __future__ import annotations

import argparse
import os
import sys

from analysis.report.figures import DEMONSTRATIONS_DRAWN_QUICK

DEFAULT_EPISODES = 1000
QUICK_EPISODES = 20


def report_arguments(argv=None, description: str | None = None) -> argparse.Namespace:
    """`python report.py`'s arguments (its defaults where `argv` is empty)."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--episodes", type=int, default=None,
                        help=f"episodes per evaluation (default {DEFAULT_EPISODES}; "
                             f"{QUICK_EPISODES} with --quick)")
    parser.add_argument("--seed", type=int, default=0,
                        help="episode i is seeded seed + i; the drivers' goals and noise derive from it")
    parser.add_argument("--out", default="reports", help="folder for results.md, results.json and the PNGs")
    parser.add_argument("--policy-dir", default="policies", help="where the trained policies are")
    parser.add_argument("--data-dir", default="data", help="where the demonstrations are")
    parser.add_argument("--bench-dir", default="reports",
                        help="where the learning-curve and DAgger benches keep their CSVs and "
                             "figures (default reports, where they write them)")
    parser.add_argument("--quick", action="store_true",
                        help=f"a smoke test: {QUICK_EPISODES} episodes and "
                             f"{DEMONSTRATIONS_DRAWN_QUICK} demonstrations drawn per goal")
    args = parser.parse_args(argv)
    if args.episodes is None:
        args.episodes = QUICK_EPISODES if args.quick else DEFAULT_EPISODES
    if args.episodes < 1:
        parser.error(f"argument --episodes: must be at least 1, got {args.episodes}")
    if args.seed < 0:
        parser.error(f"argument --seed: must be a non-negative integer, got {args.seed}")
    # A missing input folder is not an error: its parts of the report say "not trained"
    # or are left out. It is said at once, in case it is a typo.
    for option, folder in (("--policy-dir", args.policy_dir), ("--data-dir", args.data_dir)):
        if not os.path.isdir(folder):
            print(f"report: warning: {option} {folder!r} is not a folder; the report goes on "
                  "without it", file=sys.stderr)
    if os.path.exists(args.out) and not os.path.isdir(args.out):
        parser.error(f"argument --out: {args.out!r} exists and is not a folder")
    return args
