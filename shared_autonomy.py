"""Problem 4(iv)-(vii): shared autonomy, the robot adds a little steering towards your goal.

    python shared_autonomy.py --scenario lanechange                   # you steer: 10 episodes
    python shared_autonomy.py --scenario lanechange --driver human --episodes 100 [--plot]

You steer with the left and right arrows; the scripted driver gives the throttle. Each step
the robot infers your goal as in intent_inference.py: P_g is the mean of the last 100
steps' posteriors P(g | o, a_H) (uniform before the first step). It then adds

    a_robot = sum_g P_g [m(g, o) - E[a_H | o, g]],  clipped to |steering| <= 0.05, throttle 0,

where m(g, o) is the scripted driver's noise-free action for goal g (`carlo.experts`) and
E[a_H | o, g] the mean of goal g's ILDIST network, the robot's model of the human; the car
gets a_human + a_robot (`utils.robot_action`). Shared autonomy is defined for lanechange
and circularroad, the scenarios where the human only steers.

With `--driver human|expert` a simulated human (`carlo.drivers`) goes for a goal drawn per
episode; each episode runs twice from the same start and with the same random numbers, the
human alone and the human with the robot's help, and the script prints
`Success Rate (human alone) = X` and `Success Rate (with assistance) = Y`, with the
lane-keeping figures that explain them.

The robot's model of the human is whatever --policy-dir holds. The default,
policies/human, holds ILDIST networks trained on the simulated keyboard human's own
driving (`carlo.drivers`, the keyboard human); they ship with the repository and are remade by

    python shared_autonomy.py --scenario lanechange --driver human --record data/human --episodes 400
    python train_ildist.py --scenario lanechange --goal left --data-dir data/human --policy-dir policies/human
    python train_ildist.py --scenario lanechange --goal right --data-dir data/human --policy-dir policies/human

(likewise circularroad, goals inner and outer). `--policy-dir policies` gives the course's
set-up instead: networks trained on the expert's demonstrations. For them E[a_H | o, g] is
about m(g, o), so a_robot is only what the networks got wrong, and the assistance does
not help (see the README).
"""
from __future__ import annotations

import argparse
import os
import sys
from collections import deque
from dataclasses import dataclass, field

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")  # keep TensorFlow's start-up chatter out

import numpy as np

import carlo
from carlo.files import write_atomically
from carlo.drivers import (DRIVERS, HEADING_INDEX, CommonRandomNumbers, draw_episode_goals,
                           make_driver)
from carlo.experts import get_expert
from carlo.scenarios.base import DT
from carlo.scenarios.circularroad import LANE_RADII
from carlo.scenarios.lanechange import LEFT_LANE_X, RIGHT_LANE_X
from intent_inference import (END_PAUSE_FRAMES, OUT_DIR, PLAYBACK_FPS, PLOT_EPISODES,
                              VISUALIZE_EPISODES, GoalBatchEnv, GoalPolicies, fail,
                              load_policies_or_exit, replay, save_figure)
from utils import ROBOT_STEERING_LIMIT, goal_posterior, goals, robot_action, scenario_names

SCENARIOS = tuple(HEADING_INDEX)  # lanechange, circularroad: the human only steers
POSTERIOR_WINDOW = 100  # steps: P_g is the mean of the last 100 posteriors (spec section 8)
KEYBOARD_EPISODES = 10  # the course
HEADLESS_EPISODES = 100


def lane_error(scenario: str, obs: np.ndarray, episode_goals: np.ndarray) -> np.ndarray:
    """How far each car is from the centre of its goal's lane (m): |x - lane x| in
    lanechange, |r - lane r| in circularroad."""
    if scenario == "lanechange":
        return np.abs(obs[:, 0] - np.array([LEFT_LANE_X, RIGHT_LANE_X])[episode_goals])
    return np.abs(obs[:, 0] - np.array(LANE_RADII)[episode_goals])


