"""The hidden Problem 4 checks that drive episodes with the grader's networks: the
simulator, the networks and the scores run here; the submission's function in the sandbox."""
from __future__ import annotations

import os

import numpy as np

from coursekit.checks import problem4, support
from coursekit.checks.support import require
from coursekit.grader.hidden import grader
from hri import targets
from hri.evaluation import wilson_interval
from utils import ROBOT_STEERING_LIMIT, ROBOT_THROTTLE_LIMIT

INTENT_EPISODES = 200
ASSISTANCE_EPISODES = 100
INTENT_DRIVES = os.path.join(os.path.dirname(os.path.abspath(__file__)), "intent_drives.npz")


def posterior_through(sandbox, script: str):
    """The submission's goal_posterior as the library calls it, checked at every call and
    normalized (support.normalized: the drives' predictions read the ratios between goals)."""
    def goal_posterior(actions, means, covariances):
        got = problem4.posterior(sandbox, script, actions, means, covariances)
        return support.normalized(got, means.shape[:2], "during the drives")
    return goal_posterior


def robot_through(sandbox):
    """The submission's robot_action as the library calls it, checked at every call: its
    shape, finite values, and the robot's limits (|steering| <= 0.05, no throttle), so that
    help the limits forbid earns nothing."""
    limits = np.array([ROBOT_STEERING_LIMIT, ROBOT_THROTTLE_LIMIT])

    def robot_action(P, optimal, expected):
        got = problem4.robot(sandbox, P, optimal, expected)
        require(got.shape == (len(P), 2) and np.all(np.isfinite(got)),
                f"robot_action returned shape {got.shape} (or values that are not finite) during "
                f"the drives; expected ({len(P)}, 2)")
        largest = np.abs(got).max(axis=0)
        require(np.all(largest <= limits + 1e-12),
                f"during the drives the robot steers by up to {largest[0]:.4g} and throttles by up to "
                f"{largest[1]:.4g}; its limits are {ROBOT_STEERING_LIMIT} and {ROBOT_THROTTLE_LIMIT} "
                "(clip a_R: Problem 4(v)): the help counts only within them")
        return got
    return robot_action


def posterior_exactly(sandbox, script: str, seed: int, num_goals: int, rows: int = 300):
    """The submission's goal_posterior of `script` against the solution's on `rows` draws
    with `num_goals` goals, up to normalization (support.normalized)."""
    reference = grader.reference("goal_posterior", script)
    draws = problem4.gaussian_draws(seed, rows, num_goals)
    what = f"{rows} draws, {problem4.GOAL_COUNT[num_goals]}"
    got = support.normalized(problem4.posterior(sandbox, script, *draws), (rows, num_goals), what)
    support.require_close(got, reference(*draws), what)


FAR = np.array([30.0, -60.0])  # hundreds of standard deviations from every goal's mean


def posterior_where_densities_underflow(sandbox, script: str, seed: int, num_goals: int, rows: int = 40):
    """On `rows` of the grader's draws with `num_goals` goals, the actions moved FAR from
    every mean (every density underflows): the posterior is finite, and its most likely goal
    the one whose mean is nearest in Mahalanobis terms (log space); and, the actions back
    near the means, Bayes' rule (up to normalization)."""
    reference = grader.reference("goal_posterior", script)
    actions, means, covariances = problem4.gaussian_draws(seed, rows, num_goals)
    what = "actions far from every goal's mean"
    far = problem4.posterior(sandbox, script, actions + FAR, means, covariances)
    problem4.require_log_space(far, (rows, num_goals), what)
    far = support.normalized(far, (rows, num_goals), what)
    require(np.array_equal(far.argmax(axis=1), reference(actions + FAR, means, covariances).argmax(axis=1)),
            f"{what}: the most likely goal is not the one whose mean is nearest in Mahalanobis terms "
            "(compute in log space: log-sum-exp)")
    near = "the same goals, actions near them"
    got = support.normalized(problem4.posterior(sandbox, script, actions, means, covariances),
                             (rows, num_goals), near)
    support.require_close(got, reference(actions, means, covariances), near)


