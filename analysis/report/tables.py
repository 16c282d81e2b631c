"""The report's tables (pandas DataFrames of display cells) from what analysis.report.evaluations
measured, the benches' tables from their CSVs, and results.json, every table's cells."""
from __future__ import annotations

import json
import math
import os

import numpy as np
import pandas as pd

from hri import targets
from hri import evaluation, intent
from analysis.report.evaluations import (HELD_OUT_SEED_OFFSET, AssistanceRun, DemonstrationSet, IntentRun,
                                    PolicyRun, RuleResult, median_cell)
from utils import goals, obs_sizes

# ---- statistics and cells -----------------------------------------------------------------
def rate_cells(successes: int, n: int) -> tuple[str, str]:
    """('0.985', '[0.976, 0.991]'): the rate and its 95% Wilson interval."""
    low, high = evaluation.wilson_interval(int(successes), int(n))
    return f"{successes / n:.3f}", f"[{low:.3f}, {high:.3f}]"


def paired_difference(before: np.ndarray, after: np.ndarray) -> tuple[float, float, float]:
    """Mean of after - before over paired episodes, with a 95% normal-approximation interval
    (the pairs share their start and their random numbers, so the difference is the help)."""
    d = after.astype(float) - before.astype(float)
    mean = float(d.mean())
    if len(d) < 2:
        return mean, float("nan"), float("nan")
    half = 1.96 * float(d.std(ddof=1)) / math.sqrt(len(d))
    return mean, mean - half, mean + half


def markdown_table(frame: pd.DataFrame) -> str:
    """A pandas table as GitHub markdown (no extra dependency such as tabulate)."""
    escape = lambda value: str(value).replace("|", "\\|").replace("\n", " ")  # noqa: E731
    cells = lambda values: "| " + " | ".join(escape(v) for v in values) + " |"  # noqa: E731
    lines = [cells(frame.columns), "|" + "|".join("---" for _ in frame.columns) + "|"]
    lines += [cells(row) for row in frame.itertuples(index=False)]
    return "\n".join(lines)


def policy_table(runs: list[PolicyRun]) -> pd.DataFrame:
    rows = []
    for run in runs:
        row = {"policy": run.kind, "scenario": run.scenario,
               "goal": run.goal + (" (command u)" if run.kind == "CoIL" else ""),
               "trained on": run.trained_on}
        target = "" if run.comparison else f">= {run.target:.2f}"
        if run.result is None:
            row.update({"success rate": run.status, "95% interval": "", "episodes": "",
                        "target": target, "meets target": ""})
        else:
            rate, interval = rate_cells(run.result.successes, run.result.episodes)
            meets = "" if run.comparison else (
                "yes" if run.result.success_rate >= run.target else "**no**")
            row.update({"success rate": rate, "95% interval": interval,
                        "episodes": run.result.episodes, "target": target, "meets target": meets})
        rows.append(row)
    return pd.DataFrame(rows)


def held_out_table(runs: list[PolicyRun]) -> pd.DataFrame:
    rows = []
    for run in runs:
        if run.held_out is None:
            continue
        rate, interval = rate_cells(run.held_out.successes, run.held_out.episodes)
        seen, _ = rate_cells(run.result.successes, run.result.episodes)
        rows.append({"policy": run.kind, "scenario": run.scenario, "goal": run.goal,
                     "trained on": run.trained_on,
                     "success, held-out starts": rate, "95% interval": interval,
                     "success, default seeds": seen})
    return pd.DataFrame(rows)


def targets_reached_table(runs: list[PolicyRun]) -> pd.DataFrame:
    """For goal 'all' (Problem 3(i)): how many episodes ended at each target."""
    rows = []
    for run in runs:
        if run.goal != "all" or run.result is None:
            continue
        names = goals[run.scenario]
        row = {"policy": run.kind, "scenario": run.scenario, "trained on": run.trained_on,
               "episodes": run.result.episodes}
        for k, name in enumerate(names):
            row[f"reached {name}"] = int(np.sum(run.result.reached_goal == k))
        row["reached none"] = int(np.sum(run.result.reached_goal < 0))
        rows.append(row)
    return pd.DataFrame(rows)