class Assistant:
    """The robot of shared autonomy for N episodes: it keeps each one's last
    POSTERIOR_WINDOW posteriors and gives a_robot for the next step."""

    def __init__(self, scenario: str, policies: GoalPolicies, num_envs: int,
                 window: int = POSTERIOR_WINDOW):
        self.scenario = scenario
        self.policies = policies
        self.expert = get_expert(scenario)
        self.num_goals = len(goals[scenario])
        self.history = deque(maxlen=window)
        self.num_envs = num_envs

    @property
    def goal_probabilities(self) -> np.ndarray:
        """P_g (N, G): the mean of the posteriors kept, uniform before the first."""
        if not self.history:
            return np.full((self.num_envs, self.num_goals), 1.0 / self.num_goals)
        return np.mean(self.history, axis=0)

    def act(self, obs: np.ndarray):
        """(a_robot (N, 2), P_g, means, covariances) at observations `obs`; the robot acts
        at the same time as the human, so P_g only knows the steps before this one."""
        means, covariances = self.policies.gaussians(obs)
        optimal = np.stack([self.expert(obs, g, noise=False) for g in range(self.num_goals)], axis=1)
        probabilities = self.goal_probabilities
        return robot_action(probabilities, optimal, means), probabilities, means, covariances

    def observe(self, human_actions: np.ndarray, means: np.ndarray, covariances: np.ndarray):
        """Add this step's P(g | o, a_H) to the window; returns it."""
        posterior = goal_posterior(human_actions, means, covariances)
        self.history.append(posterior)
        return posterior


# ---- headless: every episode alone and assisted ------------------------------------------
@dataclass
class AssistanceResult:
    scenario: str
    driver: str
    goals: np.ndarray  # (N,)
    seeds: np.ndarray  # (N,)
    success: np.ndarray  # (2, N): [human alone, with assistance]
    collision: np.ndarray  # (2, N)
    steps: np.ndarray  # (2, N)
    lane_error: np.ndarray = field(repr=False)  # (T, 2, N) m, NaN after an episode ended
    human_steering: np.ndarray = field(repr=False)  # (T, 2, N)
    robot_steering: np.ndarray = field(repr=False)  # (T, 2, N), 0 for the human alone
    goal_probabilities: np.ndarray = field(repr=False)  # (T, 2, N, G): P_g used at each step
    posteriors: np.ndarray = field(repr=False)  # (T, 2, N, G)
    poses: np.ndarray = field(repr=False)  # (T + 1, 2, N, 3)
    lapsing: np.ndarray = field(repr=False)  # (T, 2, N) bool: the human looked away
    observations: np.ndarray = field(repr=False)  # (T, 2, N, obs_size), NaN after the end

    def success_rate(self, assisted: bool) -> float:
        return float(self.success[int(assisted)].mean())


