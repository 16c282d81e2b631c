"""Intent inference (Problem 4), the library part: how a drive's steps become a goal.

`intent_inference.py` and the report both call these; no TensorFlow is imported here (the
goals' policies come in as an object with a `gaussians(obs)` method,
`goal_policies.GoalPolicies`), and neither the goal posterior P(g | o, a) nor a density is
computed here: the caller hands in its `goal_posterior(actions, means, covariances)` (the
script's, `intent_inference.goal_posterior`) and, for the `loglik` rule, its
`gaussian_nll(y, mean, cov)`, the per-sample -log N(y | mean, cov) of Problem 2(viii)
(`train_ildist.gaussian_nll`).

The rules sum per-step scores `steps`, an (N, G) array with what step t adds to goal g
(`step_scores`), together with `drive`, the (N,) index of the drive (episode) each step
belongs to, and `counted`, an (N,) mask of the steps that count (in the intersection:
those approaching it). The rows of one drive must be in time order; drives may interleave
(the rows of N lockstep episodes, time-major, are fine).

Two rules give the per-step scores; a drive's prediction is the goal of the highest sum
over its counted steps (-1 where the drive has no counted step):

- `posterior` (the course's, the default): the sum over the steps of P(g | o_t, a_t), the
  per-step Bayes posterior with a uniform prior (`goal_posterior`). Each step casts one
  vote of total weight 1, split between the goals; a step whose action tells the goals
  apart no better than another weighs just as much.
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
from dataclasses import dataclass, field

import numpy as np

import carlo
from carlo.files import save_figure
from carlo.scenarios.base import DT
from carlo.scenarios.intersection import IntersectionScenario, approaching_intersection
from utils import goals, obs_sizes, read_demonstration_file, split_drives

PLOT_EPISODES = 4  # Problem 4's --plot draws this many episodes
REPLAY_EPISODES = 3  # ... and its --visualize replays this many

RULES = ("posterior", "loglik")
RULE_DESCRIPTIONS = {
    "posterior": "sums P(g | o, a)",
    "loglik": "sums log P(a | o, g)",
}
KNOWS_EARLY = 5.0  # m: "knows early" is knowing the goal at least this far before the crossing


# ---- which steps count, and where they are -----------------------------------------------
def scored_steps(scenario: str, obs: np.ndarray) -> np.ndarray:
    """Which observations count towards the overall prediction: in the intersection those
    approaching it (approaching_intersection); the other scenarios have none, so every step
    counts."""
    if scenario == "intersection":
        return approaching_intersection(*IntersectionScenario.entries(
            np.asarray(obs), "x", "y", "intersection_y"))
    return np.ones(len(obs), dtype=bool)


def crossing_offsets(scenario: str, obs: np.ndarray) -> np.ndarray:
    """y - iy of each intersection observation: the car's distance past the crossing's
    centre line (negative: metres before it). NaN in the other scenarios (no crossing)."""
    obs = np.asarray(obs, dtype=np.float64)
    if scenario == "intersection":
        y, intersection_y = IntersectionScenario.entries(obs, "y", "intersection_y")
        return y - intersection_y
    return np.full(len(obs), np.nan)


# ---- per-step log-likelihoods ------------------------------------------------------------
def log_likelihoods(actions, means, covariances, gaussian_nll) -> np.ndarray:
    """(N, G) log P(a_n | o_n, g) = -gaussian_nll(a_n, mu_ng, S_ng): actions (N, 2), means
    (N, G, 2), covariances (N, G, 2, 2). `gaussian_nll(y, mean, cov)` is the caller's
    per-sample negative log-density (train_ildist.gaussian_nll), called once on the N * G
    rows as float64 NumPy arrays y (N G, 2), mean (N G, 2), cov (N G, 2, 2). A value that is
    not finite (a covariance that is not positive definite) is a ValueError."""
    _check_nll(gaussian_nll)
    means = np.asarray(means, dtype=np.float64)
    covariances = np.asarray(covariances, dtype=np.float64)
    n, num_goals = means.shape[:2]
    rows = np.broadcast_to(np.asarray(actions, dtype=np.float64)[:, None, :], means.shape)
    nll = gaussian_nll(rows.reshape(-1, 2), means.reshape(-1, 2), covariances.reshape(-1, 2, 2))
    result = -np.asarray(nll, dtype=np.float64).reshape(n, num_goals)
    if not np.all(np.isfinite(result)):
        raise ValueError("log P(a | o, g) is not finite for some steps: is every covariance "
                         "positive definite, every action and mean finite?")
    return result


def step_scores(actions, means, covariances, rule: str, goal_posterior=None,
                gaussian_nll=None) -> np.ndarray:
    """(N, G) what each step adds to its drive's score under `rule`: for 'posterior'
    P(g | o, a), `goal_posterior(actions, means, covariances)`; for 'loglik' log P(a | o, g),
    `log_likelihoods` with `gaussian_nll`. actions (N, 2), means (N, G, 2), covariances
    (N, G, 2, 2)."""
    _check_rule(rule)
    if rule == "loglik":
        return log_likelihoods(actions, means, covariances, gaussian_nll)
    if goal_posterior is None:
        raise ValueError("rule 'posterior' needs goal_posterior(actions, means, covariances), "
                         "the function that gives P(g | o, a)")
    return np.asarray(goal_posterior(actions, means, covariances), dtype=np.float64)


def counted_step_scores(gaussians, obs, actions, counted, num_goals: int, rules=RULES,
                        goal_posterior=None, gaussian_nll=None) -> dict:
    """{rule: (N, G) `step_scores` of the counted rows, 0 elsewhere (never read by the
    rules)} for each of `rules`.

    `gaussians(obs)` gives the goals' means (M, G, 2) and covariances (M, G, 2, 2) at M
    observations (`goal_policies.GoalPolicies.gaussians`); it is called once, on all the
    counted rows together, and not at all when none counts."""
    obs, counted = np.asarray(obs), np.asarray(counted, dtype=bool)
    for rule in rules:
        _check_rule(rule)
    result = {rule: np.zeros((len(obs), num_goals)) for rule in rules}
    if counted.any():
        means, covariances = gaussians(obs[counted])
        for rule in rules:
            result[rule][counted] = step_scores(np.asarray(actions)[counted], means, covariances,
                                                rule, goal_posterior, gaussian_nll)
    return result


# ---- the rules ---------------------------------------------------------------------------
def drive_scores(steps, drive, counted=None, num_drives: int | None = None):
    """Per-drive scores (D, G) and predictions (D,) from per-step scores.

    steps (N, G) `step_scores` of one rule, drive (N,) in 0..D-1, counted (N,) bool
    (default: every step). A drive's score is the sum of its counted steps' scores, added
    in row order; its prediction the argmax (the first goal on a tie), -1 where no step of
    it counted."""
    steps, drive, counted, num_drives = _check_steps(steps, drive, counted, num_drives)
    scores = np.zeros((num_drives, steps.shape[1]))
    rows = np.flatnonzero(counted)
    np.add.at(scores, drive[rows], steps[rows])
    any_counted = np.bincount(drive[rows], minlength=num_drives) > 0
    predictions = np.where(any_counted, np.argmax(scores, axis=1), -1)
    return scores, predictions


def running_predictions(steps, drive, counted=None, num_drives: int | None = None):
    """The prediction after each counted step: (rows, predictions), where `rows` are the
    indices of the counted rows grouped by drive (drive 0's first, each in time order) and
    `predictions` the argmax of the drive's per-step scores `steps` summed up to and
    including that row. The last one of each drive is `drive_scores`' prediction."""
    steps, drive, counted, num_drives = _check_steps(steps, drive, counted, num_drives)
    rows = np.flatnonzero(counted)
    rows = rows[np.argsort(drive[rows], kind="stable")]
    contributions = steps[rows]
    starts = np.searchsorted(drive[rows], np.arange(num_drives))
    predictions = np.empty(len(rows), dtype=np.int64)
    for begin, end in zip(starts, np.append(starts[1:], len(rows))):
        if end > begin:  # a sequential sum, in the order drive_scores adds
            predictions[begin:end] = np.argmax(np.cumsum(contributions[begin:end], axis=0), axis=1)
    return rows, predictions


def knowing_positions(steps, drive, true_goals, where, counted=None) -> np.ndarray:
    """(D,) where each drive comes to know its goal: `where` (N,) (for the intersection
    `crossing_offsets`, y - iy) at the first counted step after which the running
    prediction of the per-step scores `steps` (N, G) stays equal to true_goals[d] through
    the drive's last counted step. NaN where the final prediction is wrong or no step
    counted."""
    true_goals = np.asarray(true_goals, dtype=np.int64)
    where = np.asarray(where, dtype=np.float64)
    num_drives = len(true_goals)
    rows, predictions = running_predictions(steps, drive, counted, num_drives)
    if where.shape != (np.shape(steps)[0],):
        raise ValueError(f"where {where.shape}: expected one value per step, "
                         f"({np.shape(steps)[0]},)")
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
    """The script's one-line summary of `knowing_positions` (y - iy in the intersection),
    in words: how far before (or past) the crossing's centre the drives know their goal."""
    median, share, never = knowing_summary(positions, early)
    if np.isnan(median):
        told = "no drives"
    elif np.isinf(median):
        told = "never, for most drives (their running prediction does not settle on their goal)"
    else:
        told = f"a median {abs(median):.2f} m {'before' if median < 0 else 'past'} the crossing"
    return (f"Knows the goal (the running prediction is the drive's goal from there on): "
            f"{told}; {round(share, 4)} of drives know it {early:g} m or more "
            f"before the crossing; {never} never")


def score_text(scenario: str, rule: str) -> str:
    """How the overall prediction is made, in words, for the scripts' first line."""
    summand = ("P(g | o, a), the probability of goal g given the step's observation o and "
               "action a" if rule == "posterior" else
               "log P(a | o, g), the log-likelihood of the step's action a under goal g's "
               "policy at observation o")
    return (f"each goal g's score sums {summand}, over {counted_text(scenario)}; the overall "
            "prediction is the goal with the highest score")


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
            f"no demonstrations in {data_dir}: none of {expected} exists (record your own "
            f"drives with `python play.py --scenario {scenario} --record {data_dir}`, or make "
            f"the simulated person's with `python collect_data.py --scenario {scenario} --goal "
            f"<goal> --out {data_dir}`)")
    parts, drive_of, true_goals, files = [], [], [], {}
    for name, path in found.items():
        data = read_demonstration_file(scenario, path)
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