def summary_table(runs: list[PolicyRun], experts: dict, humans: dict) -> pd.DataFrame:
    """The README's results table: a row per policy kind, scenario and kind of goal (each
    goal, or 'all'), the goals' rates side by side, the lowest rate's interval, and the
    comparison rows' rates; then the keyboard human and the experts."""
    def rates(results) -> str:
        return " / ".join("n/a" if r is None else f"{r.success_rate:.3f}" for r in results)

    def lowest_interval(results, names) -> str:
        done = [(r, name) for r, name in zip(results, names) if r is not None]
        if not done:
            return ""
        low, name = min(done, key=lambda pair: pair[0].success_rate)
        interval = rate_cells(low.successes, low.episodes)[1]
        return interval if len(done) == 1 else f"{name}: {interval}"

    rows, groups = [], {}
    for run in runs:
        key = (run.kind, run.scenario, run.goal == "all")
        groups.setdefault(key, {"names": [], "shipped": [], "compared": [], "target": None})
        group = groups[key]
        if run.comparison:
            group["compared"].append(run.result)
        else:
            group["names"].append(run.goal)
            group["shipped"].append(run.result)
            group["target"] = run.target
    for (kind, scenario, any_goal), group in groups.items():
        goal_names = group["names"]
        label = (f"{scenario} all (any target)" if any_goal else
                 f"{scenario}{', u =' if kind == 'CoIL' else ''} {' / '.join(goal_names)}")
        rows.append({"policy": kind, "goal": label,
                     "success (shipped data)": rates(group["shipped"]),
                     "95% interval (lowest)": lowest_interval(group["shipped"], goal_names),
                     "target": f">= {group['target']:.2f}",
                     "path tracker's data": rates(group["compared"]) if group["compared"] else ""})
    intersection = [(goal, result) for (scenario, goal), result in humans.items() if scenario == "intersection"]
    if intersection:
        rows.append({"policy": "keyboard human", "goal": "intersection " + " / ".join(g for g, _ in intersection),
                     "success (shipped data)": rates([r for _, r in intersection]),
                     "95% interval (lowest)": lowest_interval([r for _, r in intersection],
                                                              [g for g, _ in intersection]),
                     "target": "(people fail sometimes)", "path tracker's data": ""})
    if experts:
        expert_rates = [r.success_rate for r in experts.values()]
        bar = targets.find(targets.SUCCESS, "expert", targets.EVERY, targets.EVERY)
        rows.append({"policy": "experts", "goal": "every scenario and goal",
                     "success (shipped data)": f"{min(expert_rates):.3f}-{max(expert_rates):.3f}",
                     "95% interval (lowest)": "", "target": bar.text(), "path tracker's data": ""})
    return pd.DataFrame(rows)


def expert_table(results: dict) -> pd.DataFrame:
    rows = []
    for (scenario, goal), result in results.items():
        rate, interval = rate_cells(result.successes, result.episodes)
        rows.append({"scenario": scenario, "goal": goal, "success rate": rate,
                     "95% interval": interval, "episodes": result.episodes,
                     "collisions": int(result.collision.sum()),
                     "mean steps": f"{result.steps.mean():.1f}"})
    return pd.DataFrame(rows)


def human_rates(results: dict) -> pd.DataFrame:
    """The intersection's keyboard-human rates that `human_sentence` states, one row a goal."""
    return pd.DataFrame([{"goal": key[1], "success rate": f"{results[key].success_rate:.3f}"}
                         for key in results if key[0] == "intersection"])


def demonstration_table(sets: list[DemonstrationSet]) -> pd.DataFrame:
    rows = []
    for demo_set in sets:
        for (scenario, goal), episodes in demo_set.demos.items():
            lengths = np.array([len(e) for e in episodes])
            throttle = np.concatenate([e[:, obs_sizes[scenario] + 1] for e in episodes])
            rows.append({"folder": f"{demo_set.folder}/", "file": f"{scenario}_{goal}.npy",
                         "driver": demo_set.driver(scenario), "episodes": len(episodes),
                         "rows": int(lengths.sum()),
                         "steps per episode": f"{lengths.min()}-{lengths.max()} (mean {lengths.mean():.0f})",
                         "braking rows": f"{np.mean(throttle < 0):.3f}"})
    return pd.DataFrame(rows)


