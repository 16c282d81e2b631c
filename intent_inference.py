"""Problem 4(ii)-(iii): infer which goal the driver is going for, from their actions.

    python intent_inference.py --scenario intersection             # you drive: 15 episodes
    python intent_inference.py --scenario lanechange --driver expert --episodes 100 [--plot]
    python intent_inference.py --scenario intersection --driver human --rule loglik
    python intent_inference.py --scenario intersection --demonstrations data

Each goal g has a Gaussian policy P(a | o, g), the ILDIST network of Problem 2.
`goal_posterior` below gives P(g | o, a), each goal's probability given the action taken,
with a uniform prior over the goals (Problem 4(i) asks you to write it in terms of
P(a | o, g)): the part of this file the handout asks you to fill in; the script hands it to
the library (hri/intent.py). While the car approaches the intersection the window shows the most
likely goal and its probability, and each step adds to a running score; the goal with the
highest score is the overall prediction. Lanechange and circularroad have no intersection:
there every step of the episode counts.

How the steps add up, `--rule` (the functions are in hri/intent.py):
- `posterior` (the course's, the default): the score of g is the sum of P(g | o, a) over
  the counted steps, an equal-weight vote of the steps.
- `loglik`: the score of g is the sum of log P(a | o, g) over the counted steps, the
  log-likelihood of the whole drive under a goal that stays fixed through it (steps
  independent given the goal). A telling step weighs more than a vague one. It reads
  log P(a | o, g) with train_ildist.py's gaussian_nll (Problem 2(viii)).

Who drives:
- you, with the arrow keys (no --driver, no --demonstrations): in the intersection you
  steer and accelerate; in the other scenarios you steer and the scripted driver gives the
  throttle, as in the course. Each drive starts at your first arrow key; until then the car
  stands still and nothing is scored.
- `--driver expert` (the scripted expert) or `--driver human` (a simulated keyboard human,
  carlo.drivers), in every scenario: the
  driver goes for a goal drawn per episode, or for `--goal`; no display is needed, all
  episodes run at once.
- `--demonstrations DIR`: the recorded drives of DIR/intersection_<goal>.npy, each file's
  goal the true goal of its drives (the files have no episode column; a position jump of
  more than 3 m starts a new drive, so only intersection files can be split). All rows go
  through the policies at once.
Headless, the script prints a confusion table, `Accuracy = X` (the share of drives whose
overall prediction is their goal) and, in the intersection, how early the rule knows the
goal: the median over drives of the distance before the crossing's centre (y - iy in the
observation, negative before it) at the first counted step from which the running
prediction stays the true goal, and the share of drives that know it 5 m or more before the
crossing.
"""
from __future__ import annotations

import argparse
import os
import sys

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")  # keep TensorFlow's start-up chatter out

import numpy as np

import carlo
from hri import intent
from hri.errors import UserError, reported
from hri.evaluation import END_PAUSE_FRAMES, GIF_DIR, PLAYBACK_FPS, replay
from hri.goal_policies import DRIVER_CHOICES, GoalPolicies, load_goal_policies
from hri.intent import (PLOT_EPISODES, REPLAY_EPISODES, RULES, IntentResult, confusion_lines,
                        episode_texts, infer_demonstrations, overlay_text,
                        plot_intents, scored_steps)
from utils import check_goal_argument, goal_help, goals, scenario_names


# ---- the assignment's part: the goal posterior (Problem 4(i)-(ii)) -----------------------
def goal_posterior(actions, means, covariances) -> np.ndarray:
    """P(g | o, a) for each goal g, from each goal's Gaussian policy P(a | o, g).

    actions: (N, 2) [steering, throttle] taken at N observations; means: (N, G, 2) and
    covariances: (N, G, 2, 2), goal g's predicted distribution at each observation (the
    ILDIST network of goal g). G is the scenario's number of goals: three in the
    intersection, two in lanechange and circularroad (the checks ask both). The prior over
    the goals, P(g | o), is uniform (Problem 4(i)). Compute it from log-densities
    (log-sum-exp), so that it stays a proper distribution when every density underflows
    (an action far from all goals' means). Returns (N, G), rows summing to 1. A single
    action (2,) with means (G, 2) gives (G,).
    The density P(a | o, g) = N(a | mu, Sigma) is the bivariate Gaussian of Problem 2(vii).
    The course pointed to scipy.stats.multivariate_normal for it; the grader's environment
    has requirements.txt's packages only (no scipy, no tensorflow_probability), so write its
    log in NumPy (np.linalg works on stacks of matrices).
    """
    # BEGIN SOLUTION 4(ii) intent_posterior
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


