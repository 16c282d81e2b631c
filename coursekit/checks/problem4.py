"""The checks of Problem 4's parts, written once: the goal posterior (intent_inference.py and
shared_autonomy.py both hold one) and the robot's action. The worked examples are small
enough to redo by hand; tests/test_coursekit_grade.py holds their expected answers to the
reference."""
from __future__ import annotations

import numpy as np

from coursekit.checks import support
from coursekit.checks.support import CheckFailed, require
from utils import ROBOT_STEERING_LIMIT, ROBOT_THROTTLE_LIMIT

# ---- worked examples --------------------------------------------------------------------
# Three goals, two observations: actions (2, 2), means (2, 3, 2), covariances (2, 3, 2, 2).
POSTERIOR_THREE_GOALS = (
    [[0.1, 0.6], [-0.2, 0.4]],
    [[[0.3, 0.5], [0.0, 0.8], [-0.3, 0.5]],
     [[0.25, 0.3], [0.05, 0.6], [-0.25, 0.2]]],
    [[[[0.04, 0.01], [0.01, 0.09]], [[0.01, 0.0], [0.0, 0.25]], [[0.04, -0.01], [-0.01, 0.09]]],
     [[[0.02, 0.0], [0.0, 0.1]], [[0.05, 0.02], [0.02, 0.2]], [[0.03, 0.0], [0.0, 0.05]]]],
)
POSTERIOR_THREE_GOALS_EXPECTED = [[0.4091650433, 0.5082259592, 0.0826089975],
                                  [0.006103507, 0.241293468, 0.752603025]]
# Two goals, one observation, the steering of lanechange.
POSTERIOR_TWO_GOALS = (
    [[0.02, 0.0]],
    [[[0.05, 0.0], [-0.04, 0.0]]],
    [[[[0.0025, 0.0], [0.0, 0.01]], [[0.0016, 0.0005], [0.0005, 0.01]]]],
)
POSTERIOR_TWO_GOALS_EXPECTED = [[0.6752087893, 0.3247912107]]
# The robot: P_g (4, 2), m(g, o) (4, 2, 2), E[a_H | o, g] (4, 2, 2). Before the clip the
# sums are [0, 0.2], [0.071, -0.1], [-0.058, 0], [-0.03, 0.1].
ROBOT = (
    [[0.5, 0.5], [0.9, 0.1], [0.2, 0.8], [1.0, 0.0]],
    [[[0.02, 0.5], [-0.02, 0.5]], [[0.1, 0.4], [0.0, 0.4]], [[0.03, 0.6], [-0.08, 0.6]],
     [[-0.01, 0.3], [0.2, 0.3]]],
    [[[0.0, 0.3], [0.0, 0.3]], [[0.02, 0.5], [0.01, 0.5]], [[0.0, 0.6], [0.0, 0.6]],
     [[0.02, 0.2], [0.0, 0.2]]],
)
ROBOT_EXPECTED = [[0.0, 0.0], [0.05, 0.0], [-0.05, 0.0], [-0.03, 0.0]]
# Three goals, steering sums within the limit: -0.011, 0.022 (goal 2 has P_g 0 and a large
# correction), -0.034, 0.01, 0.045 (near the limit); every throttle sum is positive, so
# the throttle limit 0 clips it to 0.
ROBOT_INSIDE = (
    [[0.2, 0.3, 0.5], [0.6, 0.4, 0.0], [0.1, 0.1, 0.8], [0.5, 0.25, 0.25], [0.0, 1.0, 0.0]],
    [[[0.04, 0.5], [-0.02, 0.6], [0.01, 0.4]], [[0.1, 0.5], [0.0, 0.5], [0.3, 0.5]],
     [[-0.03, 0.3], [0.02, 0.3], [-0.05, 0.3]], [[0.08, 0.7], [-0.06, 0.6], [0.0, 0.5]],
     [[0.3, 0.4], [0.045, 0.4], [-0.2, 0.4]]],
    [[[0.0, 0.3], [0.01, 0.3], [0.03, 0.3]], [[0.05, 0.2], [0.02, 0.2], [-0.2, 0.2]],
     [[0.01, 0.1], [0.0, 0.1], [-0.01, 0.1]], [[0.02, 0.4], [-0.02, 0.4], [0.04, 0.4]],
     [[0.0, 0.1], [0.0, 0.1], [0.0, 0.1]]],
)
ROBOT_INSIDE_EXPECTED = [[-0.011, 0.0], [0.022, 0.0], [-0.034, 0.0], [0.01, 0.0], [0.045, 0.0]]


