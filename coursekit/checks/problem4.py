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
# Actions so far from every goal's mean that every density underflows to 0 (log N about
# -800 to -1600; a double holds down to about exp(-745)), while the ratios between the
# goals stay moderate: only log space (log-sum-exp) gives these posteriors.
POSTERIOR_UNDERFLOW_THREE_GOALS = (
    [[0.0, 0.6], [-0.1, 0.3]],
    [[[0.45, 0.6], [0.0, 0.1495], [-0.451, 0.6]],
     [[-0.1, -0.6], [0.775, 0.3], [-0.1, 1.2]]],
    [[[[1e-4, 0.0], [0.0, 1e-4]], [[1e-4, 0.0], [0.0, 1e-4]], [[1e-4, 0.0], [0.0, 1e-4]]],
     [[[4e-4, 0.0], [0.0, 4e-4]], [[4e-4, 1e-4], [1e-4, 4e-4]], [[4.1e-4, 0.0], [0.0, 4e-4]]]],
)
POSTERIOR_UNDERFLOW_THREE_GOALS_EXPECTED = [[0.8957995661, 0.0942986326, 0.0099018013],
                                            [0.5030237135, 0.0001248769, 0.4968514096]]
POSTERIOR_UNDERFLOW_TWO_GOALS = (
    [[0.3, 0.0], [-0.25, 0.1]],
    [[[0.02, 0.0], [0.0195, 0.0]], [[-0.05, 0.1], [-0.0475, 0.1]]],
    [[[[2.5e-5, 0.0], [0.0, 1e-2]], [[2.5e-5, 0.0], [0.0, 1e-2]]],
     [[[2.5e-5, 0.0], [0.0, 1e-2]], [[2.55e-5, 1e-5], [1e-5, 1e-2]]]],
)
POSTERIOR_UNDERFLOW_TWO_GOALS_EXPECTED = [[0.996334068, 0.003665932], [0.9874976558, 0.0125023442]]
# By goal count: the worked example and its answer, and the one where every density
# underflows. The intersection has three goals; lanechange and circularroad, where shared
# autonomy runs, two.
WORKED_POSTERIORS = {3: (POSTERIOR_THREE_GOALS, POSTERIOR_THREE_GOALS_EXPECTED),
                     2: (POSTERIOR_TWO_GOALS, POSTERIOR_TWO_GOALS_EXPECTED)}
UNDERFLOW_POSTERIORS = {3: (POSTERIOR_UNDERFLOW_THREE_GOALS, POSTERIOR_UNDERFLOW_THREE_GOALS_EXPECTED),
                        2: (POSTERIOR_UNDERFLOW_TWO_GOALS, POSTERIOR_UNDERFLOW_TWO_GOALS_EXPECTED)}
GOAL_COUNT = {3: "three goals", 2: "two goals"}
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
# Two goals (shared autonomy's scenarios have two), steering sums within the limit:
# -0.016, 0.02 (goal 1 has P_g 0 and a large correction), -0.01, 0.045 (near the limit),
# -0.029; every throttle sum is positive, so the throttle limit 0 clips it to 0.
ROBOT_INSIDE = (
    [[0.2, 0.8], [1.0, 0.0], [0.5, 0.5], [0.0, 1.0], [0.7, 0.3]],
    [[[0.04, 0.5], [-0.02, 0.6]], [[0.03, 0.4], [0.3, 0.5]], [[-0.03, 0.3], [0.02, 0.3]],
     [[0.3, 0.4], [0.045, 0.4]], [[-0.05, 0.7], [0.02, 0.6]]],
    [[[0.0, 0.3], [0.01, 0.3]], [[0.01, 0.2], [-0.2, 0.2]], [[0.01, 0.1], [0.0, 0.1]],
     [[0.0, 0.1], [0.0, 0.1]], [[0.0, 0.4], [0.0, 0.4]]],
)
ROBOT_INSIDE_EXPECTED = [[-0.016, 0.0], [0.02, 0.0], [-0.01, 0.0], [0.045, 0.0], [-0.029, 0.0]]


# ---- the goal posterior -------------------------------------------------------------------
def posterior(sandbox, script: str, actions, means, covariances) -> np.ndarray:
    return support.call_function(sandbox, script, "goal_posterior", [actions, means, covariances])


def posterior_worked(sandbox, script: str, num_goals: int):
    """P(g | o, a) on the worked example with `num_goals` goals: Bayes' rule with a uniform
    prior, up to normalization."""
    example, expected = WORKED_POSTERIORS[num_goals]
    what = f"the worked example with {GOAL_COUNT[num_goals]}"
    got = posterior(sandbox, script, *example)
    support.require_close(support.normalized(got, np.shape(expected), what), expected, what)


def require_log_space(got, shape, what: str):
    """The posterior where every density underflows (UNDERFLOW_POSTERIORS, or the grader's
    far draws) is finite: a posterior of densities divides 0 by 0 there."""
    got = np.asarray(got, np.float64)
    finite = np.isfinite(got).all(axis=-1) if got.ndim else np.isfinite(got)
    if got.shape == tuple(shape) and not np.all(finite):
        row = int(np.argmin(finite))
        raise CheckFailed(f"{what}: goal_posterior returned values that are not finite (row {row}: "
                          f"{got[row].tolist()}) where every density P(a | o, g) underflows to 0 "
                          "(log N about -1000): 0 / 0 is NaN. Compute in log space: log-densities, "
                          "then log-sum-exp over the goals")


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
# posterior that ignores the action (uniform, or any constant) in one row of G at most (a
# third with three goals, a half with two).
READS_THE_ACTION = 0.7