def loglik_density(rule: str):
    """What `rule` reads log P(a | o, g) with: for 'loglik', train_ildist.py's gaussian_nll
    (Problem 2(viii): the per-sample -log N(y | mean, cov)); None for 'posterior', which
    reads goal_posterior alone."""
    if rule != "loglik":
        return None
    from train_ildist import gaussian_nll  # here, not above: the default rule needs no part of Problem 2

    return gaussian_nll


KEYBOARD_EPISODES = 15  # the course: drive each of the three directions five times
HEADLESS_EPISODES = 100


# ---- the command line --------------------------------------------------------------------
def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        epilog="--rule posterior (default) sums P(g | o, a) over the counted steps, the "
               "course's equal-weight vote; --rule loglik sums log P(a | o, g), the "
               "log-likelihood of a goal fixed through the drive. Headless runs print a confusion "
               "table, 'Accuracy = X' and, in the intersection, how far before the crossing's "
               "centre the running prediction settles on the true goal.")
    parser.add_argument("--scenario", required=True, choices=scenario_names, help="the driving scenario")
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--driver", choices=DRIVER_CHOICES, default=None,
                        help="a simulated driver instead of you at the keyboard, in every "
                             "scenario: 'expert' (the scripted expert) or 'human' (a simulated "
                             "keyboard human); runs headless")
    source.add_argument("--demonstrations", metavar="DIR", default=None,
                        help="infer the goal of every recorded drive in DIR/<scenario>_<goal>.npy "
                             "(each file's goal is its drives' true goal; the drives are told "
                             "apart by position jumps, so intersection only); runs headless")
    parser.add_argument("--rule", choices=RULES, default="posterior",
                        help="how the counted steps add up to the overall prediction: "
                             "'posterior' (default, the course's) sums P(g | o, a); 'loglik' "
                             "sums log P(a | o, g)")
    parser.add_argument("--goal", default=None,
                        help="the simulated driver's goal in every episode (default: drawn per "
                             "episode from --seed): " + goal_help(allow_all=False))
    parser.add_argument("--episodes", type=int, default=None,
                        help=f"episodes (default {KEYBOARD_EPISODES} at the keyboard, "
                             f"{HEADLESS_EPISODES} with --driver)")
    parser.add_argument("--seed", type=int, default=0,
                        help="episode i starts from seed+i; the goals and the driver's noise "
                             "are drawn from generators seeded by it")
    parser.add_argument("--policy-dir", default="policies", help="where the ILDIST policies are")
    parser.add_argument("--plot", action="store_true",
                        help=f"save a PNG of the goal probabilities over time of the first "
                             f"{PLOT_EPISODES} episodes (in --out-dir)")
    parser.add_argument("--visualize", action="store_true",
                        help=f"with --driver: show the first {REPLAY_EPISODES} episodes at "
                             "twice real time (a window, or without a display a GIF in --out-dir)")
    parser.add_argument("--out-dir", default=GIF_DIR, help="where pictures go (default out)")
    args = parser.parse_args(argv)
    if args.goal is not None:
        if args.driver is None:
            parser.error("argument --goal: sets the simulated driver's goal; use it with --driver")
        check_goal_argument(parser, args.scenario, args.goal, allow_all=False)
    if args.demonstrations is not None:
        for flag, given in (("--episodes", args.episodes is not None), ("--plot", args.plot),
                            ("--visualize", args.visualize)):
            if given:
                parser.error(f"argument {flag}: not with --demonstrations (it reads every "
                             "recorded drive and draws nothing)")
        return args
    if args.visualize and args.driver is None:
        parser.error("argument --visualize: the keyboard mode always shows its window; "
                     "--visualize replays --driver episodes")
    if args.episodes is None:
        args.episodes = KEYBOARD_EPISODES if args.driver is None else HEADLESS_EPISODES
    if args.episodes < 1:
        parser.error(f"argument --episodes: must be at least 1, got {args.episodes}")
    return args


