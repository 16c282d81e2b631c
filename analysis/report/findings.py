"""The learning-curve and DAgger benches' findings files, rendered from their CSVs alone:
`python -m bench.learning_curves` writes learning_curves.md beside learning_curves.csv, and
`python -m bench.dagger_vs_bc` writes dagger.md beside dagger.csv (each with `--replot`
writes its file again from the CSV, without training)."""
from __future__ import annotations

import numpy as np
import pandas as pd

from hri import targets
from analysis.report.tables import (DATA_LABELS, curves_table, listed, markdown_table, seeds_cell,
                               training_seeds)

SPREAD = 0.1  # seeds this far apart or more: the training seed matters as much as the data
DROP = 0.02  # a median this much below the previous drive count's: more drives did worse
CLOSE = 0.01  # CoIL within this of IL's median counts as level with it


def bar() -> float:
    """The success a policy must reach on N drives: the bar of the default recipe on
    another person's drives (hri.targets)."""
    return targets.find(targets.SUCCESS, "IL", "intersection", targets.OTHER_PERSON).bar


def first_reaching(values, level: float) -> int | None:
    """The index of the first value at or above `level`, or None."""
    above = np.flatnonzero(np.asarray(values, dtype=float) >= level)
    return int(above[0]) if len(above) else None


def stays_from(values, level: float) -> int | None:
    """The index from which every value is at or above `level`, or None where the last is
    below it."""
    below = np.flatnonzero(np.asarray(values, dtype=float) < level)
    first = below[-1] + 1 if len(below) else 0
    return int(first) if first < len(values) else None


def _rate(value: float) -> str:
    return f"{value:.3f}"


def _label(kind: str, goal: str, source: str) -> str:
    return f"{kind} {goal} on the {DATA_LABELS[source]}'s drives"