def run_shared_autonomy(scenario: str, driver_name: str, policies: GoalPolicies, episode_goals,
                        seeds, rng: np.random.Generator, **driver_options) -> AssistanceResult:
    """Run each episode twice in one lockstep batch: rows 0..N-1 the human alone, rows
    N..2N-1 the same starts with the robot's help. The robot's posteriors are computed in
    both (what it would believe), its action is added only in the second half."""
    episode_goals = np.asarray(episode_goals, dtype=np.int64)
    n = len(episode_goals)
    both_goals = np.concatenate([episode_goals, episode_goals])
    env = GoalBatchEnv(scenario, both_goals, np.concatenate([seeds, seeds]))
    # Row i and row n + i (one episode, alone and assisted) share their random numbers.
    driver = make_driver(driver_name, scenario, both_goals,
                         CommonRandomNumbers(rng, np.tile(np.arange(n), 2)), **driver_options)
    assistant = Assistant(scenario, policies, 2 * n)
    assisted = np.repeat([False, True], n)
    obs = env.reset()
    running = np.ones(2 * n, dtype=bool)
    success = np.zeros(2 * n, dtype=bool)
    collision = np.zeros(2 * n, dtype=bool)
    steps = np.zeros(2 * n, dtype=np.int64)
    record = {key: [] for key in ("lane_error", "human", "robot", "probabilities", "posteriors",
                                  "lapsing", "observations")}
    poses = [env.poses()]
    while running.any():
        robot, probabilities, means, covariances = assistant.act(obs)
        human = driver.act(obs)
        robot = np.where(assisted[:, None], robot, 0.0)
        posterior = assistant.observe(human, means, covariances)
        applied = np.where(running[:, None], human + robot, 0.0)
        masked = lambda values: _masked(values, running)  # noqa: E731
        record["lane_error"].append(masked(lane_error(scenario, obs, both_goals)))
        record["human"].append(masked(human[:, 0]))
        record["robot"].append(masked(robot[:, 0]))
        record["probabilities"].append(masked(probabilities))
        record["posteriors"].append(masked(posterior))
        record["lapsing"].append(running & getattr(driver, "lapsing", np.zeros(2 * n, dtype=bool)))
        record["observations"].append(masked(obs))
        obs, terminated, truncated, info = env.step(applied)
        poses.append(env.poses())
        steps += running
        ended = running & (terminated | truncated)
        success[ended] = info["is_success"][ended]
        collision[ended] = info["collision"][ended]
        running &= ~ended
    split = _alone_and_assisted
    return AssistanceResult(
        scenario, driver_name, episode_goals, np.asarray(seeds), success.reshape(2, n),
        collision.reshape(2, n), steps.reshape(2, n), split(record["lane_error"]),
        split(record["human"]), split(record["robot"]), split(record["probabilities"]),
        split(record["posteriors"]), split(poses), split(record["lapsing"]),
        split(record["observations"]))


def _masked(values: np.ndarray, running: np.ndarray) -> np.ndarray:
    """`values` (2N, ...) with NaN in the rows of episodes that have ended."""
    return np.where(running.reshape((-1,) + (1,) * (values.ndim - 1)), values, np.nan)


def _alone_and_assisted(per_step) -> np.ndarray:
    """A record (T, 2N, ...) as (T, 2, N, ...): [:, 0] the human alone, [:, 1] assisted."""
    return np.stack(np.split(np.asarray(per_step), 2, axis=1), axis=1)


def summary_lines(result: AssistanceResult) -> list[str]:
    """The two success rates, then what differs between the runs: how the cars kept their
    lane, how often the human pressed a key, and what the robot did."""
    lines = [f"Shared autonomy, {result.scenario}, {result.driver} driver, {len(result.goals)} "
             f"episodes (seeds {result.seeds[0]}..{result.seeds[-1]}), each alone and assisted",
             f"Success Rate (human alone) = {round(result.success_rate(False), 4)}",
             f"Success Rate (with assistance) = {round(result.success_rate(True), 4)}",
             f"Episodes the assistance saved: {int(np.sum(~result.success[0] & result.success[1]))}; "
             f"episodes it lost: {int(np.sum(result.success[0] & ~result.success[1]))}"]
    goal_probability = np.take_along_axis(result.goal_probabilities[:, 1],
                                          result.goals[None, :, None], axis=2)[..., 0]
    for k, label in enumerate(("alone   ", "assisted")):
        error = result.lane_error[:, k]
        line = (f"  {label}: collisions {int(result.collision[k].sum())}, lane error mean "
                f"{np.nanmean(error):.2f} m, at the end {np.nanmean(_final(error)):.2f} m")
        if result.driver in ("human", "noisy"):
            line += f", key presses per episode {np.mean(key_presses(result.human_steering[:, k])):.1f}"
        lines.append(line)
    robot = np.abs(result.robot_steering[:, 1])
    lines.append(f"  robot: mean |steering| {np.nanmean(robot):.3f}, at the "
                 f"{ROBOT_STEERING_LIMIT} limit {np.nanmean(robot >= ROBOT_STEERING_LIMIT - 1e-9):.0%} "
                 f"of steps; mean P_g of the driver's goal {np.nanmean(goal_probability):.2f}")
    return lines