# ---- the run: arguments, policies, episodes, what they give ------------------------------
def run_headless(args) -> tuple[IntentResult, np.ndarray]:
    """The `--driver` run of these arguments: (its result, the episodes' seeds)."""
    return intent.run_simulated_drives(args.scenario, args.driver, args.episodes, args.seed, args.goal,
                                       args.policy_dir, args.rule, goal_posterior,
                                       loglik_density(args.rule))


def main(argv=None) -> int:
    args = parse_args(argv)
    scenario = args.scenario
    if args.demonstrations is not None:
        return report_demonstrations(args)
    if args.driver is None:
        from carlo.rendering import NO_DISPLAY_MESSAGE, display_available

        if not display_available():  # say so before the seconds TensorFlow takes to load
            raise UserError(f"{NO_DISPLAY_MESSAGE}; or run without a window: --driver expert")
        return drive_by_keyboard(args, load_goal_policies(scenario, args.policy_dir))

    result, seeds = run_headless(args)
    print(f"Intent inference, {scenario}, {args.driver} driver, {args.episodes} episodes "
          f"(seeds {seeds[0]}..{seeds[-1]}): {intent.score_text(scenario, args.rule)}")
    print("\n".join(confusion_lines(scenario, result.goals, result.predictions)))
    print(f"Accuracy = {round(result.accuracy, 4)}")
    if scenario == "intersection":
        print(intent.knowing_line(result.knowing_positions()))
    if args.plot:
        path = plot_intents(result, os.path.join(args.out_dir, f"intent_inference_{scenario}.png"))
        print(f"Goal probabilities plotted to {path}")
    if args.visualize:
        gif = show_intents(result, os.path.join(args.out_dir, f"intent_inference_{scenario}.gif"))
        if gif:
            print(f"Animation written to {gif}")
    return 0


# ---- recorded drives (--demonstrations) --------------------------------------------------
def report_demonstrations(args) -> int:
    """--demonstrations DIR: the goal of every recorded drive, by args.rule."""
    scenario = args.scenario
    try:  # before loading TensorFlow: a missing or unsplittable file is said at once
        data, drive, true_goals, files = intent.read_demonstrations(scenario, args.demonstrations)
    except (FileNotFoundError, ValueError) as err:
        raise UserError(str(err)) from err
    policies = load_goal_policies(scenario, args.policy_dir)
    try:
        result = infer_demonstrations(scenario, policies, data, drive, true_goals, files, args.rule,
                                      goal_posterior=goal_posterior,
                                      gaussian_nll=loglik_density(args.rule))
    except ValueError as err:  # e.g. a policy whose covariance is not positive definite
        raise UserError(str(err), code=1) from err
    read = ", ".join(f"{count} from {path}" for path, count in files.items())
    print(f"Intent inference, {scenario}, {len(true_goals)} recorded drives ({read}): "
          f"{intent.score_text(scenario, args.rule)}")
    print("\n".join(confusion_lines(scenario, result.goals, result.predictions)))
    print(f"Accuracy = {round(result.accuracy, 4)}")
    if scenario == "intersection":
        print(intent.knowing_line(result.knowing))
    return 0