# ---- runs: a simulated driver in lockstep, or recorded drives ---------------------------
@dataclass
class IntentResult:
    scenario: str
    goals: np.ndarray  # (N,) the driver's goal per episode
    seeds: np.ndarray
    predictions: np.ndarray  # (N,) argmax of the score; -1 where no step was scored
    scores: np.ndarray  # (N, G) the scores of `rule` (the summed posteriors by default)
    steps: np.ndarray  # (N,) episode lengths
    reached_goal: np.ndarray  # (N,) the target reached (-1: none)
    posteriors: np.ndarray = field(repr=False)  # (steps, N, G): P(g | o_t, a_t)
    scored: np.ndarray = field(repr=False)  # (steps, N) bool
    poses: np.ndarray = field(repr=False)  # (steps + 1, N, 3)
    log_likelihoods: np.ndarray | None = field(default=None, repr=False)  # (steps, N, G)
    offsets: np.ndarray | None = field(default=None, repr=False)  # (steps, N) y - iy
    rule: str = "posterior"

    @property
    def accuracy(self) -> float:
        return float(np.mean(self.predictions == self.goals))

    def step_scores(self, rule: str | None = None) -> np.ndarray:
        """(steps, N, G) what each step adds under `rule` (default the result's): the
        posteriors for 'posterior', the log-likelihoods for 'loglik' (kept by a run handed
        `gaussian_nll`; a ValueError otherwise)."""
        rule = rule or self.rule
        _check_rule(rule)
        if rule == "loglik" and self.log_likelihoods is None:
            raise ValueError("this run kept no log-likelihoods: run_intent_inference scores "
                             "rule 'loglik' when it is handed gaussian_nll")
        return self.posteriors if rule == "posterior" else self.log_likelihoods

    def predictions_by(self, rule: str) -> np.ndarray:
        """(N,) the overall predictions `rule` makes of the same counted steps (the run's
        own are `predictions`, by `self.rule`): no second drive."""
        steps, n, num_goals = self.posteriors.shape
        return drive_scores(self.step_scores(rule).reshape(steps * n, num_goals),
                            np.tile(np.arange(n), steps), self.scored.reshape(-1), n)[1]

    def knowing_positions(self, rule: str | None = None) -> np.ndarray:
        """(N,) y - iy where each episode comes to know its goal under `rule` (default the
        result's): intent.knowing_positions over the counted steps; NaN if never."""
        steps, n, num_goals = self.posteriors.shape
        return knowing_positions(
            self.step_scores(rule).reshape(steps * n, num_goals), np.tile(np.arange(n), steps),
            self.goals, self.offsets.reshape(-1), self.scored.reshape(-1))


