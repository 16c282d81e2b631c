"""How the default training recipe does on a folder of intersection demonstrations.

    python -m bench.human_recipe                         # data/, seeds 0 1 2, IL ILDIST CoIL
    python -m bench.human_recipe --data-dir data/expert --seeds 0 --kinds IL
    python -m bench.human_recipe --episodes 300 --extra "--labels recorded"
    python -m bench.human_recipe --kinds ILDIST --goals straight --without shift
    python -m bench.human_recipe --kinds ILDIST --intent --extra "--min-std 0.02"
    python -m bench.human_recipe --ablation --seeds 0 --kinds IL ILDIST --episodes 500   # reports/human_recipe.csv

For each training seed it runs the real default train commands (`train_il.py`,
`train_ildist.py`, `train_coil.py`, with `--data-dir` and `--seed`, plus `--without` and
`--extra`), their default epochs without the driving check (`--no-drive-check`: every
recipe trains as long), into a temporary folder, then rolls each policy out over
`--episodes` seeded episodes (seeds 0 ..) and prints its success rate with how the others
ended: a collision, a time-out standing still (the car moved less than 1 m in its last
2 s: "stopped"), or another time-out (it drove past its target: "drifted"). The last
lines give, per policy and goal, the median and the range over the seeds. Training seconds are the scripts' own.

`--without PART ...` leaves parts of the recipe out (the train scripts' `--without`, PARTS
of `hri.demonstrations`). `--ablation` runs the full recipe and then the recipe without
each part in turn, and writes one row per variant to `--csv` (default
reports/human_recipe.csv): the variant, the part left out, the command that reproduces
its row, the data, seeds and episodes, and per policy and goal the success rate (median
over the seeds, `success_<kind>_<goal>`, and the worst seed, `worst_...`) and the shares
that stopped, drifted and collided (medians, `stopped_...`, `drifted_...`,
`collision_...`); with `--intent` also `intent_...`. `--csv PATH` writes that row for any
run.

`--intent` (with ILDIST on all three goals) also reads intent with each seed's three
Gaussian policies, as intent_inference.py does: the simulated keyboard human over
`--episodes` episodes (seeds 0 ..) under both rules, the scripted expert, the recorded
drives of --data-dir, and a driver who holds Up from the first step through the crossing
(HOLD_UP_EPISODES episodes, as tests/test_keyboard_wait.py does at the keyboard): how many of
those the course's rule reads as straight.
"""
from __future__ import annotations

import argparse
import os
import re
import shlex
import subprocess
import sys
import tempfile

import numpy as np

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")

import carlo  # noqa: E402
from carlo.drivers import make_driver  # noqa: E402
from carlo.files import write_atomically  # noqa: E402
from carlo.scenarios.base import KEYBOARD_THROTTLE_LIMIT  # noqa: E402
from hri import evaluation, intent, policy_files  # noqa: E402
from hri.demonstrations import PARTS  # noqa: E402
from hri.goal_policies import GoalPolicies, plan_episodes  # noqa: E402
from hri.parts import assignment_part  # noqa: E402
from utils import goals  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CSV = "reports/human_recipe.csv"

SCENARIO = "intersection"
STANDING_STEPS, STANDING_DISTANCE = 20, 1.0  # a time-out this still at its end "stopped"
SAVED = re.compile(r"saved .* (\d+\.\d) s of training")
HOLD_UP_EPISODES = 3
HELD_UP = np.array([0.0, KEYBOARD_THROTTLE_LIMIT])  # no steering key, Up held


def train(kind: str, goal: str, data_dir: str, policy_dir: str, seed: int, extra: list[str]) -> float:
    """Run the default train command; its training seconds."""
    command = [sys.executable, os.path.join(ROOT, policy_files.TRAIN_SCRIPTS[kind]),
               "--scenario", SCENARIO, "--data-dir", data_dir, "--policy-dir", policy_dir,
               "--seed", str(seed), "--no-drive-check", *extra]  # recipes compared at one schedule
    if kind != "CoIL":
        command += ["--goal", goal]
    result = subprocess.run(command, capture_output=True, text=True, cwd=ROOT)
    if result.returncode != 0:
        sys.exit(f"{' '.join(command)} failed:\n{result.stderr[-2000:]}")
    found = SAVED.search(result.stdout)
    return float(found.group(1)) if found else float("nan")