def schedule(log: pd.DataFrame) -> str:
    """'0.003 x 300, then 0.001 x 100 (--restore)': the starting learning rate per stretch
    of epochs, a new stretch where the rate changes or the clock restarts (a --restore
    run), with its halving where the log records it ('halving every 75 epochs'; logs
    written before the lr_half_life column say 'starting rate')."""
    seconds = log["seconds"].to_numpy() if "seconds" in log else np.zeros(len(log))
    lr = log["lr"].to_numpy()
    breaks = np.flatnonzero((lr[1:] != lr[:-1]) | (seconds[1:] < seconds[:-1])) + 1
    bounds = np.concatenate([[0], breaks, [len(log)]])
    parts = []
    for k, (a, b) in enumerate(zip(bounds[:-1], bounds[1:])):
        restored = k > 0 and seconds[a] < seconds[a - 1]
        if "lr_half_life" in log and np.isfinite(log["lr_half_life"].iloc[a]):
            halving = f", halving every {log['lr_half_life'].iloc[a]:g} epochs"
        else:
            halving = ", starting rate" if "lr_half_life" not in log else ""
        parts.append(f"{lr[a]:g} x {b - a}" + (" (--restore)" if restored else "") + halving)
    return ", then ".join(parts)


def training_seconds(log: pd.DataFrame) -> float:
    """Training time over all runs: each run's clock starts at 0, so add each run's end."""
    if "seconds" not in log:
        return float("nan")
    seconds = log["seconds"].to_numpy()
    ends = np.flatnonzero(np.concatenate([seconds[1:] < seconds[:-1], [True]]))
    return float(seconds[ends].sum())


def training_table(logs: dict) -> pd.DataFrame:
    rows = []
    for (kind, scenario, goal, trained_on), log in logs.items():
        rows.append({"policy": kind, "scenario": scenario, "goal": goal, "trained on": trained_on,
                     "epochs": int(log["epoch"].iloc[-1]),
                     "learning rate x epochs": schedule(log),
                     "batch size": ", ".join(str(int(b)) for b in pd.unique(log["batch_size"]))
                     if "batch_size" in log else "",
                     "final loss": f"{log['loss'].iloc[-1]:.4g}",
                     "training time (s)": f"{training_seconds(log):.0f}"})
    return pd.DataFrame(rows)


def intent_table(runs: list[IntentRun]) -> pd.DataFrame:
    rows = []
    for run in runs:
        target = targets.find(targets.INTENT, run.driver, run.scenario)
        row = {"scenario": run.scenario, "driver": run.driver,
               "target": target.text() if target else ""}
        if run.result is None:
            row.update({"accuracy": run.status, "95% interval": "", "episodes": ""})
            row["meets target"] = ""
        else:
            correct = int(np.sum(run.result.predictions == run.result.goals))
            accuracy, interval = rate_cells(correct, len(run.result.goals))
            row.update({"accuracy": accuracy, "95% interval": interval,
                        "episodes": len(run.result.goals)})
            row["meets target"] = ("yes" if target.met(run.result.accuracy) else "**no**") if target else ""
        rows.append(row)
    return pd.DataFrame(rows)[["scenario", "driver", "accuracy", "95% interval", "episodes",
                               "target", "meets target"]]


def confusion_table(run) -> pd.DataFrame:
    """Rows: the driver's goal; columns: the overall prediction ('none': no step scored).
    `run` is an IntentRun or a RuleResult."""
    scenario, true_goals, predictions = (
        (run.scenario, run.result.goals, run.result.predictions) if isinstance(run, IntentRun)
        else (run.scenario, run.true_goals, run.predictions))
    names = goals[scenario]
    label = lambda k: names[k] if k >= 0 else "none"  # noqa: E731
    truth = pd.Categorical([label(k) for k in true_goals], categories=names)
    columns = names + (["none"] if np.any(predictions < 0) else [])
    predicted = pd.Categorical([label(k) for k in predictions], categories=columns)
    table = pd.crosstab(truth, predicted, rownames=["goal"], colnames=["predicted"], dropna=False)
    table = table.reindex(index=names, columns=columns, fill_value=0)
    return table.reset_index().rename(columns={"goal": "driver's goal \\ predicted"})


