"""Shared autonomy (Problem 4(vi)-(vii)), the library part: the robot that adds a little
steering towards the goal it infers, and the paired runs that measure it.

`shared_autonomy.py` and the report both call these. The robot keeps the last
POSTERIOR_WINDOW posteriors P(g | o, a_H) of each episode; their mean is P_g, and it adds

    a_robot = sum_g P_g [m(g, o) - E[a_H | o, g]],  clipped to |steering| <= 0.05, throttle 0,

where m(g, o) is the scripted driver's noise-free action for goal g (`carlo.experts`) and
E[a_H | o, g] the mean of goal g's ILDIST network, the robot's model of the human
(`goal_policies.GoalPolicies`). Neither the posterior nor a_robot is computed here: the
caller hands in `goal_posterior(actions, means, covariances)` and `robot_action(P_g,
optimal actions, expected human actions)`, the script's (`shared_autonomy.py`).
"""
from __future__ import annotations

import os
from collections import deque
from dataclasses import dataclass, field

import numpy as np

import carlo
from carlo.drivers import STEERING_ONLY_SCENARIOS, CommonRandomNumbers, make_driver
from carlo.experts import get_expert
from carlo.files import save_array, save_figure
from carlo.scenarios.base import DT, STEERING_LIMIT, THROTTLE_MAX, THROTTLE_MIN
from carlo.scenarios.circularroad import lane_distance
from carlo.scenarios.lanechange import LEFT_LANE_X, RIGHT_LANE_X
from hri.evaluation import success_text
from hri.intent import PLOT_EPISODES, REPLAY_EPISODES
from utils import ROBOT_STEERING_LIMIT, data_path, goals

SCENARIOS = STEERING_ONLY_SCENARIOS  # lanechange, circularroad: the human only steers
# What the shipped models of the human learnt from (README, "Reproduce from nothing").
SHIPPED_MODELS = {os.path.join("policies", "human"): "data/human: the simulated keyboard human's driving",
                  "policies": "data: the scripted expert's demonstrations; the handout's set-up"}
POSTERIOR_WINDOW = 100  # steps: P_g is the mean of the last 100 posteriors, as in the course


def models_line(policy_dir: str) -> str:
    """Which models of the human the robot uses, and, for the shipped ones, what they
    learnt from: 'models of the human: policies/human (trained on data/human, ...)'."""
    trained_on = SHIPPED_MODELS.get(os.path.normpath(policy_dir))
    return (f"models of the human: {policy_dir} (ILDIST networks"
            + (f" trained on {trained_on})" if trained_on else ")"))


def lane_error(scenario: str, obs: np.ndarray, episode_goals: np.ndarray) -> np.ndarray:
    """How far each car is from the centre of its goal's lane (m): |x - lane x| in
    lanechange, |r - lane r| in circularroad."""
    if scenario == "lanechange":
        x, = carlo.LanechangeScenario.entries(obs, "x")
        return np.abs(x - np.array([LEFT_LANE_X, RIGHT_LANE_X])[episode_goals])
    r, = carlo.CircularroadScenario.entries(obs, "r")
    return lane_distance(r, episode_goals)


class Assistant:
    """The robot of shared autonomy for N episodes: it keeps each one's last
    POSTERIOR_WINDOW posteriors, `goal_posterior(actions, means, covariances)` (N, G), and
    gives a_robot for the next step, `robot_action(P_g, optimal actions, expected human
    actions)` (N, 2)."""

    def __init__(self, scenario: str, policies, num_envs: int,
                 window: int = POSTERIOR_WINDOW, *, goal_posterior, robot_action):
        self.scenario = scenario
        self.policies = policies
        self.goal_posterior = goal_posterior
        self.robot_action = robot_action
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
        return self.robot_action(probabilities, optimal, means), probabilities, means, covariances

    def observe(self, human_actions: np.ndarray, means: np.ndarray, covariances: np.ndarray):
        """Add this step's P(g | o, a_H) to the window; returns it."""
        posterior = self.goal_posterior(human_actions, means, covariances)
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


