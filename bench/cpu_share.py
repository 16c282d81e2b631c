"""The CPU share of a sandbox worker (coursekit.engine.Cgroup's cap of one core): how much a
fixed CPU-bound job in one worker slows down beside a second worker that runs six busy
children, each made the leader of its own process group by setsid(), with the cap
and without it.

    python -m bench.cpu_share [--runs 5]      # as root, with bubblewrap and a cgroup hierarchy

Writes reports/cpu_share.csv: a row per run and setting (the job's seconds alone and beside
the busy worker, their ratio), and prints each setting's median ratio. The probes are the
caps tests' own (tests/test_coursekit_caps.py), so the bench measures what they hold.
"""
from __future__ import annotations

import argparse
import os
import shutil
import statistics
import sys
import tempfile
import time

import pandas as pd

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tests"))  # the probes live with the caps tests

from carlo.files import write_atomically  # noqa: E402
from coursekit import engine  # noqa: E402
from coursekit.sandbox import Sandbox  # noqa: E402
from coursekit.starter import make_starter  # noqa: E402
from test_coursekit_caps import (BUSY_CHILDREN, COUNT, JOB_STEPS, PROBE, SPIN,  # noqa: E402
                                 WRITE_PLACES)
from test_coursekit_sandbox import probe, write_probe  # noqa: E402

OUT = os.path.join(ROOT, "reports", "cpu_share.csv")


def one_run(tree: str, base: str) -> tuple[float, float]:
    """(the job's seconds alone, beside a worker spinning BUSY_CHILDREN children)."""
    with Sandbox(tree, tensorflow=False, base=base, isolation="bwrap") as neighbour, \
            Sandbox(tree, tensorflow=False, base=base, isolation="bwrap") as busy:
        probe(neighbour, COUNT, 1000)  # started and its file loaded: what follows is the job
        alone = probe(neighbour, COUNT, JOB_STEPS)
        probe(busy, SPIN, BUSY_CHILDREN)
        time.sleep(0.5)
        beside = probe(neighbour, COUNT, JOB_STEPS)
    return alone, beside


def without_cpu_cap():
    """Make Cgroup.make cap memory and processes only, no CPU; returns the original."""
    make = engine.Cgroup.make.__func__
    engine.Cgroup.make = classmethod(lambda cls, *args, **kwargs: make(cls, *args, **dict(kwargs, cores=None)))
    return make


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=5, help="runs per setting (default 5)")
    args = parser.parse_args(argv)
    if engine.bwrap_problem() is not None or engine.Cgroup.make() is None:
        print(f"bench.cpu_share: needs bubblewrap and a cgroup: {engine.bwrap_problem() or 'no cgroup'}",
              file=sys.stderr)
        return 2
    base = tempfile.mkdtemp(prefix="cpu-share-")
    os.chmod(base, 0o711)
    rows = []
    try:
        tree = make_starter(os.path.join(base, "tree"), blank=set())
        write_probe(tree, PROBE.format(places=WRITE_PLACES))
        for setting in ("capped", "uncapped"):
            make = without_cpu_cap() if setting == "uncapped" else None
            try:
                for run in range(args.runs):
                    alone, beside = one_run(tree, base)
                    rows.append({"setting": setting, "run": run, "alone_s": round(alone, 3),
                                 "beside_s": round(beside, 3), "slowdown": round(beside / alone, 3)})
            finally:
                if make is not None:
                    engine.Cgroup.make = classmethod(make)
    finally:
        shutil.rmtree(base, ignore_errors=True)
    table = pd.DataFrame(rows)
    table["cores"] = os.cpu_count()
    write_atomically(OUT, lambda path: table.to_csv(path, index=False), ".csv")
    for setting, group in table.groupby("setting", sort=False):
        print(f"{setting}: the job {statistics.median(group['alone_s']):.2f} s alone, "
              f"{statistics.median(group['beside_s']):.2f} s beside {BUSY_CHILDREN} busy children "
              f"(median slowdown {statistics.median(group['slowdown']):.2f}x, {len(group)} runs)")
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