def posterior_distributions(sandbox, script: str, num_goals: int, seed: int = 0):
    """Every row is a distribution over the `num_goals` goals, for any batch size; it reads
    the action (posterior_reads_the_action); and where every density underflows (the
    worked example of UNDERFLOW_POSTERIORS) it is still Bayes' rule: log space."""
    for rows in (50, 1, 7):
        _, draws = goal_draws(seed + rows, rows, num_goals)
        support.require_distributions(posterior(sandbox, script, *draws), (rows, num_goals),
                                      f"{rows} observations, {GOAL_COUNT[num_goals]}")
    posterior_reads_the_action(sandbox, script, num_goals, seed)
    example, expected = UNDERFLOW_POSTERIORS[num_goals]
    what = f"the worked example with {GOAL_COUNT[num_goals]} where every density underflows"
    got = posterior(sandbox, script, *example)
    require_log_space(got, np.shape(expected), what)
    support.require_distributions(got, np.shape(expected), what)
    support.require_close(got, expected, what)


def posterior_reads_the_action(sandbox, script: str, num_goals: int, seed: int = 0, rows: int = 50):
    """Up to normalization, on `rows` actions each drawn from one of `num_goals` goals'
    Gaussians: that goal comes first in most rows, and two goals with one Gaussian get one
    probability (require_weighs_twins)."""
    goal, draws = goal_draws(seed + rows, rows, num_goals)
    what = f"{rows} observations, {GOAL_COUNT[num_goals]}"
    got = support.normalized(posterior(sandbox, script, *draws), (rows, num_goals), what)
    own = got[np.arange(rows), goal]
    rivals = np.where(np.eye(num_goals, dtype=bool)[goal], -np.inf, got).max(axis=1)
    first = float(np.mean(own > rivals))
    require(first >= READS_THE_ACTION,
            f"{what}, each action drawn from one goal's Gaussian: that goal has the highest "
            f"probability in {first:.0%} of the rows (Bayes' rule: about 90%; a posterior "
            f"that ignores the action: {1 / num_goals:.0%} at most): weigh each goal by its "
            "density P(a | o, g) at the action")
    require_weighs_twins(sandbox, script, goal, draws, what)


def require_weighs_twins(sandbox, script: str, goal, draws, what: str):
    """Two goals with one Gaussian are equally likely whatever the action, so Bayes' rule
    gives them one probability: in each row the goal its action was drawn from (`goal`)
    lends its Gaussian to the next goal, so the action stays near both (their densities do
    not underflow) and they split most of the row's probability; a hard decision (the nearest
    goal's one-hot) gives one of them 0. Judged without a density of the grader's: equal
    inputs, equal outputs."""
    actions, means, covariances = (np.array(array, np.float64) for array in draws)
    rows, num_goals = means.shape[:2]
    twin = (goal + 1) % num_goals
    means[np.arange(rows), twin] = means[np.arange(rows), goal]
    covariances[np.arange(rows), twin] = covariances[np.arange(rows), goal]
    got = support.normalized(posterior(sandbox, script, actions, means, covariances),
                             (rows, num_goals), what)
    unequal = ~np.isclose(got[np.arange(rows), goal], got[np.arange(rows), twin],
                          **support.POSTERIOR_TOLERANCE)
    if unequal.any():
        row = int(np.argmax(unequal))
        raise CheckFailed(f"{what}, two goals given one Gaussian (goals {goal[row]} and {twin[row]} "
                          f"in row {row}): they get different probabilities in {int(unequal.sum())} "
                          f"of {rows} rows (row {row}: {np.round(got[row], 6).tolist()}): Bayes' rule "
                          "weighs every goal by its density P(a | o, g), it does not pick one")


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
    two-goal draws, steers at the limit where the sum passes it, and, on worked rows whose
    steering sums stay within the limit, is the sum itself."""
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
    # Rows where every goal's steering correction m - E passes the limit on one side: any
    # weighting of them by P_g does too, so a clip steers at the limit there; zeros do not.
    corrections = (optimal - expected)[:, :, 0]
    side = np.sign(corrections[:, 0])
    beyond = np.flatnonzero(np.all(corrections * side[:, None] > ROBOT_STEERING_LIMIT, axis=1))
    off = beyond[~np.isclose(got[beyond, 0], side[beyond] * ROBOT_STEERING_LIMIT, rtol=1e-6, atol=1e-9)]
    if off.size:
        raise CheckFailed(f"in {off.size} of {beyond.size} rows whose steering sum passes the limit "
                          f"the robot does not steer at the limit (row {off[0]}: every goal's "
                          f"steering correction is {np.round(corrections[off[0]], 4).tolist()}, the "
                          f"robot steers {got[off[0], 0]:.4g}): clip the sum to the limits, do not "
                          "replace it")
    support.require_close(robot(sandbox, *ROBOT_INSIDE), ROBOT_INSIDE_EXPECTED,
                          "worked rows whose steering sums are within the limit (clip the sum, "
                          "which leaves it as it is within the limits)")
