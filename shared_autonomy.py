"""Problem 4(vi)-(vii): shared autonomy, the robot adds a little steering towards your goal.

    python shared_autonomy.py --scenario lanechange                   # you steer: 10 episodes
    python shared_autonomy.py --scenario lanechange --driver human --episodes 100 [--plot]

You steer with the left and right arrows; the scripted driver gives the throttle. Each drive
starts at your first arrow key (Up and Down only start it); until then the car stands still
and the robot sees nothing. Each step the robot infers your goal as in intent_inference.py:
P_g is the mean of the last 100 steps' posteriors P(g | o, a_H) (uniform before the first
step). It then adds

    a_robot = sum_g P_g [m(g, o) - E[a_H | o, g]],  clipped to |steering| <= 0.05, throttle 0,

where m(g, o) is the scripted driver's noise-free action for goal g (`carlo.experts`) and
E[a_H | o, g] the mean of goal g's ILDIST network, the robot's model of the human; the car
gets a_human + a_robot (why the clip: Problem 4(v)). Shared autonomy is defined for
lanechange and circularroad, the scenarios where the human only steers.

The parts of this file the handout asks you to fill in are `goal_posterior` (P(g | o, a),
as in intent_inference.py) and `robot_action` (a_robot); the script hands them to the
library (hri/assistance.py).

With `--driver human|expert` a simulated human (`carlo.drivers`) goes for a goal drawn per
episode; each episode runs twice from the same start and with the same random numbers, the
human alone and the human with the robot's help, and the script prints
`Success Rate (human alone) = X` and `Success Rate (with assistance) = Y`, with the
lane-keeping figures that explain them.

The robot's model of the human is whatever --policy-dir holds. The default,
policies/human, holds ILDIST networks trained on the simulated keyboard human's own
driving (`carlo.drivers`, the keyboard human); they ship with the repository and are remade by

    python shared_autonomy.py --scenario lanechange --driver human --record data/human --episodes 400
    python train_ildist.py --scenario lanechange --goal left --data-dir data/human --policy-dir policies/human --no-drive-check
    python train_ildist.py --scenario lanechange --goal right --data-dir data/human --policy-dir policies/human --no-drive-check

(likewise circularroad, goals inner and outer). `--policy-dir policies` gives the course's
set-up instead: your lanechange networks of Problem 4(iv), trained on the expert's
demonstrations (how much they help you is Problem 4(vii)'s question).
"""
from __future__ import annotations

import argparse
import os
import sys

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")  # keep TensorFlow's start-up chatter out

import numpy as np

import carlo
from carlo.experts import get_expert
from hri.assistance import (SCENARIOS, Assistant, assistance_episodes, models_line, plot_assistance,
                            record_demonstrations, run_shared_autonomy, summary_lines)
from hri.errors import UserError, reported
from hri.evaluation import END_PAUSE_FRAMES, GIF_DIR, PLAYBACK_FPS, replay
from hri.goal_policies import DRIVER_CHOICES, GoalPolicies, load_goal_policies, plan_episodes
from hri.intent import PLOT_EPISODES, REPLAY_EPISODES
from hri.policy_files import policy_path
from utils import (ROBOT_STEERING_LIMIT, ROBOT_THROTTLE_LIMIT, check_goal_argument, goal_help,
                   goals, scenario_names)


