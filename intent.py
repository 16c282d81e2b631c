"""Intent inference (Problem 4), the library part: how a drive's steps become a goal.

Pure NumPy (no TensorFlow): `intent_inference.py` and the report both call these. Every
function takes per-step log-likelihoods `log_likelihood`, an (N, G) array with
log P(a_t | o_t, g) of step t's recorded action under goal g's Gaussian (ILDIST) policy,
together with `drive`, the (N,) index of the drive (episode) each step belongs to, and
`counted`, an (N,) mask of the steps that count (in the intersection: those approaching
it). The rows of one drive must be in time order; drives may interleave (the rows of N
lockstep episodes, time-major, are fine).

Two rules turn a drive's counted steps into per-goal scores; the prediction is the goal of
the highest score (-1 where the drive has no counted step):

- `posterior` (the course's, the default): the sum over the steps of P(g | o_t, a_t), the
  per-step Bayes posterior with a uniform prior. Each step casts one vote of total weight
  1, split between the goals; a step whose action tells the goals apart no better than
  another weighs just as much.
- `loglik`: the sum over the steps of log P(a_t | o_t, g). With a uniform prior and the
  goal fixed through the drive, and the steps independent given the goal, this is the log
  of the Bayes posterior of the goal given the whole approach, up to a constant that is
  the same for every goal: P(g | o_1..T, a_1..T) is proportional to prod_t P(a_t | o_t, g).
  A step the policies find telling (an action that is likely under one goal and very
  unlikely under the others) counts for much more than a step where they agree.

`knowing_positions` says how early each rule knows: the first counted step from which the
running prediction (the argmax of the score summed so far) stays the true goal to the end
of the counted stretch, and where the car was then (for the intersection, y - iy: minus
the metres before the crossing).
"""
from __future__ import annotations

import os

import numpy as np

from carlo.scenarios.intersection import approaching_intersection
from utils import gaussian_log_density, goals, obs_sizes, split_drives

RULES = ("posterior", "loglik")
RULE_DESCRIPTIONS = {
    "posterior": "sums P(g | o, a)",
    "loglik": "sums log P(a | o, g)",
}
KNOWS_EARLY = 5.0  # m: "knows early" is knowing the goal at least this far before the crossing


# ---- which steps count, and where they are -----------------------------------------------
def scored_steps(scenario: str, obs: np.ndarray) -> np.ndarray:
    """Which observations count towards the overall prediction: in the intersection those
    approaching it (spec section 4); the other scenarios have none, so every step counts."""
    if scenario == "intersection":
        obs = np.asarray(obs)
        return approaching_intersection(obs[:, 0], obs[:, 1], obs[:, 4])
    return np.ones(len(obs), dtype=bool)


def crossing_offsets(scenario: str, obs: np.ndarray) -> np.ndarray:
    """y - iy of each intersection observation: the car's distance past the crossing's
    centre line (negative: metres before it). NaN in the other scenarios (no crossing)."""
    obs = np.asarray(obs, dtype=np.float64)
    if scenario == "intersection":
        return obs[:, 1] - obs[:, 4]
    return np.full(len(obs), np.nan)


# ---- per-step log-likelihoods ------------------------------------------------------------
def log_likelihoods(actions, means, covariances) -> np.ndarray:
    """(N, G) log P(a_n | o_n, g): actions (N, 2), means (N, G, 2), covariances (N, G, 2, 2)."""
    actions = np.asarray(actions, dtype=np.float64)
    return gaussian_log_density(actions[:, None, :], means, covariances)


def counted_log_likelihoods(gaussians, obs, actions, counted, num_goals: int) -> np.ndarray:
    """(N, G) log-likelihoods of the counted rows, 0 elsewhere (never read by the rules).

    `gaussians(obs)` gives the goals' means (M, G, 2) and covariances (M, G, 2, 2) at M
    observations (`intent_inference.GoalPolicies.gaussians`); it is called once, on all the
    counted rows together, and not at all when none counts."""
    obs, counted = np.asarray(obs), np.asarray(counted, dtype=bool)
    result = np.zeros((len(obs), num_goals))
    if counted.any():
        means, covariances = gaussians(obs[counted])
        result[counted] = log_likelihoods(np.asarray(actions)[counted], means, covariances)
    return result


def step_scores(log_likelihood, rule: str = "posterior") -> np.ndarray:
    """(N, G) what each step adds to the score under `rule`: P(g | o, a) (the softmax of the
    row, by log-sum-exp as utils.goal_posterior) or log P(a | o, g) itself."""
    log_likelihood = _check_log_likelihood(log_likelihood)
    _check_rule(rule)
    if rule == "loglik":
        return log_likelihood.copy()
    largest = log_likelihood.max(axis=1, keepdims=True)
    log_evidence = largest + np.log(np.exp(log_likelihood - largest).sum(axis=1, keepdims=True))
    return np.exp(log_likelihood - log_evidence)


