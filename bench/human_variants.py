"""The default recipe on other people: demonstrations by keyboard humans unlike ours.

    python -m bench.human_variants                       # every variant, training seed 0 (about 4 min each)
    python -m bench.human_variants --variants hesitant wanderer --seeds 0 1 2
    python -m bench.human_variants --variants brake-tapper --kinds IL --episodes 300
    python -m bench.human_variants --no-train            # collect, compare, read with the shipped networks

The course's own human drives are kept aside, and our recipe is checked on them. Where our
simulated person is not that person (`python -m bench.human_statistics` lists the rows
still off), the recipe must not depend on the difference. Each variant here is a different
person (`carlo.people.VARIANTS`: the keyboard human's traits with a few drawn from
other ranges). For each variant it collects 400 successful drives per goal with
`collect_data.py`'s rule (seed `--data-seed`), prints the keyboard human's success rate
and how many of the statistics' rows land, then runs bench.human_recipe on those files
(the default train commands, their success over `--episodes` seeded episodes, and with
`--intent` intent inference on the variant's recorded drives; the simulated human that
`--intent` also reads live is ours, unchanged, so that line says how networks trained on
another person read ours).

Before training it also reads the variant's recorded drives with the shipped Gaussian
policies (`--policy-dir`, default policies/), both rules, as `intent_inference.py
--demonstrations` does: that is how the course's drives are checked (networks trained on
our person reading another person's drives; the bar is 0.90).

One row per variant goes to the CSV (default reports/human_variants.csv): the person and
its changed traits (`person`, `traits`), the collection (`data_seed`, `drives_per_goal`),
the keyboard human's success per goal (`human_success_<goal>`), the statistics' rows
within the course's spread (`rows_within` of `rows`), the shipped networks' accuracy by
each rule and the drives read right per goal (`shipped_<rule>_accuracy`,
`shipped_<rule>_<goal>_read_right`, networks from `policy_dir`), the command that
reproduces the row, and, when it trains, bench.human_recipe's columns.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile

import pandas as pd

from carlo.files import write_atomically
from hri import intent
from hri.goal_policies import GoalPolicies
from analysis.human_statistics import drive_statistics, load_drives
from hri.parts import assignment_part
from analysis.human_variants import DRIVES, GOALS, SCENARIO, collect_variant
from carlo.people import VARIANTS, changed_traits

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CSV = "reports/human_variants.csv"


def statistics_summary(rows) -> str:
    """The statistics' verdict on a variant's drives: how many rows land, which are off."""
    off = [f"    off: {row.statistic}, {row.goal}: {row.ours_text()} (course {row.course})"
           for row in rows if not row.ok]
    return "\n".join([f"   {sum(row.ok for row in rows)} of {len(rows)} rows within the course's spread"] + off)


def shipped_reading(data_dir: str, policies) -> dict:
    """Intent inference on the variant's recorded drives with `policies` (a GoalPolicies),
    by each rule: {rule: (accuracy, {goal: drives read right}, {goal: drives})}."""
    data, drive, true_goals, files = intent.read_demonstrations(SCENARIO, data_dir)
    found = {}
    for rule in intent.RULES:
        result = intent.infer_demonstrations(SCENARIO, policies, data, drive, true_goals, files, rule,
                                             goal_posterior=assignment_part("goal_posterior"),
                                             gaussian_nll=assignment_part("gaussian_nll"))
        right = {goal: int(((true_goals == g) & (result.predictions == g)).sum()) for g, goal in enumerate(GOALS)}
        drives = {goal: int((true_goals == g).sum()) for g, goal in enumerate(GOALS)}
        found[rule] = (result.accuracy, right, drives)
    return found


def reading_lines(found: dict, name: str) -> str:
    return "\n".join(
        f"   the networks in {name} read its drives ({rule}): Accuracy = {accuracy:.4f} ("
        + ", ".join(f"{goal} {right[goal]} of {drives[goal]}" for goal in GOALS) + ")"
        for rule, (accuracy, right, drives) in found.items())


def row_command(name: str, args) -> str:
    """The command that reproduces the variant's row."""
    command = ["python -m bench.human_variants --variants", name, "--data-seed", str(args.data_seed),
               "--policy-dir", args.policy_dir]
    if args.no_train:
        command.append("--no-train")
    else:
        command += ["--seeds", *args.seeds, "--episodes", args.episodes]
        command += ["--kinds", *args.kinds] if args.kinds else []
        command += ["--intent"] if args.intent else []
    return " ".join(command)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variants", nargs="+", choices=list(VARIANTS), default=list(VARIANTS))
    parser.add_argument("--data-seed", type=int, default=0, help="collection seed (default 0)")
    parser.add_argument("--seeds", nargs="+", default=["0"], help="training seeds (default 0)")
    parser.add_argument("--kinds", nargs="+", help="policy kinds (default: every kind)")
    parser.add_argument("--episodes", default="1000", help="evaluation episodes (default 1000)")
    parser.add_argument("--intent", action="store_true", help="also read intent (bench.human_recipe --intent)")
    parser.add_argument("--policy-dir", default="policies",
                        help="the Gaussian policies that read each variant's drives (default: the shipped ones)")
    parser.add_argument("--no-train", action="store_true",
                        help="collect, compare and read only: skip bench.human_recipe")
    parser.add_argument("--csv", default=CSV, help=f"the CSV the rows go to (default {CSV})")
    args = parser.parse_args(argv)
    shipped = GoalPolicies(SCENARIO, os.path.join(ROOT, args.policy_dir))
    table = []
    for name in args.variants:
        who, traits = VARIANTS[name]
        changed = changed_traits(traits)
        print(f"\n== {name}: {who}\n   traits: {changed}", flush=True)
        with tempfile.TemporaryDirectory() as data_dir:
            rates = collect_variant(traits, data_dir, args.data_seed)
            print("   keyboard human success: " + ", ".join(f"{g} {r:.3f}" for g, r in rates.items()))
            rows = drive_statistics(load_drives(data_dir))
            print(statistics_summary(rows), flush=True)
            found = shipped_reading(data_dir, shipped)
            print(reading_lines(found, args.policy_dir), flush=True)
            row = {"person": name, "traits": repr(changed), "data_seed": args.data_seed,
                   "drives_per_goal": DRIVES, **{f"human_success_{goal}": rates[goal] for goal in GOALS},
                   "rows_within": sum(r.ok for r in rows), "rows": len(rows), "policy_dir": args.policy_dir}
            for rule, (accuracy, right, _) in found.items():
                row[f"shipped_{rule}_accuracy"] = accuracy
                row.update({f"shipped_{rule}_{goal}_read_right": right[goal] for goal in GOALS})
            row["command"] = row_command(name, args)
            if not args.no_train:
                recipe_csv = os.path.join(data_dir, "recipe.csv")
                command = [sys.executable, "-m", "bench.human_recipe", "--data-dir", data_dir,
                           "--seeds", *args.seeds, "--episodes", args.episodes, "--csv", recipe_csv]
                command += ["--kinds", *args.kinds] if args.kinds else []
                command += ["--intent"] if args.intent else []
                subprocess.run(command, check=True, cwd=ROOT)
                recipe = pd.read_csv(recipe_csv).iloc[0].to_dict()
                row.update({key: value for key, value in recipe.items()
                            if key.startswith(("success_", "worst_", "stopped_", "drifted_", "collision_", "intent_"))})
            table.append(row)
    frame = pd.DataFrame(table)
    write_atomically(args.csv, lambda path: frame.to_csv(path, index=False), suffix=".csv")
    print(f"\nwrote {args.csv}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