# ---- the assignment's parts (Problem 4(vi)): the goal posterior, the robot's action ------
def goal_posterior(actions, means, covariances) -> np.ndarray:
    """P(g | o, a) for each goal g, from each goal's Gaussian policy P(a | o, g).

    actions: (N, 2) [steering, throttle] taken at N observations; means: (N, G, 2) and
    covariances: (N, G, 2, 2), goal g's predicted distribution at each observation (the
    ILDIST network of goal g). G is two: shared autonomy runs in lanechange and
    circularroad. The prior over the goals, P(g | o), is uniform (Problem 4(i)). Compute it
    from log-densities (log-sum-exp), so that it stays a proper distribution when every
    density underflows (an action far from all goals' means). Returns (N, G), rows summing
    to 1. A single action (2,) with means (G, 2) gives (G,).
    The density P(a | o, g) = N(a | mu, Sigma) is the bivariate Gaussian of Problem 2(vii).
    The course pointed to scipy.stats.multivariate_normal for it; the grader's environment
    has requirements.txt's packages only (no scipy, no tensorflow_probability), so write its
    log in NumPy (np.linalg works on stacks of matrices).
    """
    # BEGIN SOLUTION 4(vi) sa_posterior
    actions = np.asarray(actions, dtype=np.float64)
    single = actions.ndim == 1
    if single:
        actions, means, covariances = actions[None], np.asarray(means)[None], np.asarray(covariances)[None]
    means, covariances = np.asarray(means, dtype=np.float64), np.asarray(covariances, dtype=np.float64)
    if not np.all(np.isfinite(actions)):
        raise ValueError("actions hold values that are not finite (NaN or infinity)")
    if actions.ndim != 2 or means.ndim != 3 or means.shape[0] != actions.shape[0]:
        raise ValueError(f"actions {actions.shape} and means {means.shape}: expected actions "
                         "(N, 2) and means (N, G, 2), one distribution per observation and goal")
    if means.shape[-1:] != (2,) or covariances.shape != means.shape + (2,):
        raise ValueError(f"means {means.shape} and covariances {covariances.shape}: expected "
                         "(N, G, 2) and (N, G, 2, 2)")
    if not (np.all(np.isfinite(means)) and np.all(np.isfinite(covariances))):
        raise ValueError("means or covariances hold values that are not finite (NaN or infinity)")
    # log N(a | mu, S) in closed form for a 2x2 S, with d = a - mu:
    #   -0.5 (d^T S^-1 d + log det S) - log(2 pi),  det S = S11 S22 - S12 S21,
    #   d^T S^-1 d = (S22 d1^2 - (S12 + S21) d1 d2 + S11 d2^2) / det S
    d1, d2 = actions[:, None, 0] - means[..., 0], actions[:, None, 1] - means[..., 1]  # (N, G)
    s11, s12, s21, s22 = (covariances[..., i, j] for i, j in ((0, 0), (0, 1), (1, 0), (1, 1)))
    determinant = s11 * s22 - s12 * s21
    positive = (s11 > 0) & (determinant > 0)
    if not np.all(positive):
        bad = tuple(np.argwhere(~positive)[0].tolist())
        raise ValueError(f"covariance {covariances[bad].tolist()} at index {bad} is not positive "
                         "definite: a Gaussian needs variances > 0 and a determinant > 0")
    quadratic = (s22 * d1 * d1 - (s12 + s21) * d1 * d2 + s11 * d2 * d2) / determinant
    log_likelihood = -0.5 * (quadratic + np.log(determinant)) - np.log(2.0 * np.pi)  # (N, G)
    largest = log_likelihood.max(axis=1, keepdims=True)
    log_evidence = largest + np.log(np.exp(log_likelihood - largest).sum(axis=1, keepdims=True))
    posterior = np.exp(log_likelihood - log_evidence)
    return posterior[0] if single else posterior
    # END SOLUTION


def robot_action(goal_probabilities, optimal_actions, expected_human_actions,
                 steering_limit: float = ROBOT_STEERING_LIMIT,
                 throttle_limit: float = ROBOT_THROTTLE_LIMIT) -> np.ndarray:
    """The shared-autonomy robot's action a_R = sum_g P_g [m(g, o) - E[a_H | o, g]], clipped.

    goal_probabilities: (N, G), P_g per episode (the course: the mean of the last 100
    posteriors). optimal_actions: (N, G, 2), m(g, o), the action that best serves goal g.
    expected_human_actions: (N, G, 2), E[a_H | o, g], the mean of goal g's Gaussian policy.
    The sum is what the robot adds so that, in expectation, human + robot act as the goal's
    optimal driver would. It is clipped to |steering| <= steering_limit and |throttle| <=
    throttle_limit (default 0.05 and 0; why a limit: Problem 4(v)). Returns (N, 2).
    """
    # BEGIN SOLUTION 4(vi) sa_robot_action
    probabilities = np.asarray(goal_probabilities, dtype=np.float64)
    optimal = np.asarray(optimal_actions, dtype=np.float64)
    expected = np.asarray(expected_human_actions, dtype=np.float64)
    if probabilities.ndim != 2 or not optimal.shape == expected.shape == probabilities.shape + (2,):
        raise ValueError(f"goal probabilities {probabilities.shape}, optimal actions "
                         f"{np.shape(optimal_actions)} and expected human actions "
                         f"{np.shape(expected_human_actions)}: expected (N, G), (N, G, 2), (N, G, 2)")
    action = np.einsum("ng,ngk->nk", probabilities, optimal - expected)
    limits = np.array([steering_limit, throttle_limit], dtype=np.float64)
    return np.clip(action, -limits, limits)
    # END SOLUTION


KEYBOARD_EPISODES = 10  # the course
HEADLESS_EPISODES = 100


