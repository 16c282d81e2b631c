"""How much demonstration is enough: success against the number of drives per goal.

    python -m bench.learning_curves                 # everything, into reports/
    python -m bench.learning_curves --quick --out /tmp/curves     # a smoke version
    python -m bench.learning_curves --replot        # the figure and findings from the CSV
    python -m bench.learning_curves --findings-only # the findings alone from the CSV

For each data source (the keyboard human's drives, data/; the path tracker's, data/expert/),
each number of drives per goal (10, 25, 50, 100, 200, 400: the first N drives of each goal's
file), each policy (IL, ILDIST, CoIL) and each training seed (0, 1, 2), it runs the policy's
own train script with its default recipe and epochs (`python train_il.py --scenario
intersection --goal G --data-dir D --drives N --seed S --no-drive-check`: without the driving
check, which would train the policies of few drives longer, so that every point trains as
long; run in-process by `dagger.run_train_script`, which saves TensorFlow's import) and
scores the policy over 300 seeded episodes (seeds 0..299) per goal.

The runs are independent, so they go to one worker process per core, each TensorFlow
pinned to one thread (two single-threaded trainings on two cores finish sooner than two
that fight over both); the longest runs go first. A one-thread run rounds a little
differently from the train command on two threads, so a point's weights are not the
command's to the bit; the same options still give the same numbers again. A progress bar
(utils.progress_bar: runs done, and the share of the expected work) is redrawn twice a
second.

Writes <out>/learning_curves.csv, one line per data source, policy, goal and number of
drives: the demonstration rows (steps) of that goal's first N drives, each seed's success
rate, their median, minimum and maximum, and the median training seconds; and
<out>/learning_curves.png, the medians with the seeds' range shaded; and
<out>/learning_curves.md, the findings, rendered from the CSV alone (analysis.report.findings).
Ctrl-C or SIGTERM stops the workers and writes the points done so far (exit 130 or 143);
`--replot` writes the figure and the findings again from the CSV, without training;
`--findings-only` the findings alone.
"""
from __future__ import annotations

import argparse
import multiprocessing
import os
import queue
import signal
import sys
import tempfile
import time

import numpy as np

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")

import utils  # noqa: E402
from carlo.files import write_atomically  # noqa: E402
from hri import errors, policy_files  # noqa: E402
from analysis.report import findings, write_text  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

SCENARIO = "intersection"
GOALS = utils.goals[SCENARIO]
SOURCES = {"human": "data", "expert": os.path.join("data", "expert")}
SOURCE_LABELS = {"human": "keyboard human's drives", "expert": "path tracker's drives"}
DRIVES = (10, 25, 50, 100, 200, 400)
SEEDS = (0, 1, 2)
EPISODES = 300
# A run's expected seconds, for the order of the runs and the progress bar's weights only:
# about a fixed cost plus this many seconds per 1000 demonstration rows it trains on (one
# thread, the default epochs; measured on a 2-core machine).
FIXED_SECONDS = 1.0
SECONDS_PER_1000_ROWS = {"IL": 0.40, "ILDIST": 0.37, "CoIL": 0.22}
QUICK = {"drives": (10,), "seeds": (0,), "episodes": 10, "epochs": 1}


# ---- one run, in a worker ----------------------------------------------------------------
def run_job(job: dict) -> list[dict]:
    """Train one policy with its script and score it on its goal(s); one result per goal."""
    from hri import dagger
    from hri import evaluation

    kind = job["kind"]
    policy_dir = os.path.join(job["work"], "_".join(str(job[key]) for key in (
        "source", "kind", "goal", "drives", "seed")))
    argv = ["--scenario", SCENARIO, "--data-dir", job["data_dir"], "--policy-dir", policy_dir,
            "--drives", job["drives"], "--seed", job["seed"]]
    if kind != "CoIL":
        argv += ["--goal", job["goal"]]
    # a fixed schedule at every N (the driving check would train the short ones longer)
    argv += ["--no-drive-check"] if job["epochs"] is None else ["--epochs", job["epochs"]]
    dagger.run_train_script(os.path.join(ROOT, policy_files.TRAIN_SCRIPTS[kind]), argv)
    path = policy_files.policy_path(policy_dir, SCENARIO, job["goal"], kind)
    import pandas as pd

    seconds = float(pd.read_csv(policy_files.log_path(path))["seconds"].iloc[-1])
    model = policy_files.load_policy(path)
    results = []
    for goal in job["goals"] if kind == "CoIL" else [job["goal"]]:
        act = {"IL": lambda: evaluation.il_act(model, SCENARIO),
               "ILDIST": lambda: evaluation.ildist_act(model, SCENARIO),
               "CoIL": lambda: evaluation.coil_act(model, SCENARIO, GOALS.index(goal))}[kind]()
        result = evaluation.rollout(SCENARIO, goal, act, job["episodes"], 0)
        results.append({"source": job["source"], "kind": kind, "goal": goal, "drives": job["drives"],
                        "seed": job["seed"], "success": result.success_rate, "train_seconds": seconds})
    return results