def run_intent_inference(scenario: str, driver, policies, episode_goals, seeds,
                         rule: str = "posterior", *, goal_posterior,
                         gaussian_nll=None) -> IntentResult:
    """Drive N episodes with `driver` in lockstep, episode i seeded seeds[i] with goal
    episode_goals[i], inferring each step's P(g | o, a) by `goal_posterior(actions, means,
    covariances)` from the Gaussians of `policies` (goal_policies.GoalPolicies); the
    overall prediction by `rule` (RULES) over the counted steps. With `gaussian_nll`
    (`log_likelihoods`) each step's log P(a | o, g) is kept too, so that the run can be
    scored by either rule; rule 'loglik' needs it."""
    _check_rule(rule)
    if rule == "loglik":
        _check_nll(gaussian_nll)
    episode_goals, seeds = np.asarray(episode_goals), np.asarray(seeds)
    n, num_goals = len(episode_goals), len(goals[scenario])
    env = carlo.CarloVectorEnv(scenario, num_envs=n, goal=episode_goals)
    obs, _ = env.reset(seed=[int(s) for s in seeds])
    running = np.ones(n, dtype=bool)
    steps = np.zeros(n, dtype=np.int64)
    reached = np.full(n, -1, dtype=np.int64)
    per_step, posteriors, scored, offsets, poses = [], [], [], [], [env.poses]
    while running.any():
        actions = driver.act(obs)
        means, covariances = policies.gaussians(obs)
        if gaussian_nll is not None:
            per_step.append(log_likelihoods(actions, means, covariances, gaussian_nll))
        posteriors.append(step_scores(actions, means, covariances, "posterior", goal_posterior))
        scored.append(running & scored_steps(scenario, obs))
        offsets.append(crossing_offsets(scenario, obs))
        obs, _, terminated, truncated, info = env.step(np.where(running[:, None], actions, 0.0))
        poses.append(env.poses)
        steps += running
        ended = running & (terminated | truncated)
        reached[ended] = info["reached_goal"][ended]
        running &= ~ended
    per_step = np.array(per_step) if gaussian_nll is not None else None
    posteriors, scored = np.array(posteriors), np.array(scored)
    summed = posteriors if rule == "posterior" else per_step
    score, predictions = drive_scores(summed.reshape(-1, num_goals),
                                      np.tile(np.arange(n), len(scored)), scored.reshape(-1), n)
    return IntentResult(scenario, episode_goals, seeds, predictions, score, steps, reached,
                        posteriors, scored, np.array(poses), per_step, np.array(offsets), rule)