# ---- the command line --------------------------------------------------------------------
def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", required=True, metavar="{" + ",".join(SCENARIOS) + "}",
                        help="lanechange or circularroad")
    parser.add_argument("--driver", choices=DRIVER_CHOICES, default=None,
                        help="a simulated human instead of you: 'human' (an imperfect keyboard "
                             "driver) or 'expert' (the scripted driver); "
                             "runs headless")
    parser.add_argument("--episodes", type=int, default=None,
                        help=f"episodes (default {KEYBOARD_EPISODES} at the keyboard, "
                             f"{HEADLESS_EPISODES} with --driver; each runs twice with --driver)")
    parser.add_argument("--seed", type=int, default=0,
                        help="episode i starts from seed+i; the goals and the driver's noise "
                             "are drawn from generators seeded by it")
    parser.add_argument("--goal", default=None,
                        help="the simulated driver's goal in every episode (default: drawn per "
                             "episode): " + goal_help(allow_all=False, scenarios=SCENARIOS))
    parser.add_argument("--record", metavar="DIR", default=None,
                        help="with --driver: instead of assisting, record --episodes episodes per "
                             "goal of the driver alone as DIR/<scenario>_<goal>.npy, to train a "
                             "model of that driver with train_ildist.py --data-dir DIR")
    parser.add_argument("--no-assistance", action="store_true",
                        help="at the keyboard: drive without the robot's help, to compare")
    parser.add_argument("--policy-dir", default=os.path.join("policies", "human"),
                        help="where the robot's ILDIST models of the human are (default "
                             "policies/human, trained on the simulated keyboard human; "
                             "policies: the course's, trained on the expert)")
    parser.add_argument("--plot", action="store_true",
                        help=f"with --driver: save a PNG of P_g and of the steering over time "
                             f"for the first {PLOT_EPISODES} assisted episodes (in --out-dir)")
    parser.add_argument("--visualize", action="store_true",
                        help=f"with --driver: show the first {REPLAY_EPISODES} episodes, "
                             "alone then assisted (a window, or without a display a GIF)")
    parser.add_argument("--out-dir", default=GIF_DIR, help="where pictures go (default out)")
    args = parser.parse_args(argv)
    if args.scenario not in SCENARIOS:
        known = f"{args.scenario!r} is a scenario, but" if args.scenario in scenario_names else \
            f"unknown scenario {args.scenario!r}:"
        parser.error(f"argument --scenario: {known} shared autonomy is defined for "
                     f"{' and '.join(SCENARIOS)}, where the human only steers and the scripted "
                     "driver gives the throttle (choose one of them)")
    if args.goal is not None:
        if args.driver is None:
            parser.error("argument --goal: sets the simulated driver's goal; use it with --driver")
        check_goal_argument(parser, args.scenario, args.goal, allow_all=False)
    if args.driver is None and (args.plot or args.visualize):
        parser.error("arguments --plot and --visualize: they picture --driver runs")
    if args.record is not None and args.driver is None:
        parser.error("argument --record: records a simulated driver; use it with --driver")
    if args.record is not None and (args.plot or args.visualize or args.goal is not None):
        parser.error("argument --record: records every goal, without pictures (drop --plot, "
                     "--visualize and --goal)")
    if args.driver is not None and args.no_assistance:
        parser.error("argument --no-assistance: with --driver every episode runs both ways")
    if args.episodes is None:
        args.episodes = KEYBOARD_EPISODES if args.driver is None else HEADLESS_EPISODES
    if args.episodes < 1:
        parser.error(f"argument --episodes: must be at least 1, got {args.episodes}")
    return args


# ---- the run: arguments, policies, episodes, what they give ------------------------------
def human_model_commands(scenario: str, policy_dir: str, data_dir: str = os.path.join("data", "human")) -> str:
    """The commands that make models of the simulated human in `policy_dir`: record its
    driving, then train each goal's ILDIST network on that recording."""
    commands = [f"python shared_autonomy.py --scenario {scenario} --driver human --record "
                f"{data_dir} --episodes 400"]
    commands += [f"python train_ildist.py --scenario {scenario} --goal {goal} --data-dir {data_dir} "
                 f"--policy-dir {policy_dir}" for goal in goals[scenario]]
    return "record its driving, then train on it: " + ", then ".join(f"`{c}`" for c in commands)