# ---- the rules ---------------------------------------------------------------------------
def drive_scores(log_likelihood, drive, counted=None, num_drives: int | None = None,
                 rule: str = "posterior"):
    """Per-drive scores (D, G) and predictions (D,) under `rule` ('posterior' or 'loglik').

    log_likelihood (N, G), drive (N,) in 0..D-1, counted (N,) bool (default: every step).
    A drive's score is the sum of its counted steps' `step_scores`, added in row order; its
    prediction the argmax (the first goal on a tie), -1 where no step of it counted."""
    log_likelihood, drive, counted, num_drives = _check_steps(log_likelihood, drive, counted,
                                                              num_drives)
    scores = np.zeros((num_drives, log_likelihood.shape[1]))
    rows = np.flatnonzero(counted)
    np.add.at(scores, drive[rows], step_scores(log_likelihood[rows], rule))
    any_counted = np.bincount(drive[rows], minlength=num_drives) > 0
    predictions = np.where(any_counted, np.argmax(scores, axis=1), -1)
    return scores, predictions


def running_predictions(log_likelihood, drive, counted=None, num_drives: int | None = None,
                        rule: str = "posterior"):
    """The prediction after each counted step: (rows, predictions), where `rows` are the
    indices of the counted rows grouped by drive (drive 0's first, each in time order) and
    `predictions` the argmax of the drive's score summed up to and including that row. The
    last one of each drive is `drive_scores`' prediction."""
    log_likelihood, drive, counted, num_drives = _check_steps(log_likelihood, drive, counted,
                                                              num_drives)
    rows = np.flatnonzero(counted)
    rows = rows[np.argsort(drive[rows], kind="stable")]
    contributions = step_scores(log_likelihood[rows], rule)
    starts = np.searchsorted(drive[rows], np.arange(num_drives))
    predictions = np.empty(len(rows), dtype=np.int64)
    for begin, end in zip(starts, np.append(starts[1:], len(rows))):
        if end > begin:  # a sequential sum, in the order drive_scores adds
            predictions[begin:end] = np.argmax(np.cumsum(contributions[begin:end], axis=0), axis=1)
    return rows, predictions


def knowing_positions(log_likelihood, drive, true_goals, where, counted=None,
                      rule: str = "posterior") -> np.ndarray:
    """(D,) where each drive comes to know its goal: `where` (N,) (for the intersection
    `crossing_offsets`, y - iy) at the first counted step after which the running
    prediction stays equal to true_goals[d] through the drive's last counted step. NaN
    where the final prediction is wrong or no step counted."""
    true_goals = np.asarray(true_goals, dtype=np.int64)
    where = np.asarray(where, dtype=np.float64)
    num_drives = len(true_goals)
    rows, predictions = running_predictions(log_likelihood, drive, counted, num_drives, rule)
    if where.shape != (np.shape(log_likelihood)[0],):
        raise ValueError(f"where {where.shape}: expected one value per step, "
                         f"({np.shape(log_likelihood)[0]},)")
    result = np.full(num_drives, np.nan)
    drives = np.asarray(drive, dtype=np.int64)[rows]
    wrong = predictions != true_goals[drives]
    starts = np.searchsorted(drives, np.arange(num_drives))
    for d, (begin, end) in enumerate(zip(starts, np.append(starts[1:], len(rows)))):
        if end == begin or wrong[end - 1]:
            continue
        misses = np.flatnonzero(wrong[begin:end])
        first = begin + (misses[-1] + 1 if len(misses) else 0)
        result[d] = where[rows[first]]
    return result


def knowing_summary(positions, early: float = KNOWS_EARLY):
    """(median, share early, never) of `knowing_positions` over all drives: the median with
    a drive that never knows counted as the latest (inf when that is the median), the
    share of drives that know at position <= -early, and how many never know."""
    positions = np.asarray(positions, dtype=np.float64)
    if len(positions) == 0:
        return float("nan"), float("nan"), 0
    never = np.isnan(positions)
    median = float(np.median(np.where(never, np.inf, positions)))
    share = float(np.mean(~never & (positions <= -early)))
    return median, share, int(never.sum())


def knowing_line(positions, early: float = KNOWS_EARLY) -> str:
    """The script's one-line summary of `knowing_positions` (y - iy in the intersection)."""
    median, share, never = knowing_summary(positions, early)
    if np.isnan(median):
        told = "no drives"
    elif np.isinf(median):
        told = "never (most drives never settle on their goal)"
    else:
        told = f"{median:+.2f} m"
    return (f"Knows the goal (the running prediction stays right from there on): median "
            f"y - iy = {told}; {round(share, 4)} of drives know it {early:g} m or more "
            f"before the crossing; {never} never")