def score(kind: str, goal: str, policy_dir: str, episodes: int) -> dict:
    model = policy_files.load_policy(policy_files.policy_path(policy_dir, SCENARIO, goal, kind))
    act = {"IL": lambda: evaluation.il_act(model, SCENARIO),
           "ILDIST": lambda: evaluation.ildist_act(model, SCENARIO),
           "CoIL": lambda: evaluation.coil_act(model, SCENARIO, goals[SCENARIO].index(goal))}[kind]()
    result = evaluation.rollout(SCENARIO, goal, act, episodes, 0, record=True)
    timed_out = ~result.success & ~result.collision
    still = np.array([np.hypot(*(path[-1, :2] - path[-1 - min(STANDING_STEPS, len(path) - 1), :2]))
                      < STANDING_DISTANCE for path in result.trajectories])
    return {"success": result.success_rate, "collision": float(result.collision.mean()),
            "stopped": float(np.mean(timed_out & still)), "drifted": float(np.mean(timed_out & ~still))}


def held_up_straight(policies: GoalPolicies, episodes: int = HOLD_UP_EPISODES) -> int:
    """In how many of `episodes` drives (seeds 0 ..) holding Up from the first step the
    course's rule predicts straight."""
    env = carlo.CarloVectorEnv(SCENARIO, episodes, goal=["straight"] * episodes)
    obs, _ = env.reset(seed=list(range(episodes)))
    held = np.tile(HELD_UP, (episodes, 1))
    running, posterior, counted = np.ones(episodes, dtype=bool), [], []
    while running.any():
        means, covariances = policies.gaussians(obs)
        posterior.append(assignment_part("goal_posterior")(held, means, covariances))
        counted.append(running & intent.scored_steps(SCENARIO, obs))
        obs, _, terminated, truncated, _ = env.step(held)
        running &= ~(terminated | truncated)
    steps = len(counted)
    _, predictions = intent.drive_scores(np.concatenate(posterior), np.tile(np.arange(episodes), steps),
                                         np.concatenate(counted), episodes)
    return int(np.sum(predictions == goals[SCENARIO].index("straight")))


def intent_accuracies(policy_dir: str, data_dir: str, episodes: int) -> dict:
    """What intent inference makes of the drivers with the three ILDIST policies."""
    policies = GoalPolicies(SCENARIO, policy_dir)
    found = {}
    for driver in ("human", "expert"):
        plan = plan_episodes(SCENARIO, episodes, 0)
        result = intent.run_intent_inference(SCENARIO, make_driver(driver, SCENARIO, plan.goals, plan.driver_rng),
                                             policies, plan.goals, plan.seeds,
                                             goal_posterior=assignment_part("goal_posterior"),
                                             gaussian_nll=assignment_part("gaussian_nll"))
        found[driver] = result.accuracy
        if driver == "human":  # the other rule on the same steps
            found["human loglik"] = float(np.mean(result.predictions_by("loglik") == result.goals))
    data, drive, true_goals, files = intent.read_demonstrations(SCENARIO, data_dir)
    for rule in intent.RULES:
        found[f"recorded {rule}"] = intent.infer_demonstrations(SCENARIO, policies, data, drive, true_goals,
                                                                files, rule,
                                                                goal_posterior=assignment_part("goal_posterior"),
                                                                gaussian_nll=assignment_part("gaussian_nll")).accuracy
    found["hold Up straight"] = held_up_straight(policies)
    return found


def run_recipe(args, without: tuple) -> tuple[dict, dict]:
    """Train and score every seed's policies with `without` left out; (rates, intents):
    {(kind, goal): [the outcome of each seed]} and {name: [each seed's value]}."""
    data_dir = os.path.abspath(args.data_dir)
    extra = args.extra.split() + (["--without", *without] if without else [])
    rates, intents = {}, {}
    for seed in args.seeds:
        with tempfile.TemporaryDirectory() as policy_dir:
            for kind in args.kinds:
                seconds = []
                for goal in (["all"] if kind == "CoIL" else args.goals):
                    seconds.append(train(kind, goal, data_dir, policy_dir, seed, extra))
                for goal in args.goals:
                    outcome = score(kind, goal, policy_dir, args.episodes)
                    rates.setdefault((kind, goal), []).append(outcome)
                    print(f"seed {seed} {kind:6s} {goal:8s} success {outcome['success']:.3f}  "
                          f"collision {outcome['collision']:.3f}  stopped {outcome['stopped']:.3f}  "
                          f"drifted {outcome['drifted']:.3f}", flush=True)
                print(f"seed {seed} {kind:6s} trained in {', '.join(f'{s:.0f}' for s in seconds)} s",
                      flush=True)
            if args.intent:
                found = intent_accuracies(policy_dir, data_dir, args.episodes)
                for name, value in found.items():
                    intents.setdefault(name, []).append(value)
                print(f"seed {seed} intent: " + ", ".join(f"{name} {value:.3f}" if name != "hold Up straight"
                                                          else f"{name} {value} of {HOLD_UP_EPISODES}"
                                                          for name, value in found.items()), flush=True)
    return rates, intents


