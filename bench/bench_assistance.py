"""Why shared autonomy helps a keyboard human, or does not: the figures behind the README.

    python -m bench.bench_assistance --scenario lanechange [--episodes 300] \
        [--expert-models policies] [--human-models policies/human]

The robot's action a_R = sum_g P_g [m(g, o) - E[a_H | o, g]] depends on its model of the
human, P(a_H | o, g). This prints, for two such models (the ILDIST networks trained on the
expert's demonstrations, as in the course, and the same networks trained on the simulated
keyboard human's own driving, `shared_autonomy.py --record`):

1. success alone and assisted, for the keyboard human and for the expert;
2. what the robot's steering does, step by step, in the assisted runs of the keyboard human:
   how often it points the way the driver's own goal needs (the sign of m(g*, o)), and
   its mean push in that direction while the human holds no key, holds the right key,
   holds the wrong key, or looks away;
3. how the lift holds up when the human is slower, faster, more or less attentive than the
   default one (the robot's model stays the one of the default human).
Each episode runs alone and assisted from the same start with the same random numbers.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import replace

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")

import numpy as np  # noqa: E402

from carlo.drivers import SteeringHumanTraits  # noqa: E402
from carlo.experts import get_expert  # noqa: E402
from hri.assistance import SCENARIOS, final_values, key_presses, run_shared_autonomy  # noqa: E402
from hri.goal_policies import load_goal_policies, plan_episodes  # noqa: E402
from hri.parts import assignment_part  # noqa: E402

DEFAULT = SteeringHumanTraits()
VARIANTS = [  # (label, the person's traits)
    ("default: 0.3 s delay, 3 deg tolerance, lapse every 5 s", DEFAULT),
    ("faster: 0.1 s delay", replace(DEFAULT, reaction_delay=0.1)),
    ("slower: 0.5 s delay", replace(DEFAULT, reaction_delay=0.5)),
    ("attentive: a lapse every 20 s", replace(DEFAULT, lapse_interval=20.0)),
    ("never looks away", replace(DEFAULT, lapse_interval=1e9)),
    ("sharper eyes: 1.5 deg tolerance", replace(DEFAULT, heading_tolerance=0.025)),
    ("coarser eyes: 6 deg tolerance", replace(DEFAULT, heading_tolerance=0.1)),
]


def run(scenario, driver, policies, episodes, seed, **options):
    plan = plan_episodes(scenario, episodes, seed)  # the script's rule
    # shared_autonomy.py's parts, as the script hands them to the library
    return run_shared_autonomy(scenario, driver, policies, plan.goals, plan.seeds,
                               plan.driver_rng, robot_action=assignment_part("robot_action"),
                               goal_posterior=assignment_part("goal_posterior", "shared_autonomy.py"),
                               **options)


def outcome_line(label, result) -> str:
    alone, assisted = result.success_rate(False), result.success_rate(True)
    saved = int(np.sum(~result.success[0] & result.success[1]))
    lost = int(np.sum(result.success[0] & ~result.success[1]))
    final = [np.nanmean(final_values(result.lane_error[:, k])) for k in (0, 1)]
    return (f"  {label:<46} alone {alone:.3f}  assisted {assisted:.3f}  change {assisted - alone:+.3f}"
            f"  (saved {saved}, lost {lost}); lane error at the end {final[0]:.2f} -> {final[1]:.2f} m")


def robot_lines(result) -> list[str]:
    """What the robot's steering did in the assisted runs, by what the human was doing."""
    expert = get_expert(result.scenario)
    obs = result.observations[:, 1]  # (T, N, d)
    alive = ~np.isnan(obs[..., 0])
    goal = np.broadcast_to(result.goals, alive.shape)
    optimal = np.zeros(alive.shape)
    optimal[alive] = expert(obs[alive], goal[alive], noise=False)[:, 0]
    towards = np.sign(optimal)  # the way the driver's own goal needs to turn
    robot = result.robot_steering[:, 1]
    human = result.human_steering[:, 1]
    lapsing = result.lapsing[:, 1]
    push = robot * towards  # > 0: the robot steers the way the goal needs
    acting = alive & (np.abs(robot) > 0.005)
    lines = [f"    robot steers the goal's way in {np.mean(push[acting] > 0):.0%} of the steps it acts "
             f"(|a_R| > 0.005, {np.mean(acting[alive]):.0%} of steps); mean push {np.nanmean(push[alive]):+.4f}"]
    states = {"human holds no key": alive & ~lapsing & (human == 0),
              "human holds the right key": alive & ~lapsing & (human * towards > 0),
              "human holds the wrong key": alive & ~lapsing & (human * towards < 0),
              "human looks away": alive & lapsing}
    for label, rows in states.items():
        if rows.any():
            lines.append(f"    {label:<27} {np.mean(rows[alive]):5.0%} of steps, mean push "
                         f"{np.mean(push[rows]):+.4f}, goal's way {np.mean(push[rows] > 0):.0%}")
    presses = [np.mean(key_presses(result.human_steering[:, k])) for k in (0, 1)]
    lines.append(f"    key presses per episode: alone {presses[0]:.1f}, assisted {presses[1]:.1f}")
    return lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="lanechange", choices=SCENARIOS)
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--expert-models", default="policies",
                        help="ILDIST networks trained on the expert's demonstrations")
    parser.add_argument("--human-models", default=os.path.join("policies", "human"),
                        help="ILDIST networks trained on the keyboard human's demonstrations")
    parser.add_argument("--skip-variants", action="store_true", help="leave out part 3")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    models = {"expert's demonstrations": load_goal_policies(args.scenario, args.expert_models),
              "keyboard human's demonstrations": load_goal_policies(args.scenario, args.human_models)}
    print(f"Shared autonomy in {args.scenario}, {args.episodes} episodes (seeds {args.seed}.."
          f"{args.seed + args.episodes - 1}), each alone and assisted with common random numbers")
    for name, policies in models.items():
        print(f"\nRobot's model of the human: ILDIST trained on the {name}")
        human = run(args.scenario, "human", policies, args.episodes, args.seed)
        print(outcome_line("keyboard human", human))
        print(outcome_line("expert", run(args.scenario, "expert", policies, args.episodes, args.seed)))
        print("  the keyboard human's assisted runs:")
        print("\n".join(robot_lines(human)))
    if not args.skip_variants:
        print("\nOther keyboard humans, robot's model of the default human "
              f"({args.human_models}):")
        for label, traits in VARIANTS:
            print(outcome_line(label, run(args.scenario, "human", models["keyboard human's demonstrations"],
                                          args.episodes, args.seed, traits=traits)))
    print(f"\n({time.perf_counter() - start:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