@dataclass
class DemonstrationResult:
    """Intent inference over recorded drives (`--demonstrations`)."""
    scenario: str
    goals: np.ndarray  # (D,) each drive's goal: the goal of its file
    predictions: np.ndarray  # (D,) -1 where no step was scored
    scores: np.ndarray  # (D, G)
    knowing: np.ndarray  # (D,) intent.knowing_positions: y - iy, NaN if never
    files: dict  # {path: drives read from it}
    rule: str

    @property
    def accuracy(self) -> float:
        return float(np.mean(self.predictions == self.goals))


def infer_demonstrations(scenario: str, policies, data: np.ndarray,
                         drive: np.ndarray, true_goals: np.ndarray, files: dict,
                         rule: str = "posterior", *, goal_posterior=None,
                         gaussian_nll=None) -> DemonstrationResult:
    """The goal of every recorded drive (rows `data`, drive index `drive`): the counted rows
    of all drives go through the policies together, one call per goal. Rule 'posterior'
    needs `goal_posterior(actions, means, covariances)`, P(g | o, a); rule 'loglik'
    `gaussian_nll(y, mean, cov)`, -log N(y | mean, cov) (`log_likelihoods`)."""
    n_obs = obs_sizes[scenario]
    obs, actions = data[:, :n_obs], data[:, n_obs:]
    counted = scored_steps(scenario, obs)
    steps = counted_step_scores(policies.gaussians, obs, actions, counted, len(goals[scenario]),
                                (rule,), goal_posterior, gaussian_nll)[rule]
    scores, predictions = drive_scores(steps, drive, counted, len(true_goals))
    knowing = knowing_positions(steps, drive, true_goals, crossing_offsets(scenario, obs), counted)
    return DemonstrationResult(scenario, true_goals, predictions, scores, knowing, files, rule)


