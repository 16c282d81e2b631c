"""How the shipped Gaussian policies read each simulated person's intent, and how early.

    python -m bench.intent_people                          # every person, both rules (about 2 min)
    python -m bench.intent_people --people ours quick --drives 100 --csv PATH
    python -m bench.intent_people --policy-dir OTHER --csv PATH   # other networks, same drives

The people are `carlo.people`'s: the training people (`TRAINING_PEOPLE`: ours and the
variants, whose drives from seeds 100000 on are the intersection's Gaussian policies'
demonstrations, data/people) and the held-out people (`HELD_OUT`, each with a trait from a
range no training person covers; no network, default or setting was tuned on them). Each
drives `--drives` successful drives per goal by `collect_data.py`'s rule from `--data-seed`
(default 0, so none of them is a training drive; for `ours` they are the data/ files). The
networks of `--policy-dir` read every counted step with both rules, as `intent_inference.py
--demonstrations` does: the course's rule (`posterior`, the sum of P(g | o, a), the default)
and the log-likelihood rule (`loglik`).

One row per person and rule goes to the CSV (default reports/intent_people.csv): `person`,
`group` (training or held out), `traits` (those that differ from ours), `rule`,
`drives_per_goal`, `accuracy` (all goals), `accuracy_<goal>` and `read_right_<goal>` per
goal, and where the prediction settles: metres before the crossing's centre line of the first
counted step from which the running prediction stays the true goal, the median and the 10th
percentile (nine drives in ten settle at least that far before; a drive that never settles
counts as the latest, and a percentile it decides is empty), over all goals (`settle_median_m`,
`settle_p10_m`) and for left turns (`left_settle_median_m`, `left_settle_p10_m`), with
`never_settles` (drives) and the command that reproduces the row. Last, one row per rule whose
person is `lowest` (group `all`): each number column's lowest value over the people read
(`never_settles` left empty).
Seeded: the same arguments give the same CSV.
"""
from __future__ import annotations

import argparse
import os

import numpy as np

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")  # keep TensorFlow's start-up chatter out

import pandas as pd  # noqa: E402

from analysis.human_variants import GOALS, SCENARIO  # noqa: E402
from analysis.intent_reading import (Person, add_reading_arguments, collect_person,  # noqa: E402
                                     reading, settle_metres)
from carlo.files import write_atomically  # noqa: E402
from carlo.people import HELD_OUT, TRAINING_PEOPLE, changed_traits  # noqa: E402
from hri.goal_policies import GoalPolicies  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CSV = "reports/intent_people.csv"
LOWEST = "lowest"  # the summary rows' person
PEOPLE = {**{name: ("training", traits) for name, traits in TRAINING_PEOPLE.items()},
          **{name: ("held out", variant.traits) for name, variant in HELD_OUT.items()}}


def settles(metres: np.ndarray) -> tuple[float, float]:
    """(median, 10th percentile) of metres before the crossing; NaN where drives that never
    settle (-inf) decide it."""
    with np.errstate(invalid="ignore"):
        median, p10 = np.median(metres), np.percentile(metres, 10)
    return tuple(float(v) if np.isfinite(v) else float("nan") for v in (median, p10))


def person_rows(name: str, person: Person, group: str, traits, args) -> list[dict]:
    rows = []
    for rule, (steps, predictions) in reading(person).items():
        metres = settle_metres(person, steps)
        left = person.goals == GOALS.index("left")
        row = {"person": name, "group": group, "traits": str(changed_traits(traits)),
               "rule": rule, "drives_per_goal": args.drives,
               "accuracy": float(np.mean(predictions == person.goals))}
        for g, goal in enumerate(GOALS):
            mine = person.goals == g
            row[f"accuracy_{goal}"] = float(np.mean(predictions[mine] == g))
            row[f"read_right_{goal}"] = int(np.sum(predictions[mine] == g))
        row["settle_median_m"], row["settle_p10_m"] = settles(metres)
        row["left_settle_median_m"], row["left_settle_p10_m"] = settles(metres[left])
        row["never_settles"] = int(np.sum(np.isinf(metres)))
        row["policy_dir"] = args.policy_dir
        row["command"] = (f"python -m bench.intent_people --people {name} --drives {args.drives} "
                          f"--data-seed {args.data_seed} --policy-dir {args.policy_dir}")
        rows.append(row)
    return rows


def lowest_rows(rows: list[dict], args) -> list[dict]:
    """One row per rule, person LOWEST: each column's lowest value over the people read (each
    from its own person), for the documents' "every person at least"."""
    found = []
    for rule in dict.fromkeys(row["rule"] for row in rows):
        mine = pd.DataFrame([row for row in rows if row["rule"] == rule])
        numbers = mine.select_dtypes("number").min(skipna=False).to_dict()
        numbers.pop("never_settles")  # a count of misses: its lowest says nothing
        found.append({**{column: "" for column in mine.columns}, **numbers, "person": LOWEST,
                      "group": "all", "rule": rule, "policy_dir": args.policy_dir,
                      "command": f"python -m bench.intent_people --drives {args.drives} --data-seed "
                                 f"{args.data_seed} --policy-dir {args.policy_dir}"})
    return found


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_reading_arguments(parser, PEOPLE, "--people")
    parser.add_argument("--csv", default=CSV, help=f"where the rows go (default {CSV})")
    args = parser.parse_args(argv)

    policies = GoalPolicies(SCENARIO, os.path.join(ROOT, args.policy_dir))
    rows = []
    print(f"The networks of {args.policy_dir} read {args.drives} drives per goal: accuracy, drives "
          "read right left/straight/right, median metres before the crossing where the "
          "prediction settles (all goals; left turns)")
    for name in args.people:
        group, traits = PEOPLE[name]
        drives, drive, goals, drawn = collect_person(traits, args.drives, args.data_seed)
        person = Person(name, drives, drive, goals, drawn, policies)
        found = person_rows(name, person, group, traits, args)
        rows += found
        print(f"  {name:17s} {group:9s} " + "; ".join(
            f"{r['rule']} {r['accuracy']:.3f} ({r['read_right_left']}/{r['read_right_straight']}/"
            f"{r['read_right_right']}), settles {r['settle_median_m']:.2f}; {r['left_settle_median_m']:.2f} m"
            for r in found), flush=True)
    rows += lowest_rows(rows, args)
    frame = pd.DataFrame(rows)
    write_atomically(args.csv, lambda path: frame.to_csv(path, index=False, float_format="%.6g"),
                     suffix=".csv")
    print(f"wrote {args.csv} ({len(frame)} rows)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