def key_presses(steering: np.ndarray) -> np.ndarray:
    """Per episode of a (T, N) steering record: how often a key went down (0 -> +-0.15, or
    straight from one arrow to the other)."""
    keys = np.sign(np.nan_to_num(steering))
    return np.sum((keys[1:] != 0) & (keys[1:] != keys[:-1]), axis=0)


def _final(per_step: np.ndarray) -> np.ndarray:
    """The last recorded value of each episode of a (T, N) array padded with NaN."""
    last = np.sum(~np.isnan(per_step), axis=0) - 1
    return per_step[last, np.arange(per_step.shape[1])]


def plot_assistance(result: AssistanceResult, path: str, episodes: int = PLOT_EPISODES) -> str:
    """For the first episodes, assisted run: P_g over time (top) and the steering of the
    human and of the robot (bottom)."""
    from matplotlib.figure import Figure

    names = goals[result.scenario]
    shown = min(episodes, len(result.goals))
    figure = Figure(figsize=(4.2 * shown, 5.6), layout="constrained")
    axes = figure.subplots(2, shown, squeeze=False, sharex="col")
    for i in range(shown):
        steps = result.steps[1, i]
        t = np.arange(steps) * DT
        top, bottom = axes[0, i], axes[1, i]
        for g, name in enumerate(names):
            line, = top.plot(t, result.goal_probabilities[:steps, 1, i, g], lw=1.6, label=f"P_g {name}")
            top.plot(t, result.posteriors[:steps, 1, i, g], lw=0.6, alpha=0.4, color=line.get_color())
        top.set_ylim(-0.02, 1.02)
        outcome = lambda k: "success" if result.success[k, i] else "failure"  # noqa: E731
        top.set_title(f"seed {result.seeds[i]}: going {names[result.goals[i]]}\n"
                      f"alone: {outcome(0)}, assisted: {outcome(1)}", fontsize=9)
        bottom.step(t, result.human_steering[:steps, 1, i], where="post", lw=0.9, label="human")
        bottom.step(t, result.robot_steering[:steps, 1, i], where="post", lw=1.4, label="robot")
        bottom.set_xlabel("time (s)")
        bottom.set_ylim(-0.17, 0.17)
    axes[0, 0].set_ylabel("goal probability (faint: per step)")
    axes[1, 0].set_ylabel("steering (rad)")
    axes[0, -1].legend(fontsize=8)
    axes[1, -1].legend(fontsize=8)
    figure.suptitle(f"Shared autonomy, {result.scenario}, {result.driver} driver (assisted runs)",
                    fontsize=10)
    return save_figure(figure, path)


def show_assistance(result: AssistanceResult, gif: str, episodes: int = VISUALIZE_EPISODES):
    """Replay the first episodes, each alone then assisted."""
    from carlo.rendering import display_available

    names = goals[result.scenario]
    recorded = []
    for i in range(min(episodes, len(result.goals))):
        for k, label in enumerate(("human alone", "with assistance")):
            steps = result.steps[k, i]
            texts = []
            for t in range(steps + 1):
                s = min(t, steps - 1)
                p = result.goal_probabilities[s, k, i]
                texts.append(f"Going {names[result.goals[i]]}, {label}\n"
                             + "  ".join(f"P({name}) {v:.2f}" for name, v in zip(names, p))
                             + f"\nrobot steering {result.robot_steering[s, k, i]:+.3f}")
            texts[-1] += "\n" + ("success" if result.success[k, i] else "failure")
            recorded.append((result.seeds[i], result.poses[:steps + 1, k, i], texts))
    return replay(result.scenario, recorded, display_available(), gif)


# ---- demonstrations of the simulated human, for a model of them --------------------------
RECORD_SEED_OFFSET = 1_000_000  # recorded episodes never share a start with evaluated ones