def run_shared_autonomy(scenario: str, driver_name: str, policies, episode_goals,
                        seeds, rng: np.random.Generator, *, goal_posterior, robot_action,
                        **driver_options) -> AssistanceResult:
    """Run each episode twice in one lockstep batch: rows 0..N-1 the human alone, rows
    N..2N-1 the same starts with the robot's help. The robot's posteriors are computed in
    both (what it would believe), its action is added only in the second half.
    `goal_posterior` and `robot_action` are the robot's (`Assistant`)."""
    episode_goals = np.asarray(episode_goals, dtype=np.int64)
    n = len(episode_goals)
    both_goals = np.concatenate([episode_goals, episode_goals])
    env = carlo.CarloVectorEnv(scenario, num_envs=2 * n, goal=both_goals)
    # Row i and row n + i (one episode, alone and assisted) share their random numbers.
    driver = make_driver(driver_name, scenario, both_goals,
                         CommonRandomNumbers(rng, np.tile(np.arange(n), 2)), **driver_options)
    assistant = Assistant(scenario, policies, 2 * n, goal_posterior=goal_posterior,
                          robot_action=robot_action)
    assisted = np.repeat([False, True], n)
    obs, _ = env.reset(seed=[int(s) for s in np.concatenate([seeds, seeds])])
    running = np.ones(2 * n, dtype=bool)
    success = np.zeros(2 * n, dtype=bool)
    collision = np.zeros(2 * n, dtype=bool)
    steps = np.zeros(2 * n, dtype=np.int64)
    record = {key: [] for key in ("lane_error", "human", "robot", "probabilities", "posteriors",
                                  "lapsing", "observations")}
    poses = [env.poses]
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
        obs, _, terminated, truncated, info = env.step(applied)
        poses.append(env.poses)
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
    alone = "human alone" if result.driver == "human" else f"{result.driver} alone"
    lines = [f"Shared autonomy, {result.scenario}, {result.driver} driver, {len(result.goals)} "
             f"episodes (seeds {result.seeds[0]}..{result.seeds[-1]}), each alone and assisted; "
             f"{success_text(result.scenario)}",
             f"Success Rate ({alone}) = {round(result.success_rate(False), 4)}",
             f"Success Rate (with assistance) = {round(result.success_rate(True), 4)}",
             f"Episodes the assistance saved: {int(np.sum(~result.success[0] & result.success[1]))}; "
             f"episodes it lost: {int(np.sum(result.success[0] & ~result.success[1]))} (saved: "
             "failed alone, succeeded assisted; lost: the other way round)"]
    goal_probability = np.take_along_axis(result.goal_probabilities[:, 1],
                                          result.goals[None, :, None], axis=2)[..., 0]
    for k, label in enumerate(("alone   ", "assisted")):
        error = result.lane_error[:, k]
        line = (f"  {label}: collisions {int(result.collision[k].sum())}, distance from the goal "
                f"lane's centre: mean {np.nanmean(error):.2f} m, at the end "
                f"{np.nanmean(final_values(error)):.2f} m")
        if result.driver == "human":
            line += f", key presses per episode {np.mean(key_presses(result.human_steering[:, k])):.1f}"
        lines.append(line)
    robot = np.abs(result.robot_steering[:, 1])
    lines.append(f"  robot: mean |steering| {np.nanmean(robot):.3f}, at its "
                 f"{ROBOT_STEERING_LIMIT} limit in {np.nanmean(robot >= ROBOT_STEERING_LIMIT - 1e-9):.0%} "
                 f"of steps; P_g of the driver's goal (the probability the robot gives it), mean "
                 f"{np.nanmean(goal_probability):.2f}")
    return lines


def key_presses(steering: np.ndarray) -> np.ndarray:
    """Per episode of a (T, N) steering record: how often a key went down (0 -> +-0.15, or
    straight from one arrow to the other)."""
    keys = np.sign(np.nan_to_num(steering))
    return np.sum((keys[1:] != 0) & (keys[1:] != keys[:-1]), axis=0)


def final_values(per_step: np.ndarray) -> np.ndarray:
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


def assistance_episodes(result: AssistanceResult, episodes: int = REPLAY_EPISODES) -> list:
    """The first episodes, each alone then assisted, as evaluation.replay takes them:
    (seed, poses, the text of each pose)."""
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
    return recorded


# ---- demonstrations of the simulated human, for a model of them --------------------------
RECORD_SEED_OFFSET = 1_000_000  # recorded episodes never share a start with evaluated ones


def record_demonstrations(scenario: str, driver_name: str, episodes: int, seed: int,
                          out_dir: str) -> list[str]:
    """Drive `episodes` episodes per goal with the simulated human alone and save them as
    `<out_dir>/<scenario>_<goal>.npy` in the course's format (observation, then the
    [steering, throttle] applied), failed episodes included: a model of a human is a model
    of all their driving, mistakes too. Episodes of goal k use seeds RECORD_SEED_OFFSET +
    seed + k * episodes onwards. Returns the lines to print."""
    os.makedirs(out_dir, exist_ok=True)
    lines = []
    for g, name in enumerate(goals[scenario]):
        first = RECORD_SEED_OFFSET + seed + g * episodes
        env = carlo.CarloVectorEnv(scenario, num_envs=episodes, goal=g)
        driver = make_driver(driver_name, scenario, np.full(episodes, g),
                             np.random.default_rng([seed, 2, g]))
        obs, _ = env.reset(seed=first)
        running = np.ones(episodes, dtype=bool)
        success = np.zeros(episodes, dtype=bool)
        rows = []
        while running.any():
            actions = driver.act(obs)
            applied = np.stack([np.clip(actions[:, 0], -STEERING_LIMIT, STEERING_LIMIT),
                                np.clip(actions[:, 1], THROTTLE_MIN, THROTTLE_MAX)], axis=1)
            rows.append(np.concatenate([obs, applied], axis=1)[running])
            obs, _, terminated, truncated, info = env.step(np.where(running[:, None], applied, 0.0))
            ended = running & (terminated | truncated)
            success[ended] = info["is_success"][ended]
            running &= ~ended
        path = data_path(scenario, name, out_dir)
        save_array(path, np.concatenate(rows))
        lines.append(f"wrote {path}: {sum(len(r) for r in rows)} steps of {episodes} episodes "
                     f"(seeds {first}..{first + episodes - 1}), {int(success.sum())} successful")
    # --no-drive-check: a model of a driver is as good as it is faithful, not as it drives
    lines.append("Train the robot's model of this driver on them, e.g. into policies/human:")
    lines += [f"  python train_ildist.py --scenario {scenario} --goal {name} --data-dir {out_dir} "
              f"--policy-dir policies/human --no-drive-check" for name in goals[scenario]]
    return lines