def confusion_lines(scenario: str, true_goals, predictions) -> list[str]:
    """Rows: the driver's goal; columns: the overall prediction ('none': nothing scored)."""
    names = goals[scenario]
    columns = names + (["none"] if np.any(predictions < 0) else [])
    width = max(len(name) for name in names + ["none", "goal"]) + 2
    none = ", none: no step counted" if "none" in columns else ""
    lines = [f"Confusion (rows: the driver's goal, columns: the overall prediction{none}; "
             "Accuracy is the share of drives on the diagonal)",
             "goal".ljust(width) + "".join(c.rjust(width) for c in columns)]
    for g, name in enumerate(names):
        row = [np.sum((true_goals == g) & (predictions == (k if k < len(names) else -1)))
               for k in range(len(columns))]
        lines.append(name.ljust(width) + "".join(str(int(c)).rjust(width) for c in row))
    return lines


# ---- the text over the picture -----------------------------------------------------------
def overlay_text(goal_names, posterior, score, counting: bool, counted_before: bool) -> str:
    """The course's overlay: the inferred intent while a step counts, the overall
    prediction once counting is over, and the running score."""
    if counting:
        g = int(np.argmax(posterior))
        head = f"Inferred Intent: Going {goal_names[g]} (confidence {posterior[g]:.0%})"
    elif counted_before:
        head = f"Overall prediction: Going {goal_names[int(np.argmax(score))]}"
    else:
        head = "Inferred Intent: (waiting for the intersection)"
    tally = "  ".join(f"{name} {value:.1f}" for name, value in zip(goal_names, score))
    return f"{head}\nScore: {tally}"


def episode_texts(result: IntentResult, i: int) -> list[str]:
    """The overlay of each step of episode i (one per pose, the start included)."""
    names = goals[result.scenario]
    score = np.zeros(len(names))
    added = (result.posteriors[:, i] if result.log_likelihoods is None
             else result.step_scores()[:, i])
    texts, counted = [], False
    for t in range(result.steps[i]):
        counting = bool(result.scored[t, i])
        if counting:
            score = score + added[t]
        counted |= counting
        texts.append(overlay_text(names, result.posteriors[t, i], score, counting, counted and not counting))
    final = overlay_text(names, result.posteriors[result.steps[i] - 1, i], score, False, counted)
    return texts + [final]