def rule_table(results: list[RuleResult]) -> pd.DataFrame:
    early = f"knows it >= {intent.KNOWS_EARLY:g} m before"
    rows = []
    for entry in results:
        row = {"drives": entry.drives, "scenario": entry.scenario,
               "ILDIST trained on": entry.models,
               "rule": entry.rule + (" (default)" if entry.rule == "posterior" else "")}
        if entry.predictions is None:
            row.update({"accuracy": entry.status, "95% interval": "", "count": "",
                        "knows the goal: median y - iy": "", early: "", "never knows": ""})
        else:
            correct = int(np.sum(entry.predictions == entry.true_goals))
            accuracy, interval = rate_cells(correct, len(entry.true_goals))
            row.update({"accuracy": accuracy, "95% interval": interval, "count": len(entry.true_goals)})
            if entry.knowing is None:
                row.update({"knows the goal: median y - iy": "(no crossing)", early: "", "never knows": ""})
            else:
                median, share, never = intent.knowing_summary(entry.knowing)
                row.update({"knows the goal: median y - iy": median_cell(median),
                            early: f"{share:.3f}", "never knows": never})
        rows.append(row)
    return pd.DataFrame(rows).rename(columns={"count": "drives counted"})


def assistance_target(driver: str, scenario: str) -> targets.Target:
    """The bar of a shared-autonomy run: the keyboard human's lift, the expert's cost."""
    measure = targets.LIFT if driver == "human" else targets.COST
    return targets.find(measure, driver, scenario)


def assistance_table(runs: list[AssistanceRun]) -> pd.DataFrame:
    rows = []
    for run in runs:
        bar = assistance_target(run.driver, run.scenario)
        target = bar.text()
        row = {"scenario": run.scenario, "driver": run.driver, "robot's model of the human":
               "ILDIST (expert data)" if run.model == "policies" else "ILDIST (keyboard-human data)"}
        if run.result is None:
            row.update({"alone": run.status, "alone 95%": "", "assisted": "", "assisted 95%": "",
                        "change [95%]": "", "saved / lost": "", "episodes": "", "target": target,
                        "meets target": ""})
        else:
            alone, assisted = run.result.success[0], run.result.success[1]
            n = len(alone)
            a_rate, a_interval = rate_cells(int(alone.sum()), n)
            b_rate, b_interval = rate_cells(int(assisted.sum()), n)
            change, low, high = paired_difference(alone, assisted)
            meets = bar.met(change)
            row.update({"alone": a_rate, "alone 95%": a_interval, "assisted": b_rate,
                        "assisted 95%": b_interval, "change [95%]": f"{change:+.3f} [{low:+.3f}, {high:+.3f}]",
                        "saved / lost": f"{int(np.sum(~alone & assisted))} / {int(np.sum(alone & ~assisted))}",
                        "episodes": n, "target": target, "meets target": "yes" if meets else "**no**"})
        rows.append(row)
    return pd.DataFrame(rows)


# ---- beyond the handout: the benches' learning curves and DAgger --------------------------
LEARNING_CURVES = ("learning_curves.csv", "learning_curves.png", "dagger.csv", "dagger.png")
BENCH_COMMANDS = ("python -m bench.learning_curves", "python -m bench.dagger_vs_bc")


def missing_bench_files(bench_dir: str) -> list[str]:
    """The files of LEARNING_CURVES that `bench_dir` lacks."""
    return [name for name in LEARNING_CURVES if not os.path.exists(os.path.join(bench_dir, name))]


def missing_bench_line(bench_dir: str) -> str:
    """One line: which bench results are missing from `bench_dir`, and the commands that
    write them."""
    return (f"no bench results in {bench_dir}/ ({', '.join(missing_bench_files(bench_dir))} "
            f"missing): `{BENCH_COMMANDS[0]}` and `{BENCH_COMMANDS[1]}` write them")


def seeds_cell(row) -> str:
    """'0.937 (0.86-0.97)': the median over the training seeds, with their range where it
    is wider than 0.005; `row` has median, min and max."""
    if row["max"] - row["min"] <= 0.005:
        return f"{row['median']:.3f}"
    return f"{row['median']:.3f} ({row['min']:.2f}-{row['max']:.2f})"


DATA_LABELS = {"human": "keyboard human", "expert": "path tracker"}  # the benches' sources