def worker(tasks, results, threads: int):
    """Run jobs from `tasks` until a None; put (index, results or an error text) on `results`."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent stops the workers
    import tensorflow as tf

    tf.config.threading.set_intra_op_parallelism_threads(threads)
    tf.config.threading.set_inter_op_parallelism_threads(threads)
    while (task := tasks.get()) is not None:
        index, job = task
        try:
            results.put((index, run_job(job)))
        except Exception as err:  # a failed run: the parent reports it and stops
            output = getattr(err, "output", "")
            results.put((index, f"{type(err).__name__}: {err}\n{output[-2000:]}"))


# ---- the plan ------------------------------------------------------------------------------
def demonstration_rows(data_dir: str, drives) -> dict:
    """{(goal, N): rows of the goal's first N drives} for one data folder."""
    rows = {}
    for goal in GOALS:
        try:
            data = utils.load_data(SCENARIO, goal, data_dir)
        except (FileNotFoundError, ValueError) as err:
            raise errors.UserError(str(err)) from None
        lengths = [len(d) for d in utils.split_drives(SCENARIO, np.concatenate(
            [data["x_train"], data["y_train"]], axis=1))]
        for n in drives:
            if n > len(lengths):
                raise errors.UserError(f"--drives {n}: {utils.data_path(SCENARIO, goal, data_dir)} "
                                       f"holds only {len(lengths)} drives")
            rows[goal, n] = int(sum(lengths[:n]))
    return rows


def plan(args, work: str) -> tuple[list[dict], dict]:
    """The runs, longest first, and {(source, goal, N): demonstration rows}."""
    jobs, rows = [], {}
    for source in args.sources:
        data_dir = os.path.join(ROOT, SOURCES[source])
        for (goal, n), count in demonstration_rows(data_dir, args.drives).items():
            rows[source, goal, n] = count
        for kind in args.kinds:
            for n in args.drives:
                for goal in ["all"] if kind == "CoIL" else args.goals:
                    trained_rows = (sum(rows[source, g, n] for g in GOALS) if kind == "CoIL"
                                    else rows[source, goal, n])
                    cost = FIXED_SECONDS + SECONDS_PER_1000_ROWS[kind] * trained_rows / 1000
                    for seed in args.seeds:
                        jobs.append({"source": source, "data_dir": data_dir, "kind": kind,
                                     "goal": goal, "goals": args.goals, "drives": n, "seed": seed,
                                     "work": work,
                                     "episodes": args.episodes, "epochs": args.epochs, "cost": cost})
    jobs.sort(key=lambda job: -job["cost"])
    return jobs, rows


# ---- the results ---------------------------------------------------------------------------
def summary(results: list[dict], rows: dict, episodes: int) -> list[dict]:
    """One line per (source, kind, goal, drives): the seeds' rates, median, min, max."""
    groups = {}
    for r in results:
        groups.setdefault((r["source"], r["kind"], r["goal"], r["drives"]), []).append(r)
    lines = []
    for (source, kind, goal, n), runs in sorted(groups.items(), key=lambda item: (
            list(SOURCES).index(item[0][0]), policy_files.POLICY_KINDS.index(item[0][1]),
            GOALS.index(item[0][2]), item[0][3])):
        runs.sort(key=lambda r: r["seed"])
        rates = np.array([r["success"] for r in runs])
        lines.append({"source": source, "kind": kind, "goal": goal, "drives": n,
                      "rows": rows[source, goal, n], "episodes": episodes,
                      "seeds": " ".join(str(r["seed"]) for r in runs),
                      "success": " ".join(f"{x:.4f}" for x in rates),
                      "median": float(np.median(rates)), "min": float(rates.min()),
                      "max": float(rates.max()),
                      "train_seconds": float(np.median([r["train_seconds"] for r in runs]))})
    return lines


def write_csv(lines: list[dict], path: str):
    import pandas as pd

    write_atomically(path, lambda temporary: pd.DataFrame(lines).to_csv(temporary, index=False,
                                                                          float_format="%.4f"), ".csv")


def write_findings(csv_path: str, path: str):
    """learning_curves.md from the CSV as written (its numbers, and only its)."""
    import pandas as pd

    write_text(path, findings.learning_curves_markdown(pd.read_csv(csv_path)))


def draw(lines: list[dict], path: str, episodes: int):
    """A panel per policy and goal: success against drives (log axis), a line per source
    (the median over the seeds) and the seeds' range shaded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kinds = [k for k in policy_files.POLICY_KINDS if any(line["kind"] == k for line in lines)]
    goals = [g for g in GOALS if any(line["goal"] == g for line in lines)]
    drives = sorted({line["drives"] for line in lines})
    figure, axes = plt.subplots(len(kinds), len(goals), figsize=(4.2 * len(goals), 3.2 * len(kinds)),
                                sharex=True, sharey=True, squeeze=False)
    for i, kind in enumerate(kinds):
        for j, goal in enumerate(goals):
            ax = axes[i, j]
            for source in SOURCES:
                points = [line for line in lines
                          if (line["source"], line["kind"], line["goal"]) == (source, kind, goal)]
                if not points:
                    continue
                x = [p["drives"] for p in points]
                ax.plot(x, [p["median"] for p in points], "o-", label=SOURCE_LABELS[source])
                ax.fill_between(x, [p["min"] for p in points], [p["max"] for p in points], alpha=0.25)
            ax.axhline(findings.bar(), color="grey", linestyle=":", linewidth=1)
            ax.set_xscale("log")
            ax.set_xticks(drives, [str(n) for n in drives])
            ax.minorticks_off()
            ax.set_ylim(-0.02, 1.02)
            ax.set_title(f"{kind}, {goal}" + (" (commanded)" if kind == "CoIL" else ""))
            if i == len(kinds) - 1:
                ax.set_xlabel("demonstration drives per goal")
            if j == 0:
                ax.set_ylabel("success rate")
    axes[0, 0].legend(loc="lower right", fontsize=8)
    seeds = sorted({s for line in lines for s in str(line["seeds"]).split()})
    figure.suptitle(f"Success against the number of drives: median over training seeds "
                    f"{', '.join(seeds)} (range shaded), {episodes} seeded episodes each; "
                    f"dotted: {findings.bar():.2f}", fontsize=10)
    figure.tight_layout()
    write_atomically(path, lambda temporary: figure.savefig(temporary, format="png", dpi=100), ".png")
    plt.close(figure)


# ---- main ----------------------------------------------------------------------------------
def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help=f"a smoke version: drives {QUICK['drives']}, seed 0, "
                             f"{QUICK['epochs']} epochs, {QUICK['episodes']} episodes")
    parser.add_argument("--drives", type=int, nargs="+", default=None,
                        help=f"drives per goal (default {' '.join(map(str, DRIVES))})")
    parser.add_argument("--seeds", type=int, nargs="+", default=None,
                        help=f"training seeds (default {' '.join(map(str, SEEDS))})")
    parser.add_argument("--kinds", nargs="+", choices=policy_files.POLICY_KINDS,
                        default=list(policy_files.POLICY_KINDS))
    parser.add_argument("--goals", nargs="+", choices=GOALS, default=GOALS,
                        help="the goals to train (IL, ILDIST) and score (all three)")
    parser.add_argument("--sources", nargs="+", choices=list(SOURCES), default=list(SOURCES),
                        help="human: data/, the keyboard human's; expert: data/expert/")
    parser.add_argument("--episodes", type=int, default=None,
                        help=f"evaluation episodes per goal (default {EPISODES})")
    parser.add_argument("--epochs", type=int, default=None,
                        help="every run's --epochs (default: each script's own, the recipe)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                        help="worker processes, one TensorFlow thread each (default: the cores)")
    parser.add_argument("--out", default=os.path.join(ROOT, "reports"),
                        help="folder of learning_curves.csv, .png and .md (default reports)")
    parser.add_argument("--replot", action="store_true",
                        help="only write the figure and the findings (.md) again from the CSV in --out")
    parser.add_argument("--findings-only", action="store_true",
                        help="only write the findings (.md) again from the CSV in --out")
    args = parser.parse_args(argv)
    for name in ("drives", "seeds", "episodes", "epochs"):
        if getattr(args, name) is None and (args.quick or name != "epochs"):
            setattr(args, name, QUICK[name] if args.quick else globals()[name.upper()])
    args.drives = sorted(set(args.drives))
    if min(args.drives) < 1 or args.episodes < 1 or args.workers < 1 or (args.epochs or 1) < 1:
        parser.error("--drives, --episodes, --epochs and --workers must be at least 1")
    return args


def main(argv=None) -> int:
    args = parse_args(argv)
    csv_path = os.path.join(args.out, "learning_curves.csv")
    png_path = os.path.join(args.out, "learning_curves.png")
    md_path = os.path.join(args.out, "learning_curves.md")
    if args.findings_only:
        write_findings(csv_path, md_path)
        print(f"wrote {md_path}")
        return 0
    if args.replot:
        import pandas as pd

        table = pd.read_csv(csv_path)
        draw(table.to_dict("records"), png_path, int(table["episodes"].iloc[0]))
        write_findings(csv_path, md_path)
        print(f"wrote {png_path} and {md_path}")
        return 0
    started = time.perf_counter()
    stop = {}

    def terminate(signum, frame):
        stop["signum"] = signum
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, terminate)
    results, processes = [], []
    with tempfile.TemporaryDirectory() as work:
        jobs, rows = plan(args, work)
        total_cost = sum(job["cost"] for job in jobs)
        print(f"{len(jobs)} training runs ({', '.join(args.kinds)} on {', '.join(args.sources)}; "
              f"drives {' '.join(map(str, args.drives))}; seeds {' '.join(map(str, args.seeds))}), "
              f"{args.episodes} episodes per goal, {args.workers} workers", flush=True)
        context = multiprocessing.get_context("spawn")
        tasks, done = context.Queue(), context.Queue()
        for index, job in enumerate(jobs):
            tasks.put((index, job))
        for _ in range(args.workers):
            tasks.put(None)
        processes = [context.Process(target=worker, args=(tasks, done, 1), daemon=True)
                     for _ in range(args.workers)]
        for process in processes:
            process.start()
        bar = utils.progress_bar("training runs", len(jobs))
        finished, done_cost, failure = 0, 0.0, None
        try:
            while finished < len(jobs):
                try:
                    index, outcome = done.get(timeout=0.5)
                except queue.Empty:
                    if not any(p.is_alive() for p in processes):
                        failure = "the workers died"
                        break
                else:
                    if isinstance(outcome, str):
                        job = jobs[index]
                        failure = (f"{job['kind']} {job['goal']} on {job['source']}, {job['drives']} "
                                   f"drives, seed {job['seed']}: {outcome}")
                        break
                    results += outcome
                    finished += 1
                    done_cost += jobs[index]["cost"]
                    bar.update(1)
                    bar.set_postfix_str(f"work done {100 * done_cost / total_cost:.0f}%", refresh=False)
                bar.refresh()  # the elapsed time moves on between runs
        except KeyboardInterrupt:
            stop.setdefault("signum", signal.SIGINT)
        finally:
            bar.close()
            signal.signal(signal.SIGTERM, previous)
            for process in processes:  # done: they read their None and end; else stop them
                process.join(timeout=5 if finished == len(jobs) else 0)
                if process.is_alive():
                    process.kill()
                    process.join()
            for channel in (tasks, done):
                channel.close()
                channel.join_thread()
    lines = summary(results, rows, args.episodes)
    if lines:
        write_csv(lines, csv_path)
        draw(lines, png_path, args.episodes)
        write_findings(csv_path, md_path)
    elapsed = time.perf_counter() - started
    if failure or stop:
        reason = failure or ("Ctrl-C" if stop["signum"] == signal.SIGINT else "SIGTERM")
        kept = f"; {finished} of {len(jobs)} runs written to {csv_path}" if lines else ""
        print(f"\nstopped after {elapsed:.0f} s: {reason}{kept}", file=sys.stderr)
        return 1 if failure else 128 + stop["signum"]
    print("median success (min-max over the seeds) at " + ", ".join(map(str, args.drives))
          + " drives per goal:")
    for key in dict.fromkeys((line["source"], line["kind"], line["goal"]) for line in lines):
        points = [line for line in lines if (line["source"], line["kind"], line["goal"]) == key]
        print(f"{key[0]:6s} {key[1]:6s} {key[2]:8s} " + "  ".join(
            f"{p['median']:.3f} ({p['min']:.2f}-{p['max']:.2f})" for p in points))
    print(f"wrote {csv_path}, {png_path} and {md_path}: {len(jobs)} runs in {elapsed:.0f} s")
    return 0


if __name__ == "__main__":
    with errors.reported():
        sys.exit(main())