def counted_text(scenario: str) -> str:
    return "the steps approaching the intersection" if scenario == "intersection" else "every step"



# ---- pictures ----------------------------------------------------------------------------
def plot_intents(result: IntentResult, path: str, episodes: int = PLOT_EPISODES) -> str:
    """P(g | o, a) over time for the first episodes, the counted steps shaded."""
    from matplotlib.figure import Figure

    names = goals[result.scenario]
    shown = min(episodes, len(result.goals))
    figure = Figure(figsize=(4.2 * shown, 3.4), layout="constrained")
    axes = figure.subplots(1, shown, squeeze=False)[0]
    for i, ax in enumerate(axes):
        t = np.arange(result.steps[i]) * DT
        for g, name in enumerate(names):
            ax.plot(t, result.posteriors[:result.steps[i], i, g], label=name, lw=1.4)
        counted = result.scored[:result.steps[i], i]
        ax.fill_between(t, 0, 1, where=counted, color="0.85", step="mid", zorder=0,
                        label="counted")
        predicted = names[result.predictions[i]] if result.predictions[i] >= 0 else "none"
        ax.set_title(f"seed {result.seeds[i]}: going {names[result.goals[i]]}, "
                     f"predicted {predicted}", fontsize=9)
        ax.set_xlabel("time (s)")
        ax.set_ylim(-0.02, 1.02)
    axes[0].set_ylabel("P(g | o, a)")
    axes[-1].legend(fontsize=8, loc="center right")
    figure.suptitle(f"Intent inference, {result.scenario}", fontsize=10)
    return save_figure(figure, path)


# ---- checks ------------------------------------------------------------------------------
def _check_rule(rule: str):
    if rule not in RULES:
        raise ValueError(f"unknown rule {rule!r}: choose one of {', '.join(RULES)}")


def _check_nll(gaussian_nll):
    if gaussian_nll is None:
        raise ValueError("rule 'loglik' needs gaussian_nll(y, mean, cov), the per-sample "
                         "negative log-density -log N(y | mean, cov) (train_ildist.gaussian_nll)")


def _check_steps(steps, drive, counted, num_drives):
    steps = np.asarray(steps, dtype=np.float64)
    if steps.ndim != 2:
        raise ValueError(f"step scores {steps.shape}: expected (steps, goals)")
    n = len(steps)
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
    # only the counted rows are scored, so only they need finite scores
    if not np.all(np.isfinite(steps[counted])):
        raise ValueError("step scores of counted steps are not finite (NaN or infinity)")
    return steps, drive, counted, int(num_drives)


def run_simulated_drives(scenario: str, driver_name: str, episodes: int, seed: int, goal: str | None,
                         policy_dir: str, rule: str, goal_posterior, gaussian_nll=None):
    """`intent_inference.py --driver D`'s run: the simulated driver's seeded episodes read by
    `goal_posterior` (and, for rule 'loglik', `gaussian_nll`) with the ILDIST policies of
    `policy_dir`; (the result, the seeds).
    Raises UserError for a driver that cannot drive `scenario` or a policy that fails."""
    from carlo.drivers import make_driver
    from hri.errors import UserError
    from hri.goal_policies import load_goal_policies, plan_episodes

    plan = plan_episodes(scenario, episodes, seed, goal)
    try:  # before loading TensorFlow: a driver that cannot drive here is said at once
        driver = make_driver(driver_name, scenario, plan.goals, plan.driver_rng)
    except ValueError as err:
        raise UserError(f"argument --driver: {err}") from err
    policies = load_goal_policies(scenario, policy_dir)
    try:
        return run_intent_inference(scenario, driver, policies, plan.goals, plan.seeds, rule,
                                    goal_posterior=goal_posterior,
                                    gaussian_nll=gaussian_nll), plan.seeds
    except ValueError as err:  # e.g. a policy whose covariance is not positive definite
        raise UserError(str(err), code=1) from err