def record_demonstrations(scenario: str, driver_name: str, episodes: int, seed: int,
                          out_dir: str) -> list[str]:
    """Drive `episodes` episodes per goal with the simulated human alone and save them as
    `<out_dir>/<scenario>_<goal>.npy` in the course's format (observation, then the
    [steering, throttle] applied), failed episodes included: a model of a human is a model
    of all their driving, mistakes too. Episodes of goal k use seeds RECORD_SEED_OFFSET +
    seed + k * episodes onwards. Returns the lines to print."""
    from carlo.scenarios.base import STEERING_LIMIT, THROTTLE_MAX, THROTTLE_MIN
    from utils import data_path

    os.makedirs(out_dir, exist_ok=True)
    lines = []
    for g, name in enumerate(goals[scenario]):
        first = RECORD_SEED_OFFSET + seed + g * episodes
        env = GoalBatchEnv(scenario, np.full(episodes, g), np.arange(first, first + episodes))
        driver = make_driver(driver_name, scenario, env.goals, np.random.default_rng([seed, 2, g]))
        obs = env.reset()
        running = np.ones(episodes, dtype=bool)
        success = np.zeros(episodes, dtype=bool)
        rows = []
        while running.any():
            actions = driver.act(obs)
            applied = np.stack([np.clip(actions[:, 0], -STEERING_LIMIT, STEERING_LIMIT),
                                np.clip(actions[:, 1], THROTTLE_MIN, THROTTLE_MAX)], axis=1)
            rows.append(np.concatenate([obs, applied], axis=1)[running])
            obs, terminated, truncated, info = env.step(np.where(running[:, None], applied, 0.0))
            ended = running & (terminated | truncated)
            success[ended] = info["is_success"][ended]
            running &= ~ended
        path = data_path(scenario, name, out_dir)
        save_array(path, np.concatenate(rows))
        lines.append(f"wrote {path}: {sum(len(r) for r in rows)} steps of {episodes} episodes "
                     f"(seeds {first}..{first + episodes - 1}), {int(success.sum())} successful")
    lines.append("Train the robot's model of this driver on them, e.g. into policies/human:")
    lines += [f"  python train_ildist.py --scenario {scenario} --goal {name} --data-dir {out_dir} "
              f"--policy-dir policies/human" for name in goals[scenario]]
    return lines


def save_array(path: str, array: np.ndarray):
    """np.save, atomically: to a temporary file beside `path`, then a rename."""
    write_atomically(path, lambda temporary: np.save(temporary, array), ".npy")


# ---- you at the keyboard -----------------------------------------------------------------
def drive_by_keyboard(args, policies: GoalPolicies) -> int:
    from carlo.keyboard import open_driving_window
    from carlo.rendering import NoDisplayError

    scenario, names = args.scenario, goals[args.scenario]
    env = carlo.SCENARIOS[scenario](goal="all")
    env.reset(seed=args.seed)
    try:
        renderer, keyboard = open_driving_window(env, f"Shared autonomy: {scenario}", PLAYBACK_FPS)
    except NoDisplayError as err:
        fail(f"{err}; or run without a window: --driver human", code=2)
    expert = get_expert(scenario)
    rng = np.random.default_rng(args.seed)
    successes = 0
    try:
        for episode in range(args.episodes):
            obs, _ = env.reset(seed=args.seed + episode)
            renderer.set_world(env.world)
            assistant = Assistant(scenario, policies, 1)
            done = False
            while not done and not keyboard.closed:
                robot, probabilities, means, covariances = assistant.act(obs[None])
                if args.no_assistance:
                    robot = np.zeros_like(robot)
                human = np.array([[keyboard.steering, expert(obs, 0, rng)[0, 1]]])  # the throttle
                assistant.observe(human, means, covariances)                      # is goal-free
                renderer.write("  ".join(f"P({name}) {p:.2f}" for name, p in zip(names, probabilities[0]))
                               + f"\nrobot steering {robot[0, 0]:+.3f}"
                               + (" (assistance off)" if args.no_assistance else ""))
                obs, _, terminated, truncated, info = env.step((human + robot)[0])
                done = terminated or truncated
                if not renderer.draw():
                    break
            if keyboard.closed or renderer.closed:
                break
            successes += bool(info["is_success"])
            outcome = ("collision" if info["collision"] else
                       "success" if info["is_success"] else "no lane reached")
            print(f"Episode {episode + 1}: {outcome} ({successes} of {episode + 1} successes)", flush=True)
            renderer.write(outcome)
            for _ in range(END_PAUSE_FRAMES):
                if not renderer.draw():
                    break
    finally:
        renderer.close()
    return 0


