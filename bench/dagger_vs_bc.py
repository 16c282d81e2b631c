"""DAgger against behaviour cloning on the same number of labelled steps (Problem 2, beyond
the handout).

    python -m bench.dagger_vs_bc                        # straight, from 10 and 25 human drives
    python -m bench.dagger_vs_bc --goal left --start 25 --seeds 0 1 2
    python -m bench.dagger_vs_bc --replot               # the figure and findings from the CSV
    python -m bench.dagger_vs_bc --findings-only        # the findings alone from the CSV

For each start (human drives to begin from) and training seed it runs `train_dagger.py`
with its defaults otherwise, and reads each round's success from its log. Then, for every
round, it trains behaviour cloning (`train_il.py`, through `python -m bench.learning_curves
--kinds IL`, run as a command) on the first M drives of the keyboard human (data/) and of the path tracker
(data/expert/), M the fewest drives whose steps are at least the round's labelled steps
(human drives plus expert-labelled states, the median over the seeds), with the same
seeds, and scores every policy over the same 300 seeded episodes (seeds 0..299).

Writes <out>/dagger.csv (a line per curve and round: the goal, episodes, steps, drives,
each seed's success, median, min, max), <out>/dagger.png and <out>/dagger.md, the findings
rendered from the CSV alone (analysis.report.findings), and prints, per curve, the fewest drives
whose median success reaches the bar (hri.targets). DAgger's drives are the human drives
plus the drives whose states the expert labelled. `--replot` writes the figure and the
findings again from the CSV, without training; `--findings-only` the findings alone.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

import utils
from carlo.files import write_atomically
from hri import policy_files
from analysis.report import findings, write_text

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENARIO = "intersection"
THRESHOLD = findings.bar()
SOURCES = {"human": "data", "expert": os.path.join("data", "expert")}
CURVE_LABELS = {"human": "behaviour cloning, keyboard human's drives",
                "expert": "behaviour cloning, path tracker's drives"}


def run(command: list[str]) -> str:
    result = subprocess.run([sys.executable, *map(str, command)], cwd=ROOT, capture_output=True,
                            text=True)
    if result.returncode != 0:
        sys.exit(f"{' '.join(map(str, command))} failed ({result.returncode}):\n{result.stderr[-3000:]}")
    return result.stdout


def dagger_runs(args, work: str):
    """Every DAgger run's log, with its start and seed."""
    import pandas as pd

    logs = []
    for start in args.start:
        for seed in args.seeds:
            policy_dir = os.path.join(work, f"dagger_{start}_{seed}")
            started = time.perf_counter()
            run(["train_dagger.py", "--scenario", SCENARIO, "--goal", args.goal, "--drives", start,
                 "--seed", seed, "--episodes", args.episodes, "--policy-dir", policy_dir,
                 *epochs_flag(args), *args.extra.split()])
            log = pd.read_csv(policy_files.log_path(
                policy_files.policy_path(policy_dir, SCENARIO, args.goal, "DAgger")))
            log["start"] = start
            logs.append(log)
            print(f"DAgger from {start} drives, seed {seed}: {time.perf_counter() - started:.0f} s, "
                  f"success per round {' '.join(f'{x:.3f}' for x in log['success'])}", flush=True)
    return pd.concat(logs, ignore_index=True)


def epochs_flag(args) -> list:
    return [] if args.epochs is None else ["--epochs", args.epochs]


def drive_steps(source: str, goal: str) -> np.ndarray:
    """Cumulative steps of the source's drives: element M - 1 is the first M drives' steps."""
    data = utils.load_data(SCENARIO, goal, os.path.join(ROOT, SOURCES[source]))
    rows = np.concatenate([data["x_train"], data["y_train"]], axis=1)
    return np.cumsum([len(d) for d in utils.split_drives(SCENARIO, rows)])