# ---- learning_curves.md ------------------------------------------------------------------
def learning_curves_markdown(curves: pd.DataFrame) -> str:
    """learning_curves.md from learning_curves.csv (a line per source, policy, goal and
    number of drives: median, min and max over the training seeds)."""
    level = bar()
    drives = sorted(int(n) for n in pd.unique(curves["drives"]))
    groups = [(key, points.sort_values("drives")) for key, points in
              curves.groupby(["kind", "goal", "source"], sort=False)]
    episodes = listed(pd.unique(curves["episodes"]))
    lines = [
        "# How much demonstration is enough",
        "",
        "Written by `python -m bench.learning_curves` from `learning_curves.csv` beside it; "
        "`python -m bench.learning_curves --replot` writes it and the figure again from the CSV, "
        "without training. Do not edit it by hand.",
        "",
        "Each point is the policy's own train script with its default recipe on the first N "
        "drives of each goal's file (`python train_il.py --scenario intersection --goal G "
        "--drives N --seed S`, the same for `train_ildist.py`, and `train_coil.py` on N drives "
        f"of every goal at once), scored over {episodes} seeded episodes per goal. A cell is the "
        f"median over training seeds {listed(training_seeds(curves))}, with the worst and the "
        "best seed in brackets where they are more than 0.005 apart. 'keyboard human' is the "
        "simulated keyboard human's drives (`data/`), 'path tracker' the path tracker's "
        "(`data/expert/`); CoIL's rows are per commanded goal.",
        "",
        "![learning_curves.png](learning_curves.png)",
        "",
        markdown_table(curves_table(curves)),
        "",
        "## Findings",
        "",
        f"The bar is {level:.2f}, what the default recipe must reach on another person's drives.",
        "",
        "| policy | goal | data | median >= bar from | every seed >= bar from |",
        "|---|---|---|---|---|",
    ]
    for (kind, goal, source), points in groups:
        cells = []
        for column in ("median", "min"):
            k = stays_from(points[column], level)
            cells.append(f"{int(points['drives'].iloc[k])} drives" if k is not None
                         else f"not within {int(points['drives'].max())}")
        lines.append(f"| {kind} | {goal} | {DATA_LABELS[source]} | {cells[0]} | {cells[1]} |")
    lines.append("")

    every = [n for n in drives if all(stays_from(points["median"], level) is not None
                                      and points["drives"].iloc[stays_from(points["median"], level)] <= n
                                      for _, points in groups)]
    every_seed = [n for n in drives if all(stays_from(points["min"], level) is not None
                                           and points["drives"].iloc[stays_from(points["min"], level)] <= n
                                           for _, points in groups)]
    lines.append("- **Enough drives.** " + (
        f"Every median is at or above {level:.2f} from {every[0]} drives per goal on"
        if every else f"Some median is below {level:.2f} at {drives[-1]} drives") + "; " + (
        f"every seed from {every_seed[0]} drives on." if every_seed
        else f"some seed is below it at {drives[-1]} drives."))

    spread = []
    for n in drives:
        at = curves[curves["drives"] == n]
        spread.append(f"{int(np.sum(at['max'] - at['min'] >= SPREAD - 1e-9))} of {len(at)} at {n}")
    widest = curves.loc[(curves["max"] - curves["min"]).idxmax()]
    lines.append(f"- **Seeds.** The worst and the best seed are {SPREAD:g} or more apart in "
                 f"{listed(spread)} drives; the widest is "
                 f"{_label(widest['kind'], widest['goal'], widest['source'])} at "
                 f"{int(widest['drives'])} drives, {seeds_cell(widest)}.")

    drops = []
    for (kind, goal, source), points in groups:
        median, counts = points["median"].to_numpy(), points["drives"].to_numpy()
        for k in np.flatnonzero(median[1:] < median[:-1] - DROP):
            drops.append(f"{_label(kind, goal, source)} {_rate(median[k])} at {counts[k]} and "
                         f"{_rate(median[k + 1])} at {counts[k + 1]}")
    lines.append("- **More drives do not always help.** " + (
        f"A median falls by more than {DROP:g} from one drive count to the next in "
        f"{len(drops)} places: " + "; ".join(drops) + "." if drops
        else f"No median falls by more than {DROP:g} from one drive count to the next."))

    wide = curves.pivot_table(index=["kind", "goal", "drives"], columns="source", values="median")
    if {"human", "expert"} <= set(wide.columns):
        parts = []
        for n in drives:
            at = wide.xs(n, level="drives")
            tracker = int(np.sum(at["expert"] > at["human"] + CLOSE))
            human = int(np.sum(at["human"] > at["expert"] + CLOSE))
            parts.append(f"{tracker} / {human} at {n}")
        lines.append(f"- **Whose drives.** Of the {len(at)} policy-goal pairs, how many have the "
                     f"higher median (by more than {CLOSE:g}) on the path tracker's drives / on the "
                     f"keyboard human's: {listed(parts)} drives.")

    medians = curves.set_index(["source", "kind", "goal", "drives"])["median"]
    if {"CoIL", "IL"} <= set(curves["kind"]):
        level_from = None
        for n in reversed(drives):
            pairs = [(medians[s, "CoIL", g, n], medians[s, "IL", g, n])
                     for s, _, g, m in medians.index if m == n and (s, "IL", g, n) in medians
                     and (s, "CoIL", g, n) in medians]
            if pairs and all(coil >= il - CLOSE for coil, il in pairs):
                level_from = n
            else:
                break
        lines.append("- **CoIL against IL.** " + (
            f"From {level_from} drives per goal on, every CoIL median is within {CLOSE:g} of IL's "
            "on the same goal and data, or above it." if level_from is not None else
            f"At {drives[-1]} drives some CoIL median is more than {CLOSE:g} below IL's."))

    largest = curves[curves["drives"] == drives[-1]]
    times = [f"{kind} {largest[largest['kind'] == kind]['train_seconds'].median():.0f} s"
             for kind in pd.unique(largest["kind"])]
    lines.append(f"- **Training time.** At {drives[-1]} drives per goal a run trains for "
                 f"{listed(times)} (the median; one TensorFlow thread each).")
    return "\n".join(lines) + "\n"


# ---- dagger.md ---------------------------------------------------------------------------
def dagger_summary(table: pd.DataFrame, level: float) -> list[tuple[str, str, str]]:
    """Per curve of dagger.csv: (curve, where its median first reaches `level`, from which
    drives on every seed stays at or above it), as the bench prints them."""
    rows = []
    for curve, points in table.groupby("curve", sort=False):
        k = first_reaching(points["median"], level)
        if k is None:
            where = f"not within {int(points['drives'].max())} drives"
        else:
            where = f"{int(points['drives'].iloc[k])} drives"
            if curve.startswith("DAgger"):
                where += f", round {int(points['round'].iloc[k])}"
            where += f" ({int(points['steps'].iloc[k])} steps)"
        k = stays_from(points["min"], level)
        stays = ("none of the drives measured" if k is None else
                 f"{int(points['drives'].iloc[k])} drives"
                 + (f" (round {int(points['round'].iloc[k])})" if curve.startswith("DAgger") else ""))
        rows.append((curve, where, stays))
    return rows