def print_summary(args, rates: dict, intents: dict):
    print(f"\n{args.data_dir}, {args.episodes} episodes, training seeds {args.seeds}:")
    for (kind, goal), outcomes in rates.items():
        values = [outcome["success"] for outcome in outcomes]
        print(f"{kind:6s} {goal:8s} median {np.median(values):.3f} (range {min(values):.3f} .. "
              f"{max(values):.3f})")
    for name, values in intents.items():
        print(f"intent {name:18s} median {np.median(values):.3f} (range {min(values):.3f} .. {max(values):.3f})")


def row_command(args, without: tuple) -> str:
    """The command that reproduces one variant's row."""
    command = ["python", "-m", "bench.human_recipe", "--data-dir", args.data_dir,
               "--seeds", *map(str, args.seeds), "--kinds", *args.kinds, "--goals", *args.goals,
               "--episodes", str(args.episodes)]
    command += ["--without", *without] if without else []
    command += ["--extra", args.extra] if args.extra else []
    command += ["--intent"] if args.intent else []
    return shlex.join(command)


def findings_row(args, without: tuple, rates: dict, intents: dict) -> dict:
    row = {"variant": "without " + " ".join(without) if without else "full recipe",
           "without": " ".join(without), "command": row_command(args, without),
           "data_dir": args.data_dir, "seeds": " ".join(map(str, args.seeds)), "episodes": args.episodes}
    for (kind, goal), outcomes in rates.items():
        success = [outcome["success"] for outcome in outcomes]
        row[f"success_{kind}_{goal}"] = float(np.median(success))
        row[f"worst_{kind}_{goal}"] = float(min(success))
        for ending in ("stopped", "drifted", "collision"):
            row[f"{ending}_{kind}_{goal}"] = float(np.median([outcome[ending] for outcome in outcomes]))
    for name, values in intents.items():
        row["intent_" + name.replace(" ", "_")] = float(np.median(values))
    return row


def write_rows(path: str, rows: list[dict]):
    import pandas as pd
    frame = pd.DataFrame(rows)
    write_atomically(path, lambda temporary: frame.to_csv(temporary, index=False), suffix=".csv")
    print(f"wrote {path}", flush=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data-dir", default="data", help="the demonstrations (default data)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="training seeds")
    parser.add_argument("--kinds", nargs="+", choices=policy_files.POLICY_KINDS,
                        default=list(policy_files.POLICY_KINDS))
    parser.add_argument("--goals", nargs="+", choices=goals[SCENARIO], default=list(goals[SCENARIO]),
                        help="the goals to train and score (CoIL always trains on all)")
    parser.add_argument("--episodes", type=int, default=1000, help="evaluation episodes")
    parser.add_argument("--without", nargs="+", default=[], choices=PARTS, metavar="PART",
                        help=f"parts of the recipe to leave out ({', '.join(PARTS)})")
    parser.add_argument("--ablation", action="store_true",
                        help="the full recipe, then without each part in turn; rows to --csv")
    parser.add_argument("--csv", help=f"write the findings rows to this CSV (with --ablation default {CSV})")
    parser.add_argument("--extra", default="", help="more flags for every train command")
    parser.add_argument("--intent", action="store_true",
                        help="also read intent with each seed's ILDIST policies (needs ILDIST and all goals)")
    args = parser.parse_args(argv)
    if args.intent and ("ILDIST" not in args.kinds or len(args.goals) < len(goals[SCENARIO])):
        parser.error("argument --intent: needs --kinds ILDIST and every goal")
    if args.ablation and args.without:
        parser.error("argument --without: --ablation leaves out each part in turn")
    variants = [()] + [(part,) for part in PARTS] if args.ablation else [tuple(args.without)]
    csv = args.csv or (CSV if args.ablation else None)
    rows = []
    for without in variants:
        if args.ablation:
            print(f"\n== {'without ' + without[0] if without else 'full recipe'}", flush=True)
        rates, intents = run_recipe(args, without)
        print_summary(args, rates, intents)
        rows.append(findings_row(args, without, rates, intents))
        if csv:
            write_rows(csv, rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