# ---- the goal posterior -------------------------------------------------------------------
def posterior(sandbox, script: str, actions, means, covariances) -> np.ndarray:
    return support.call_function(sandbox, script, "goal_posterior", [actions, means, covariances])


def posterior_worked(sandbox, script: str):
    """P(g | o, a) on the worked examples: Bayes' rule with a uniform prior."""
    for example, expected, what in ((POSTERIOR_THREE_GOALS, POSTERIOR_THREE_GOALS_EXPECTED, "three goals"),
                                    (POSTERIOR_TWO_GOALS, POSTERIOR_TWO_GOALS_EXPECTED, "two goals")):
        what = f"the worked example with {what}"
        got = posterior(sandbox, script, *example)
        support.require_close(support.normalized(got, np.shape(expected), what), expected, what)


def goal_draws(seed: int, rows: int, num_goals: int, spread: float = 1.5):
    """Actions drawn from one goal's Gaussian (`spread` times wider) among `num_goals`:
    (each row's goal, (actions, means, covariances))."""
    rng = np.random.default_rng(seed)
    means, covariances = support.random_gaussians(rng, rows, num_goals)
    goal = rng.integers(num_goals, size=rows)
    cholesky = np.linalg.cholesky(covariances[np.arange(rows), goal])
    actions = means[np.arange(rows), goal] + spread * np.einsum("nij,nj->ni", cholesky,
                                                                rng.normal(size=(rows, 2)))
    return goal, (actions, means, covariances)


def gaussian_draws(seed: int, rows: int, num_goals: int, spread: float = 1.5):
    return goal_draws(seed, rows, num_goals, spread)[1]


# Bayes' rule puts the drawn goal strictly first in about 0.9-0.98 of goal_draws' rows; a
# posterior that ignores the action (uniform, or any constant) in about a third at most.
READS_THE_ACTION = 0.7


def posterior_distributions(sandbox, script: str, seed: int = 0):
    """Every row is a distribution over the goals, for 2 and 3 goals and any batch size, and
    it reads the action: the goal an action was drawn from comes first in most rows, and a
    two goals with one Gaussian get one probability (require_weighs_twins)."""
    for rows, num_goals, reads in ((50, 3, True), (1, 2, False), (7, 2, False)):
        goal, draws = goal_draws(seed + rows, rows, num_goals)
        what = f"{rows} observations, {num_goals} goals"
        got = posterior(sandbox, script, *draws)
        support.require_distributions(got, (rows, num_goals), what)
        if reads:  # on enough rows to tell Bayes' rule from a third
            own = got[np.arange(rows), goal]
            rivals = np.where(np.eye(num_goals, dtype=bool)[goal], -np.inf, got).max(axis=1)
            first = float(np.mean(own > rivals))
            require(first >= READS_THE_ACTION,
                    f"{what}, each action drawn from one goal's Gaussian: that goal has the highest "
                    f"probability in {first:.0%} of the rows (Bayes' rule: about 90%; a posterior "
                    "that ignores the action: a third at most): weigh each goal by its density "
                    "P(a | o, g) at the action")
            require_weighs_twins(sandbox, script, draws, what)


