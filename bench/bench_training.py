"""How long the default training commands take, and how well their policies drive
(issue 4, item 6: at most 60 s for IL and 120 s for ILDIST and CoIL, TensorFlow's import
included, on a 2-core CPU).

    python -m bench.bench_training [--only IL] [--episodes 1000] [--policy-dir DIR]

For each policy the course ships it runs the plain command, e.g. `python train_il.py
--scenario intersection --goal left` (default --epochs and --lr), as a subprocess from
the repository root, and times it from start to exit. The policies go to a temporary
folder unless --policy-dir names one (`--policy-dir policies` remakes the shipped set).
With --episodes > 0 each new policy then drives that many seeded episodes (seeds
0..episodes-1) through the batched rollout of the test scripts, and the success rate is
printed beside the time. A bare `python -c "import tensorflow"` is timed first, for scale.
"""
import argparse
import os
import subprocess
import sys
import tempfile
import time

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

import pandas as pd  # noqa: E402

from hri import policy_files  # noqa: E402
from utils import goals  # noqa: E402

# The policies issue 4 ships, with their targets (item 5) and time budgets (item 6).
SHIPPED = [("IL", "intersection", goal) for goal in ("left", "straight", "right", "all")] + \
          [("ILDIST", "intersection", goal) for goal in ("left", "straight", "right")] + \
          [("ILDIST", "lanechange", goal) for goal in ("left", "right")] + \
          [("ILDIST", "circularroad", goal) for goal in ("inner", "outer")] + \
          [("CoIL", "intersection", "all")]
BUDGET_SECONDS = {"IL": 60, "ILDIST": 120, "CoIL": 120}


def target(kind, scenario, goal):
    if kind == "IL":
        return 0.90 if goal == "all" else 0.98
    if kind == "ILDIST":
        return 0.99 if scenario == "lanechange" else 0.95
    return 0.98


def timed(command):
    env = dict(os.environ, TF_CPP_MIN_LOG_LEVEL="3")
    start = time.perf_counter()
    result = subprocess.run(command, cwd=REPO, env=env, capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if result.returncode != 0:
        sys.exit(f"{' '.join(command)} failed:\n{result.stderr}")
    return seconds


def success_rates(kind, scenario, goal, policy_dir, episodes):
    """[(goal evaluated, success rate)]: CoIL is scored once per command."""
    from hri import evaluation

    model = policy_files.load_policy(policy_files.policy_path(policy_dir, scenario, goal, kind))
    if kind == "CoIL":
        return [(g, evaluation.rollout(scenario, g, evaluation.coil_act(model, scenario, k),
                                       episodes, seed=0).success_rate)
                for k, g in enumerate(goals[scenario])]
    act = evaluation.il_act(model, scenario) if kind == "IL" else evaluation.ildist_act(model, scenario)
    result = evaluation.rollout(scenario, goal, act, episodes, seed=0)
    rates = [(goal, result.success_rate)]
    if goal == "all":  # which targets the single policy reaches (Problem 3(i))
        reached = [f"{name} {int((result.reached_goal == k).sum())}" for k, name in enumerate(goals[scenario])]
        rates[0] = (f"all (reached: {', '.join(reached)})", result.success_rate)
    return rates


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", choices=policy_files.POLICY_KINDS, help="time one kind of policy only")
    parser.add_argument("--episodes", type=int, default=0,
                        help="score each new policy over this many seeded episodes (default 0: no scoring)")
    parser.add_argument("--policy-dir", default=None,
                        help="where the policies go (default: a temporary folder)")
    args = parser.parse_args()
    policy_dir = args.policy_dir or tempfile.mkdtemp(prefix="bench_training_")
    print(f"import tensorflow: {timed([sys.executable, '-c', 'import tensorflow']):.1f} s; "
          f"{os.cpu_count()} CPUs; policies in {policy_dir}")
    print(f"{'command':<64} {'seconds':>7} {'budget':>6} {'epochs':>6} {'loss':>9}  success (target)")
    for kind, scenario, goal in SHIPPED:
        if args.only and kind != args.only:
            continue
        command = [sys.executable, policy_files.TRAIN_SCRIPTS[kind], "--scenario", scenario]
        command += [] if kind == "CoIL" else ["--goal", goal]
        seconds = timed(command + ["--policy-dir", policy_dir])
        log = pd.read_csv(policy_files.log_path(
            policy_files.policy_path(policy_dir, scenario, goal, kind)))
        shown = " ".join(command[1:])
        line = (f"{shown:<64} {seconds:>7.1f} {BUDGET_SECONDS[kind]:>6} {int(log['epoch'].iloc[-1]):>6} "
                f"{log['loss'].iloc[-1]:>9.4f}")
        if args.episodes > 0:
            rates = success_rates(kind, scenario, goal, policy_dir, args.episodes)
            line += "  " + "; ".join(f"{g} {rate:.3f}" for g, rate in rates)
            line += f" ({target(kind, scenario, goal)}, {args.episodes} episodes)"
        print(line, flush=True)


if __name__ == "__main__":
    main()