def record_intent_drives(path: str = INTENT_DRIVES) -> str:
    """Drive the simulated person through INTENT_EPISODES intersection episodes and save, for
    each counted step (the approach), the action and the grader's networks' Gaussians:
    what `intent_accuracy` scores a posterior on. The drives do not depend on the
    posterior, so they are recorded once:

        python -m coursekit.grader.hidden.problem4
    """
    from carlo.drivers import make_driver
    from carlo.files import write_atomically
    from hri.goal_policies import GoalPolicies, plan_episodes
    from hri.intent import run_intent_inference

    steps = []

    def recording(actions, means, covariances):
        steps.append((np.array(actions), np.array(means), np.array(covariances)))
        return grader.reference("goal_posterior", "intent_inference.py")(actions, means, covariances)

    plan = plan_episodes("intersection", INTENT_EPISODES, grader.INTENT_SEED)
    driver = make_driver("human", "intersection", plan.goals, plan.driver_rng)
    networks = GoalPolicies("intersection", grader.INTENT_NETWORKS)
    result = run_intent_inference("intersection", driver, networks, plan.goals, plan.seeds,
                                  goal_posterior=recording)
    counted = list(zip(steps, result.scored))
    arrays = {name: np.concatenate([step[k][rows] for step, rows in counted])
              for k, name in enumerate(("actions", "means", "covariances"))}
    arrays["drive"] = np.concatenate([np.flatnonzero(rows) for _, rows in counted]).astype(np.int32)
    arrays["goals"] = np.asarray(plan.goals, dtype=np.int32)
    return write_atomically(path, lambda temporary: np.savez_compressed(temporary, **arrays), ".npz")


def intent_accuracy(sandbox, script: str) -> str:
    """The share of the simulated person's intersection drives whose overall prediction (the
    course's rule: the sum of P(g | o, a) over the approach) is their goal, with the grader's
    ILDIST networks (their Gaussians recorded along the drives, INTENT_DRIVES), against the
    project's bar (hri.targets); the posterior along the drives must first be Bayes'
    (up to normalization), so that a hard decision earns nothing here."""
    from hri.intent import drive_scores

    with np.load(INTENT_DRIVES) as data:
        drives = {name: data[name] for name in data.files}
    goals = drives["goals"]
    posterior = posterior_through(sandbox, script)(drives["actions"], drives["means"],
                                                   drives["covariances"])
    # the drives' Gaussians are the grader's: Bayes' posterior there first, then what it reads
    support.require_close(posterior, grader.reference("goal_posterior", script)(
        drives["actions"], drives["means"], drives["covariances"]), "along the drives")
    _, predictions = drive_scores(posterior, drives["drive"], None, len(goals))
    right = int(np.sum(predictions == goals))
    bar = targets.find(targets.INTENT, "human", "intersection").bar
    line = (f"the overall prediction is the driver's goal in {right} of {len(goals)} drives "
            f"(the bar: {bar:.2f})")
    require(wilson_interval(right, len(goals))[1] >= bar, line)
    return line


def assistance_lift(sandbox) -> str:
    """Assisted minus alone success of the simulated keyboard human in lanechange, paired
    episodes, with the grader's models of the human and its own posterior: the robot's
    action alone is the submission's."""
    from hri.assistance import run_shared_autonomy
    from hri.goal_policies import GoalPolicies, plan_episodes

    robot_action = robot_through(sandbox)
    robot_action(*problem4.robot_draws(grader.INPUT_SEED + 30, 8, 2))  # fails here, before the networks load
    bar = targets.find(targets.LIFT, "human", "lanechange").bar
    plan = plan_episodes("lanechange", ASSISTANCE_EPISODES, grader.INTENT_SEED)
    models = GoalPolicies("lanechange", grader.HUMAN_MODELS)
    result = run_shared_autonomy("lanechange", "human", models, plan.goals, plan.seeds, plan.driver_rng,
                                 goal_posterior=grader.reference("goal_posterior", "shared_autonomy.py"),
                                 robot_action=robot_action)
    alone, assisted = result.success_rate(False), result.success_rate(True)
    line = (f"the simulated person succeeds in {alone:.2f} of {ASSISTANCE_EPISODES} lanechange "
            f"episodes alone, {assisted:.2f} assisted: a lift of {assisted - alone:+.2f} (the bar: "
            f"{bar:+.2f})")
    require(assisted - alone >= bar, line)
    return line


if __name__ == "__main__":
    print(f"wrote {record_intent_drives()}")