# ---- the command line --------------------------------------------------------------------
def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", required=True, metavar="{" + ",".join(SCENARIOS) + "}",
                        help="lanechange or circularroad")
    parser.add_argument("--driver", choices=list(DRIVERS), default=None,
                        help="a simulated human instead of you: 'human' (an imperfect keyboard "
                             "driver; 'noisy' is its old name) or 'expert' (the scripted driver); "
                             "runs headless")
    parser.add_argument("--episodes", type=int, default=None,
                        help=f"episodes (default {KEYBOARD_EPISODES} at the keyboard, "
                             f"{HEADLESS_EPISODES} with --driver; each runs twice with --driver)")
    parser.add_argument("--seed", type=int, default=0,
                        help="episode i starts from seed+i; the goals and the driver's noise "
                             "are drawn from generators seeded by it")
    parser.add_argument("--goal", default=None,
                        help="the simulated driver's goal in every episode (default: drawn per episode)")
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
                        help=f"with --driver: show the first {VISUALIZE_EPISODES} episodes, "
                             "alone then assisted (a window, or without a display a GIF)")
    parser.add_argument("--out-dir", default=OUT_DIR, help="where pictures go (default out)")
    args = parser.parse_args(argv)
    if args.scenario not in SCENARIOS:
        known = f"{args.scenario!r} is a scenario, but" if args.scenario in scenario_names else \
            f"unknown scenario {args.scenario!r}:"
        parser.error(f"argument --scenario: {known} shared autonomy is defined for "
                     f"{' and '.join(SCENARIOS)}, where the human only steers and the scripted "
                     "driver gives the throttle (choose one of them)")
    names = goals[args.scenario]
    if args.goal is not None:
        if args.driver is None:
            parser.error("argument --goal: sets the simulated driver's goal; use it with --driver")
        if args.goal not in names:
            parser.error(f"argument --goal: invalid choice: {args.goal!r} for scenario "
                         f"{args.scenario!r} (choose from {', '.join(names)})")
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


def main(argv=None) -> int:
    args = parse_args(argv)
    scenario = args.scenario
    hint = ("" if os.path.normpath(args.policy_dir) == "policies" else
            f" (for a model of the simulated human, first record its driving: `python "
            f"shared_autonomy.py --scenario {scenario} --driver human --record data/human "
            f"--episodes 400`, and train with --data-dir data/human)")
    if args.driver is None:
        from carlo.rendering import NO_DISPLAY_MESSAGE, display_available

        if not display_available():  # say so before the seconds TensorFlow takes to load
            fail(f"{NO_DISPLAY_MESSAGE}; or run without a window: --driver human", code=2)
        return drive_by_keyboard(args, load_policies_or_exit(scenario, args.policy_dir, hint))

    if args.record is not None:
        print("\n".join(record_demonstrations(scenario, args.driver, args.episodes, args.seed,
                                              args.record)))
        return 0
    policies = load_policies_or_exit(scenario, args.policy_dir, hint)
    episode_goals = draw_episode_goals(scenario, args.episodes, args.seed, args.goal)
    seeds = np.arange(args.seed, args.seed + args.episodes)
    try:
        result = run_shared_autonomy(scenario, args.driver, policies, episode_goals, seeds,
                                     np.random.default_rng([args.seed, 1]))
    except ValueError as err:  # e.g. a policy whose covariance is not positive definite
        fail(str(err), code=1)
    print("\n".join(summary_lines(result)))
    stem = os.path.join(args.out_dir, f"shared_autonomy_{scenario}_{args.driver}")
    if args.plot:
        path = plot_assistance(result, stem + ".png")
        print(f"Goal probabilities plotted to {path}")
    if args.visualize:
        gif = show_assistance(result, stem + ".gif")
        if gif:
            print(f"Animation written to {gif}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