def dagger_markdown(table: pd.DataFrame) -> str:
    """dagger.md from dagger.csv (a line per curve and round: labelled steps, drives, each
    seed's success, median, min and max)."""
    level = bar()
    seeds = sorted({len(str(x).split()) for x in table["success"]})[-1]
    goal = f" {table['goal'].iloc[0]}" if "goal" in table else ""
    episodes = f" over {table['episodes'].iloc[0]} seeded episodes" if "episodes" in table else ""
    lines = [
        "# DAgger against behaviour cloning",
        "",
        "Written by `python -m bench.dagger_vs_bc` from `dagger.csv` beside it; `python -m "
        "bench.dagger_vs_bc --replot` writes it and the figure again from the CSV, without "
        "training. Do not edit it by hand.",
        "",
        f"`train_dagger.py` (intersection{goal}) starts from the keyboard human's first drives and "
        "trains train_il.py's policy on them (round 0: behaviour cloning). Each round rolls the "
        "policy out, takes the path tracker's action instead of the policy's with probability "
        "beta, lets the path tracker label every visited state with its noise-free action, "
        "adds those states and trains train_il.py's network again from scratch on all of it. "
        "Behaviour cloning (IL) learns from the first M drives of the keyboard human's and of "
        "the path tracker's files, M the fewest drives with at least as many steps as a DAgger "
        f"round had. Each rate is the success{episodes}: the median over {seeds} training seeds "
        "and the worst seed. DAgger's drives are the human drives plus those whose states the "
        "expert labelled; its steps are every labelled row.",
        "",
        "![dagger.png](dagger.png)",
        "",
        f"| curve | median reaches {level:.2f} at | every seed at or above {level:.2f} from |",
        "|---|---|---|",
    ]
    lines += [f"| {curve} | {where} | {stays} |" for curve, where, stays in dagger_summary(table, level)]
    lines.append("")
    cloned = table[table["curve"].str.startswith("behaviour cloning")]
    human = cloned[cloned["curve"].str.contains("human")].sort_values("steps")
    for curve, points in table[table["curve"].str.startswith("DAgger")].groupby("curve", sort=False):
        lines += [f"{curve}, round by round, and behaviour cloning on the keyboard human's drives "
                  "with as many steps:", "",
                  "| round | beta | drives | steps | median | worst seed | cloning: drives | "
                  "median | worst seed |", "|---|---|---|---|---|---|---|---|---|"]
        for _, p in points.iterrows():
            match = human[human["steps"] >= p["steps"]]
            bc = (f"{int(match['drives'].iloc[0])} | {_rate(match['median'].iloc[0])} | "
                  f"{_rate(match['min'].iloc[0])}" if len(match) else " | | ")
            lines.append(f"| {int(p['round'])} | {p['beta']:g} | {int(p['drives'])} | {int(p['steps'])} | "
                         f"{_rate(p['median'])} | {_rate(p['min'])} | {bc} |")
        lines.append("")
    lines.append("## Findings")
    lines.append("")
    for curve, points in cloned.groupby("curve", sort=False):
        points = points.sort_values("drives")
        name = curve[0].upper() + curve[1:]
        sizes = f"{int(points['drives'].min())} to {int(points['drives'].max())} drives"
        if points["min"].nunique() == 1 and points["median"].nunique() == 1:
            lines.append(f"- **{name}:** every seed {_rate(points['min'].iloc[0])} at every size "
                         f"measured ({sizes}).")
            continue
        falls = int(np.sum(np.diff(points["median"].to_numpy()) < 0))
        lines.append(f"- **{name}:** the median falls {falls} times from one size to the next "
                     f"over {sizes}: " + ", ".join(
                         f"{_rate(m)} at {int(d)}" for m, d in zip(points["median"], points["drives"])) + ".")
    for curve, points in table[table["curve"].str.startswith("DAgger")].groupby("curve", sort=False):
        k = stays_from(points["min"], level)
        start = points.iloc[0]
        matched = human[human["steps"] >= points["steps"].iloc[k]] if k is not None else human.iloc[:0]
        then = (f"; cloning the keyboard human's first {int(matched['drives'].iloc[0])} drives (as many "
                f"steps) gives {seeds_cell(matched.iloc[0])}" if len(matched) else "")
        lines.append(f"- **{curve}:** round 0 (cloning) gives {seeds_cell(start)}; " + (
            f"every seed is at or above {level:.2f} from round {int(points['round'].iloc[k])} "
            f"({int(points['drives'].iloc[k])} drives){then}." if k is not None
            else f"some seed is below {level:.2f} after the last round."))
    return "\n".join(lines) + "\n"