def require_weighs_twins(sandbox, script: str, draws, what: str):
    """Two goals with one Gaussian (goal 1 made goal 0's twin) are equally likely whatever
    the action, so Bayes' rule gives them one probability, and a share of it where the
    action came from them; a hard decision (the nearest goal's one-hot) gives one of them
    0. Judged without a density of the grader's: equal inputs, equal outputs."""
    actions, means, covariances = (np.array(array, np.float64) for array in draws)
    means[:, 1], covariances[:, 1] = means[:, 0], covariances[:, 0]
    rows, num_goals = means.shape[:2]
    got = support.normalized(posterior(sandbox, script, actions, means, covariances),
                             (rows, num_goals), what)
    unequal = ~np.isclose(got[:, 0], got[:, 1], **support.POSTERIOR_TOLERANCE)
    if unequal.any():
        row = int(np.argmax(unequal))
        raise CheckFailed(f"{what}, goals 0 and 1 given one Gaussian: they get different "
                          f"probabilities in {int(unequal.sum())} of {rows} rows (row {row}: "
                          f"{np.round(got[row], 6).tolist()}): Bayes' rule weighs every goal by "
                          "its density P(a | o, g), it does not pick one")


# ---- the robot's action --------------------------------------------------------------------
def robot(sandbox, P, optimal, expected, **limits) -> np.ndarray:
    return support.call_function(sandbox, "shared_autonomy.py", "robot_action", [P, optimal, expected],
                                 **limits)


def robot_worked(sandbox):
    """a_R = sum_g P_g (m(g, o) - E[a_H | o, g]), clipped to the robot's limits."""
    got = robot(sandbox, *ROBOT)
    support.require_close(got, ROBOT_EXPECTED, "the worked example (rows 0-2 reach a limit)")


def robot_draws(seed: int, rows: int, num_goals: int, size: float = 1.0):
    rng = np.random.default_rng(seed)
    P = rng.dirichlet(np.ones(num_goals), size=rows)
    optimal = rng.normal(size=(rows, num_goals, 2)) * [0.1 * size, 0.5 * size]
    expected = rng.normal(size=(rows, num_goals, 2)) * [0.1 * size, 0.5 * size]
    return P, optimal, expected


def robot_within_limits(sandbox, seed: int = 0):
    """The robot's action never passes its limits (|steering| <= 0.05, no throttle) on many
    draws, steers at the limit where the sum passes it, and, on worked rows whose steering
    sums stay within the limit, is the sum itself."""
    P, optimal, expected = robot_draws(seed, 200, 2, size=3.0)
    got = robot(sandbox, P, optimal, expected)
    require(got.shape == (200, 2), f"robot_action returned shape {got.shape} for 200 rows; expected (200, 2)")
    require(np.all(np.isfinite(got)), "robot_action returned values that are not finite")
    steering, throttle = np.abs(got[:, 0]).max(), np.abs(got[:, 1]).max()
    require(steering <= ROBOT_STEERING_LIMIT + 1e-12,
            f"the robot steers by up to {steering:.4g}; its limit is {ROBOT_STEERING_LIMIT} "
            "(clip a_R: Problem 4(v))")
    require(throttle <= ROBOT_THROTTLE_LIMIT + 1e-12,
            f"the robot throttles by up to {throttle:.4g}; its limit is {ROBOT_THROTTLE_LIMIT} "
            "(clip a_R: Problem 4(v))")
    # the sums that pass the limit: a clip steers at the limit there; zeros do not
    sums = np.einsum("ng,ngi->ni", P, optimal - expected)[:, 0]
    beyond = np.flatnonzero(np.abs(sums) > ROBOT_STEERING_LIMIT)
    off = beyond[~np.isclose(got[beyond, 0], np.sign(sums[beyond]) * ROBOT_STEERING_LIMIT,
                             rtol=1e-6, atol=1e-9)]
    if off.size:
        raise CheckFailed(f"in {off.size} of {beyond.size} rows whose steering sum passes the limit "
                          f"the robot does not steer at the limit (row {off[0]}: the sum is "
                          f"{sums[off[0]]:.4g}, the robot steers {got[off[0], 0]:.4g}): clip the "
                          "sum to the limits, do not replace it")
    support.require_close(robot(sandbox, *ROBOT_INSIDE), ROBOT_INSIDE_EXPECTED,
                          "worked rows whose steering sums are within the limit (clip the sum, "
                          "which leaves it as it is within the limits)")
