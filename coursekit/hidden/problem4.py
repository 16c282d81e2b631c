"""The hidden Problem 4 checks that drive episodes with the grader's networks: the
simulator, the networks and the scores run here; the submission's function in the sandbox."""
from __future__ import annotations

import numpy as np

from coursekit.checks import problem4, support
from coursekit.checks.support import require
from coursekit.hidden import grader
from hri import targets
from hri.evaluation import wilson_interval

INTENT_EPISODES = 200
ASSISTANCE_EPISODES = 100


def posterior_through(sandbox, script: str):
    """The submission's goal_posterior as the library calls it, checked at every call."""
    def goal_posterior(actions, means, covariances):
        got = problem4.posterior(sandbox, script, actions, means, covariances)
        support.require_distributions(got, means.shape[:2], "during the drives")
        return got
    return goal_posterior


def robot_through(sandbox):
    def robot_action(P, optimal, expected):
        got = problem4.robot(sandbox, P, optimal, expected)
        require(got.shape == (len(P), 2) and np.all(np.isfinite(got)),
                f"robot_action returned shape {got.shape} (or values that are not finite) during "
                f"the drives; expected ({len(P)}, 2)")
        return got
    return robot_action


def intent_accuracy(sandbox, script: str) -> str:
    """The share of the simulated person's intersection drives whose overall prediction (the
    course's rule: the sum of P(g | o, a) over the approach) is their goal, with the grader's
    ILDIST networks, against the project's bar (hri.targets)."""
    from carlo.drivers import make_driver
    from hri.goal_policies import GoalPolicies, plan_episodes
    from hri.intent import run_intent_inference

    goal_posterior = posterior_through(sandbox, script)
    goal_posterior(*[np.asarray(a) for a in problem4.POSTERIOR_THREE_GOALS])  # fails here, before the networks load
    bar = targets.find(targets.INTENT, "human", "intersection").bar
    plan = plan_episodes("intersection", INTENT_EPISODES, grader.INTENT_SEED)
    driver = make_driver("human", "intersection", plan.goals, plan.driver_rng)
    networks = GoalPolicies("intersection", grader.INTENT_NETWORKS)
    result = run_intent_inference("intersection", driver, networks, plan.goals, plan.seeds,
                                  goal_posterior=goal_posterior)
    right = int(np.sum(result.predictions == result.goals))
    high = wilson_interval(right, INTENT_EPISODES)[1]
    line = (f"the overall prediction is the driver's goal in {right} of {INTENT_EPISODES} drives "
            f"(the bar: {bar:.2f})")
    require(high >= bar, line)
    return line


def assistance_lift(sandbox) -> str:
    """Assisted minus alone success of the simulated keyboard human in lanechange, paired
    episodes, with the grader's models of the human and its own posterior: the robot's
    action alone is the submission's."""
    from hri.assistance import run_shared_autonomy
    from hri.goal_policies import GoalPolicies, plan_episodes

    robot_action = robot_through(sandbox)
    robot_action(*[np.asarray(a) for a in problem4.ROBOT])  # fails here, before the networks load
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