def main(argv=None) -> int:
    args = parse_args(argv)
    scenario = args.scenario
    hint = "" if os.path.normpath(args.policy_dir) == "policies" else \
        f" (a model of the simulated human: {human_model_commands(scenario, args.policy_dir)})"
    if args.record is None:
        print(models_line(args.policy_dir), flush=True)
        missing = [path for path in (policy_path(args.policy_dir, scenario, goal, "ILDIST")
                                     for goal in goals[scenario]) if not os.path.exists(path)]
        if hint and missing:  # not the course's models: the command that trains them is not enough
            raise UserError(f"no model of the human at {missing[0]}: "
                            f"{human_model_commands(scenario, args.policy_dir)}; or --policy-dir "
                            "policies, the handout's models of the expert")
    if args.driver is None:
        from carlo.rendering import NO_DISPLAY_MESSAGE, display_available

        if not display_available():  # say so before the seconds TensorFlow takes to load
            raise UserError(f"{NO_DISPLAY_MESSAGE}; or run without a window: --driver human")
        return drive_by_keyboard(args, load_goal_policies(scenario, args.policy_dir, hint))

    if args.record is not None:
        print("\n".join(record_demonstrations(scenario, args.driver, args.episodes, args.seed,
                                              args.record)))
        return 0
    policies = load_goal_policies(scenario, args.policy_dir, hint)
    plan = plan_episodes(scenario, args.episodes, args.seed, args.goal)
    try:
        result = run_shared_autonomy(scenario, args.driver, policies, plan.goals, plan.seeds,
                                     plan.driver_rng, goal_posterior=goal_posterior,
                                     robot_action=robot_action)
    except ValueError as err:  # e.g. a policy whose covariance is not positive definite
        raise UserError(str(err), code=1) from err
    print("\n".join(summary_lines(result)))
    stem = os.path.join(args.out_dir, f"shared_autonomy_{scenario}_{args.driver}")
    if args.plot:
        path = plot_assistance(result, stem + ".png")
        print(f"Goal probabilities plotted to {path}")
    if args.visualize:
        from carlo.rendering import display_available

        gif = replay(scenario, assistance_episodes(result), display_available(), stem + ".gif")
        if gif:
            print(f"Animation written to {gif}")
    return 0


# ---- you at the keyboard -----------------------------------------------------------------
def keyboard_step(assistant: Assistant, obs: np.ndarray, steering: float, throttle: float,
                  assist: bool = True):
    """One step at the keyboard: the robot acts on what it has seen, then hears the human's
    [steering, throttle]. Returns (the car's action (2,), the robot's (2,), P_g (G,))."""
    robot, probabilities, means, covariances = assistant.act(obs[None])
    if not assist:
        robot = np.zeros_like(robot)
    human = np.array([[steering, throttle]])
    assistant.observe(human, means, covariances)
    return (human + robot)[0], robot[0], probabilities[0]


def drive_by_keyboard(args, policies: GoalPolicies) -> int:
    from carlo.keyboard import DriverWait, open_driving_window
    from carlo.rendering import NoDisplayError

    scenario, names = args.scenario, goals[args.scenario]
    env = carlo.SCENARIOS[scenario](goal="all")
    env.reset(seed=args.seed)
    try:
        renderer, keyboard = open_driving_window(env, f"Shared autonomy: {scenario}", PLAYBACK_FPS)
    except NoDisplayError as err:
        raise UserError(f"{err}; or run without a window: --driver human") from err
    expert = get_expert(scenario)
    rng = np.random.default_rng(args.seed)
    drives = DriverWait(env, renderer, keyboard, args.episodes, throttle_keys=False)
    print(drives.introduction(), flush=True)
    successes, finished, last = 0, 0, None
    try:
        for episode in range(args.episodes):
            obs, _ = env.reset(seed=args.seed + episode)
            renderer.set_world(env.world)
            assistant = Assistant(scenario, policies, 1, goal_posterior=goal_posterior,
                                  robot_action=robot_action)
            if not drives.wait(episode + 1, last):  # a drive never started is not counted
                break
            done = False
            while not done and not keyboard.closed:
                throttle = expert(obs, 0, rng)[0, 1]  # the scripted throttle is goal-free
                action, robot, probabilities = keyboard_step(assistant, obs, keyboard.steering,
                                                             throttle, not args.no_assistance)
                obs, _, terminated, truncated, info = env.step(action)
                done = terminated or truncated
                drives.show("  ".join(f"P({name}) {p:.2f}" for name, p in zip(names, probabilities))
                            + f"\nrobot steering {robot[0]:+.3f}"
                            + (" (assistance off)" if args.no_assistance else ""))
                if not renderer.draw():
                    break
            if keyboard.closed or renderer.closed:
                break
            successes += bool(info["is_success"])
            finished += 1
            outcome = ("collision" if info["collision"] else
                       "success" if info["is_success"] else "no lane reached")
            print(f"Episode {episode + 1}: {outcome} ({successes} of {episode + 1} successes)", flush=True)
            print(drives.remaining(episode + 1), flush=True)
            last = f"Drive {episode + 1}: {outcome}"
            renderer.write(outcome)
            for _ in range(END_PAUSE_FRAMES):
                if not renderer.draw():
                    break
    finally:
        renderer.close()
    assisted = "without assistance" if args.no_assistance else "with assistance"
    print(f"Success Rate ({assisted}) = {round(successes / finished, 4) if finished else 'none'} "
          f"({successes} of {finished} episodes finished)")
    return 0


if __name__ == "__main__":
    with reported():
        sys.exit(main())