def curve_line(curve: str, steps: int, drives: int, rates, **extra) -> dict:
    rates = np.asarray(rates, dtype=float)
    return {"curve": curve, **extra, "steps": int(steps), "drives": int(drives),
            "success": " ".join(f"{x:.4f}" for x in rates), "median": float(np.median(rates)),
            "min": float(rates.min()), "max": float(rates.max())}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--goal", default="straight", choices=utils.goals[SCENARIO])
    parser.add_argument("--start", type=int, nargs="+", default=[10, 25],
                        help="human drives DAgger starts from (default 10 and 25)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--epochs", type=int, default=None,
                        help="every training's --epochs (default: train_il.py's own, the recipe)")
    parser.add_argument("--extra", default="", help="more flags for train_dagger.py")
    parser.add_argument("--out", default=os.path.join(ROOT, "reports"))
    parser.add_argument("--replot", action="store_true",
                        help="only print the findings and write the figure and the findings (.md) "
                             "again from --out's CSV")
    parser.add_argument("--findings-only", action="store_true",
                        help="only write the findings (.md) again from --out's CSV")
    args = parser.parse_args(argv)
    import pandas as pd

    csv_path, png_path = os.path.join(args.out, "dagger.csv"), os.path.join(args.out, "dagger.png")
    md_path = os.path.join(args.out, "dagger.md")
    if args.findings_only:
        write_text(md_path, findings.dagger_markdown(pd.read_csv(csv_path)))
        print(f"wrote {md_path}")
        return 0
    if args.replot:
        table = pd.read_csv(csv_path)
        draw(table, png_path, args.episodes, args.goal)
        write_text(md_path, findings.dagger_markdown(table))
        report(table, args.seeds, args.goal)
        return 0
    started = time.perf_counter()
    lines = []
    with tempfile.TemporaryDirectory() as work:
        logs = dagger_runs(args, work)
        targets = set()
        for (start, round_index), runs in logs.groupby(["start", "round"]):
            drives = start + np.median(runs["labelled_drives"])
            lines.append(curve_line(f"DAgger from {start} human drives", np.median(runs["rows"]),
                                    round(drives), runs["success"], round=round_index,
                                    beta=runs["beta"].iloc[0]))
            targets.add(int(np.median(runs["rows"])))
        # Behaviour cloning on at least as many steps as each DAgger round had.
        matched = {}
        for source in SOURCES:
            steps = drive_steps(source, args.goal)
            matched[source] = sorted({int(np.searchsorted(steps, t) + 1) for t in targets})
            out = os.path.join(work, f"bc_{source}")
            print(f"behaviour cloning on the {source}'s first {' '.join(map(str, matched[source]))} "
                  "drives", flush=True)
            run(["-m", "bench.learning_curves", "--kinds", "IL", "--goals", args.goal,
                 "--sources", source, "--drives", *matched[source], "--seeds", *args.seeds,
                 "--episodes", args.episodes, "--out", out, *epochs_flag(args)])
            curve = pd.read_csv(os.path.join(out, "learning_curves.csv"))
            for _, point in curve.iterrows():
                rates = [float(x) for x in str(point["success"]).split()]
                lines.append(curve_line(CURVE_LABELS[source], point["rows"], point["drives"], rates))
    table = pd.DataFrame(lines)
    table["round"] = table["round"].astype("Int64")
    table.insert(0, "goal", args.goal)
    table.insert(1, "episodes", args.episodes)
    write_atomically(csv_path, lambda path: table.to_csv(path, index=False, float_format="%.4f"), ".csv")
    draw(table, png_path, args.episodes, args.goal)
    write_text(md_path, findings.dagger_markdown(pd.read_csv(csv_path)))
    report(table, args.seeds, args.goal)
    print(f"wrote {csv_path}, {png_path} and {md_path} in {time.perf_counter() - started:.0f} s")
    return 0


def draw(table, path: str, episodes: int, goal: str):
    """Two panels against labelled steps: the median over the seeds, and the worst seed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(1, 2, figsize=(12, 4.8), sharey=True)
    for ax, column, title in ((axes[0], "median", "median over the training seeds"),
                              (axes[1], "min", "the worst training seed")):
        for curve, points in table.groupby("curve", sort=False):
            style = "o-" if curve.startswith("DAgger") else "s--"
            ax.plot(points["steps"], points[column], style, label=curve, markersize=5)
            if curve.startswith("DAgger"):
                for _, p in points.iterrows():
                    ax.annotate(str(int(p["round"])), (p["steps"], p[column]), fontsize=7,
                                textcoords="offset points", xytext=(0, -11), ha="center")
        ax.axhline(THRESHOLD, color="grey", linestyle=":", linewidth=1)
        ax.set_xlabel("labelled steps: demonstration rows, or human rows + expert-labelled "
                      "states\n(a drive is about 130 steps)")
        ax.set_title(title, fontsize=10)
        ax.set_ylim(0.45, 1.02)
    axes[0].set_ylabel(f"success rate ({episodes} seeded episodes)")
    axes[0].legend(loc="lower right", fontsize=8)
    seeds = sorted({len(str(x).split()) for x in table["success"]})
    figure.suptitle(f"IL, intersection {goal}: DAgger per round (the numbers) against behaviour "
                    f"cloning on as many steps ({seeds[-1]} training seeds; dotted: {THRESHOLD})",
                    fontsize=10)
    figure.tight_layout()
    write_atomically(path, lambda temporary: figure.savefig(temporary, format="png", dpi=100), ".png")
    plt.close(figure)


def report(table, seeds, goal: str):
    """Per curve: the fewest drives whose median reaches THRESHOLD, and from how many drives
    on every seed stays at or above it (within the drives measured)."""
    print(f"\nfewest drives (steps) whose median success over seeds {' '.join(map(str, seeds))} "
          f"reaches {THRESHOLD} on {goal}; from how many on every seed stays at or above it:")
    for curve, points in table.groupby("curve", sort=False):
        reached = findings.first_reaching(points["median"], THRESHOLD)
        where = (f"{int(points['drives'].iloc[reached])} drives ({int(points['steps'].iloc[reached])} steps)"
                 if reached is not None else f"not within {int(points['drives'].max())} drives")
        first = findings.stays_from(points["min"], THRESHOLD)
        stays = (f"{int(points['drives'].iloc[first])} drives" if first is not None
                 else "none of the drives measured")
        print(f"  {curve}: {where}; every seed from {stays}")
        print(f"    median {' '.join(f'{x:.3f}' for x in points['median'])}, worst seed "
              f"{' '.join(f'{x:.3f}' for x in points['min'])} at "
              f"{' '.join(str(int(d)) for d in points['drives'])} drives")


if __name__ == "__main__":
    sys.exit(main())
