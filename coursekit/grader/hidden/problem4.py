"""The hidden Problem 4 checks that drive episodes with the grader's networks: the
simulator, the networks and the scores run here; the submission's function in the sandbox."""
from __future__ import annotations

import os

import numpy as np

from coursekit.checks import problem4, support
from coursekit.checks.support import require
from coursekit.grader.hidden import grader
from analysis import targets
from hri.evaluation import wilson_interval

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
    def robot_action(P, optimal, expected):
        got = problem4.robot(sandbox, P, optimal, expected)
        require(got.shape == (len(P), 2) and np.all(np.isfinite(got)),
                f"robot_action returned shape {got.shape} (or values that are not finite) during "
                f"the drives; expected ({len(P)}, 2)")
        return got
    return robot_action


def posterior_exactly(sandbox, script: str, seed: int):
    """The submission's goal_posterior of `script` against the solution's on 300 draws with
    three goals and 300 with two, up to normalization (support.normalized)."""
    reference = grader.reference("goal_posterior", script)
    for offset, num_goals in ((0, 3), (1, 2)):
        draws = problem4.gaussian_draws(seed + offset, 300, num_goals)
        what = f"300 draws, {num_goals} goals"
        got = support.normalized(problem4.posterior(sandbox, script, *draws), (300, num_goals), what)
        support.require_close(got, reference(*draws), what)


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
    project's bar (analysis.targets); the posterior along the drives must first be Bayes'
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