def curves_table(curves: pd.DataFrame) -> pd.DataFrame:
    """learning_curves.csv as a row per policy, goal and data, a column per drive count."""
    curves = curves.assign(cell=curves.apply(seeds_cell, axis=1), data=curves["source"].map(DATA_LABELS))
    wide = curves.pivot_table(index=["kind", "goal", "data"], columns="drives", values="cell",
                              aggfunc="first", sort=False).reset_index()
    wide.columns = [f"{c} drives" if isinstance(c, (int, np.integer)) else c for c in wide.columns]
    return wide


def dagger_table(dagger: pd.DataFrame) -> pd.DataFrame:
    """dagger.csv as a row per curve and round (behaviour cloning: per drive count)."""
    return pd.DataFrame({
        "curve": dagger["curve"],
        "round": [f"{int(r)}" if np.isfinite(r) else "" for r in dagger["round"]],
        "drives": dagger["drives"], "labelled steps": dagger["steps"],
        "success": dagger.apply(seeds_cell, axis=1)})


def listed(items) -> str:
    """'0, 1 and 2'."""
    items = [str(item) for item in items]
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def training_seeds(table: pd.DataFrame) -> list[int]:
    """The training seeds of a bench CSV's 'seeds' column (space-separated per line)."""
    return sorted({int(seed) for text in table["seeds"] for seed in str(text).split()})


def learning_curve_tables(bench_dir: str):
    """(curves table, DAgger table, the curves' episodes and training seeds) from the CSVs
    that `python -m bench.learning_curves` and `python -m bench.dagger_vs_bc` write into
    `bench_dir`, or None where any file of LEARNING_CURVES is absent (the report reads
    them; it does not rerun the benches)."""
    if missing_bench_files(bench_dir):
        return None
    curves = pd.read_csv(os.path.join(bench_dir, "learning_curves.csv"))
    dagger = pd.read_csv(os.path.join(bench_dir, "dagger.csv"))
    setting = pd.DataFrame([{"episodes": ", ".join(str(e) for e in pd.unique(curves["episodes"])),
                             "seeds": listed(training_seeds(curves))}])
    return curves_table(curves), dagger_table(dagger), setting


def table_rows(frame: pd.DataFrame, **keys) -> list[dict]:
    """The rows of a table as {column: cell}, each cell the text the markdown table shows
    (before escaping), after the given identifying `keys`."""
    return [{**keys, **{str(column): str(value) for column, value in zip(frame.columns, row)}}
            for row in frame.itertuples(index=False)]


def results_json(args, command: str, sections: dict) -> str:
    """results.json: {section: [row, ...]} of every table of results.md, the cells as
    displayed, and the figures its prose states ('run': the command and its settings;
    'human_rates': the intersection rates of the keyboard-human sentence). Keys sorted;
    nothing in it depends on the clock."""
    s = sections
    tables = {name: table_rows(s[name]) for name in
              ("policies", "held_out", "targets_reached", "training", "experts", "humans", "summary",
               "demonstrations", "intent", "rules_simulated", "rules_recorded", "assistance",
               "human_rates")}
    tables["intent_confusion"] = [row for run, table in s["intent_confusions"]
                                  for row in table_rows(table, scenario=run.scenario, driver=run.driver)]
    tables["rules_confusion"] = [row for entry, table in s["rule_confusions"]
                                 for row in table_rows(table, drives=entry.drives, scenario=entry.scenario,
                                                       **{"ILDIST trained on": entry.models,
                                                          "rule": entry.rule})]
    if s.get("learning_curves") is not None:
        curves, rounds, setting = s["learning_curves"]
        tables["learning_curves"], tables["dagger"] = table_rows(curves), table_rows(rounds)
        tables["learning_curves_setting"] = table_rows(setting)
    tables["run"] = [{"command": command, "episodes": str(args.episodes), "seed": str(args.seed),
                      "policy dir": args.policy_dir, "data dir": args.data_dir,
                      "bench dir": args.bench_dir,
                      "held-out seeds from": str(HELD_OUT_SEED_OFFSET + args.seed),
                      "quick": "yes" if args.quick else "no"}]
    return json.dumps(tables, indent=1, sort_keys=True, ensure_ascii=False) + "\n"
