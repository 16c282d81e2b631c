"""Problem 4(iii)'s 15 drives, five per direction, by the simulated person: how many
intent inference reads right.

    python -m bench.fifteen_drives [--csv reports/fifteen_drives.csv]

For each goal it runs `python intent_inference.py --scenario intersection --driver human
--goal G --episodes 5` (the script's own headless run, in this process) and writes a row
per goal, then one for all 15: the goal, the drives, those whose predicted goal is the
driver's (`read right`), and the command. The driver is `carlo.drivers`' simulated
keyboard human, not a person.
"""
from __future__ import annotations

import argparse
import csv
import os
import sys

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")

import numpy as np  # noqa: E402

from carlo.files import write_atomically  # noqa: E402
from hri.intent import run_simulated_drives  # noqa: E402
from hri.parts import assignment_part  # noqa: E402
from utils import goals  # noqa: E402

CSV = "reports/fifteen_drives.csv"
SCENARIO, DRIVES = "intersection", 5
DRIVER, SEED, POLICY_DIR, RULE = "human", 0, "policies", "posterior"  # the command's defaults


def command(goal: str) -> str:
    return (f"python intent_inference.py --scenario {SCENARIO} --driver {DRIVER} --goal {goal} "
            f"--episodes {DRIVES}")


def rows() -> list[dict]:
    found = []
    for goal in goals[SCENARIO]:
        result, _ = run_simulated_drives(SCENARIO, DRIVER, DRIVES, SEED, goal, POLICY_DIR, RULE,
                                         assignment_part("goal_posterior", "intent_inference.py"))
        found.append({"goal": goal, "drives": len(result.goals),
                      "read right": int(np.sum(result.predictions == result.goals)),
                      "command": command(goal)})
    found.append({"goal": "all", "drives": sum(row["drives"] for row in found),
                  "read right": sum(row["read right"] for row in found),
                  "command": command("G") + " (G: " + ", ".join(goals[SCENARIO]) + ")"})
    return found


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--csv", default=CSV, help=f"the CSV the rows go to (default {CSV})")
    args = parser.parse_args(argv)
    table = rows()

    def write(path):
        with open(path, "w", encoding="utf-8", newline="") as file:
            writer = csv.DictWriter(file, fieldnames=list(table[0]))
            writer.writeheader()
            writer.writerows(table)
    write_atomically(args.csv, write, suffix=".csv")
    for row in table:
        print(f"{row['goal']:8s} {row['read right']} of {row['drives']} read right")
    print(f"wrote {args.csv}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