# ---- you at the keyboard -----------------------------------------------------------------
def drive_by_keyboard(args, policies: GoalPolicies) -> int:
    """The course's interactive intent inference: one window, `args.episodes` episodes."""
    from carlo.experts import get_expert
    from carlo.keyboard import DriverWait, open_driving_window
    from carlo.rendering import NoDisplayError

    scenario, names = args.scenario, goals[args.scenario]
    env = carlo.SCENARIOS[scenario](goal="all")
    env.reset(seed=args.seed)
    try:
        renderer, keyboard = open_driving_window(env, f"Intent inference: {scenario}", PLAYBACK_FPS)
    except NoDisplayError as err:
        raise UserError(f"{err}; or run without a window: --driver expert") from err
    scripted_throttle = get_expert(scenario)
    gaussian_nll = loglik_density(args.rule)
    rng = np.random.default_rng(args.seed)
    drives = DriverWait(env, renderer, keyboard, args.episodes,
                        throttle_keys=scenario == "intersection")
    print(drives.introduction(), flush=True)
    went, predicted, records, last = [], [], [], None
    try:
        for episode in range(args.episodes):
            obs, _ = env.reset(seed=args.seed + episode)
            renderer.set_world(env.world)
            if not drives.wait(episode + 1, last):  # a drive never started is not counted
                break
            score = np.zeros(len(names))
            counted, done, posteriors, counts = False, False, [], []
            while not done and not keyboard.closed:
                throttle = (keyboard.throttle if scenario == "intersection"  # the goal does not
                            else scripted_throttle(obs, 0, rng)[0, 1])      # change the throttle
                action = np.array([keyboard.steering, throttle])
                means, covariances = policies.gaussians(obs[None])
                posterior = goal_posterior(action[None], means, covariances)[0]
                counting = bool(scored_steps(scenario, obs[None])[0])
                if counting:
                    score += intent.step_scores(action[None], means, covariances, args.rule,
                                                goal_posterior, gaussian_nll)[0]
                counted |= counting
                obs, _, terminated, truncated, info = env.step(action)
                done = terminated or truncated
                drives.show(overlay_text(names, posterior, score, counting, counted and not counting))
                posteriors.append(posterior)
                counts.append(counting)
                if not renderer.draw():
                    break
            if keyboard.closed or renderer.closed:
                break
            prediction = int(np.argmax(score)) if counted else -1
            outcome = env.goal_reached(obs, info)
            went.append(outcome)
            predicted.append(prediction)
            records.append((np.array(posteriors), np.array(counts), prediction, outcome))
            correct = sum(w == p for w, p in zip(went, predicted) if w >= 0)
            judged = sum(w >= 0 for w in went)
            # "correct", not "right": a goal of the intersection is called right
            verdict = ("no goal reached" if outcome < 0 else
                       f"you went {names[outcome]}: {'correct' if prediction == outcome else 'wrong'}")
            line = (f"Episode {episode + 1}: overall prediction "
                    f"{names[prediction] if prediction >= 0 else 'none'}, {verdict} "
                    f"({correct} of {judged} correct so far)")
            print(line, flush=True)
            print(drives.remaining(episode + 1), flush=True)
            last = f"Drive {episode + 1}: {verdict}"
            renderer.write(overlay_text(names, posterior, score, False, counted) + "\n" + verdict)
            for _ in range(END_PAUSE_FRAMES):
                if not renderer.draw():
                    break
    finally:
        renderer.close()
    judged = [(w, p) for w, p in zip(went, predicted) if w >= 0]
    if not went:
        print("No drive finished: nothing to score.")
    elif not judged:
        print("No drive reached a goal: nothing to score.")
    if judged:
        true_goals, guesses = (np.array(v) for v in zip(*judged))
        print("\n".join(confusion_lines(scenario, true_goals, guesses)))
        print(f"Accuracy = {round(float(np.mean(true_goals == guesses)), 4)} "
              f"({int(np.sum(true_goals == guesses))} of {len(judged)} episodes that reached a goal)")
    if args.plot and records:
        path = os.path.join(args.out_dir, f"intent_inference_{scenario}_keyboard.png")
        path = plot_keyboard_intents(scenario, records, path)
        print(f"Goal probabilities plotted to {path}")
    return 0


def plot_keyboard_intents(scenario: str, records, path: str) -> str:
    posteriors, counts, predictions, outcomes = zip(*records[:PLOT_EPISODES])
    n = len(posteriors)
    steps = np.array([len(p) for p in posteriors])
    longest = steps.max()
    padded = np.zeros((longest, n, len(goals[scenario])))
    scored = np.zeros((longest, n), dtype=bool)
    for i in range(n):
        padded[:steps[i], i], scored[:steps[i], i] = posteriors[i], counts[i]
    result = IntentResult(scenario, np.array([max(o, 0) for o in outcomes]), np.arange(n),
                          np.array(predictions), np.zeros((n, 1)), steps, np.array(outcomes),
                          padded, scored, np.zeros((longest + 1, n, 3)))
    return plot_intents(result, path, n)


# ---- pictures ----------------------------------------------------------------------------
def show_intents(result: IntentResult, gif: str, episodes: int = REPLAY_EPISODES):
    from carlo.rendering import display_available

    shown = range(min(episodes, len(result.goals)))
    recorded = [(result.seeds[i], result.poses[:result.steps[i] + 1, i], episode_texts(result, i))
                for i in shown]
    return replay(result.scenario, recorded, display_available(), gif)


if __name__ == "__main__":
    with reported():
        sys.exit(main())