# ---- demonstration files -----------------------------------------------------------------
def demonstration_files(scenario: str, data_dir: str) -> dict[str, str]:
    """{goal name: path} of the scenario's demonstration files that exist in data_dir."""
    paths = {name: os.path.join(data_dir, f"{scenario}_{name}.npy") for name in goals[scenario]}
    return {name: path for name, path in paths.items() if os.path.exists(path)}


def read_demonstrations(scenario: str, data_dir: str):
    """The drives of every goal's demonstration file in data_dir, stacked.

    Returns (data (N, obs + 2) float64, drive (N,), true_goals (D,), files {path: drives}).
    A file holds one goal's drives stacked without an episode column; utils.split_drives
    parts them (a position jump > 3 m starts a drive), so only intersection files can be
    read (ValueError otherwise). FileNotFoundError if no file of the scenario exists;
    ValueError for an unreadable or misshapen file, or one without drives."""
    found = demonstration_files(scenario, data_dir)
    if not found:
        expected = ", ".join(f"{scenario}_{name}.npy" for name in goals[scenario])
        raise FileNotFoundError(
            f"no demonstrations in {data_dir}: none of {expected} exists (make them with "
            f"`python collect_data.py --scenario {scenario} --goal <goal> --out {data_dir}`)")
    width = obs_sizes[scenario] + 2
    parts, drive_of, true_goals, files = [], [], [], {}
    for name, path in found.items():
        try:
            data = np.load(path)
        except (OSError, ValueError, EOFError) as err:
            raise ValueError(f"{path} is not a readable .npy file ({err})") from None
        if data.ndim != 2 or data.shape[1] != width or not np.issubdtype(data.dtype, np.number):
            raise ValueError(f"{path} holds a {data.dtype} array of shape {data.shape}: expected "
                             f"rows of {width} numbers (observation, then steering and throttle)")
        data = data.astype(np.float64)
        if not np.all(np.isfinite(data)):
            raise ValueError(f"{path} holds values that are not finite (NaN or infinity)")
        drives = split_drives(scenario, data)  # ValueError outside the intersection
        files[path] = len(drives)
        for part in drives:
            drive_of.append(np.full(len(part), len(true_goals), dtype=np.int64))
            true_goals.append(goals[scenario].index(name))
            parts.append(part)
    if not true_goals:
        raise ValueError(f"no drives in {', '.join(files)}: the files are empty")
    return (np.concatenate(parts), np.concatenate(drive_of), np.array(true_goals, dtype=np.int64),
            files)


# ---- checks ------------------------------------------------------------------------------
def _check_rule(rule: str):
    if rule not in RULES:
        raise ValueError(f"unknown rule {rule!r}: choose one of {', '.join(RULES)}")


def _check_log_likelihood(log_likelihood) -> np.ndarray:
    log_likelihood = np.asarray(log_likelihood, dtype=np.float64)
    if log_likelihood.ndim != 2 or log_likelihood.shape[1] < 1:
        raise ValueError(f"log-likelihoods {log_likelihood.shape}: expected (steps, goals)")
    if not np.all(np.isfinite(log_likelihood)):
        raise ValueError("log-likelihoods hold values that are not finite (NaN or infinity)")
    return log_likelihood


def _check_steps(log_likelihood, drive, counted, num_drives):
    log_likelihood = np.asarray(log_likelihood, dtype=np.float64)
    if log_likelihood.ndim != 2:
        raise ValueError(f"log-likelihoods {log_likelihood.shape}: expected (steps, goals)")
    n = len(log_likelihood)
    drive = np.asarray(drive)
    if drive.shape != (n,) or not np.issubdtype(drive.dtype, np.integer) or (n and drive.min() < 0):
        raise ValueError(f"drive {drive.shape} {drive.dtype}: expected {n} drive indices >= 0")
    drive = drive.astype(np.int64)
    counted = np.ones(n, dtype=bool) if counted is None else np.asarray(counted, dtype=bool)
    if counted.shape != (n,):
        raise ValueError(f"counted {counted.shape}: expected one flag per step, ({n},)")
    if num_drives is None:
        num_drives = int(drive.max()) + 1 if n else 0
    if n and drive.max() >= num_drives:
        raise ValueError(f"drive index {int(drive.max())} for {num_drives} drives")
    # only the counted rows are scored, so only they need finite log-likelihoods
    if not np.all(np.isfinite(log_likelihood[counted])):
        raise ValueError("log-likelihoods of counted steps are not finite (NaN or infinity)")
    return log_likelihood, drive, counted, int(num_drives)
