"""Problem 4(i)-(iii): infer which goal the driver is going for, from their actions.

    python intent_inference.py --scenario intersection             # you drive: 15 episodes
    python intent_inference.py --scenario lanechange --driver expert --episodes 100 [--plot]
    python intent_inference.py --scenario intersection --driver human --rule loglik
    python intent_inference.py --scenario intersection --demonstrations data

Each goal g has a Gaussian policy P(a | o, g), the ILDIST network of Problem 2. By Bayes'
rule with a uniform prior, P(g | o, a) = P(a | o, g) / sum_g' P(a | o, g'), which
`utils.goal_posterior` computes in log space. While the car approaches the intersection
the window shows the most likely goal and its probability, and each step adds to a running
score; the goal with the highest score is the overall prediction. Lanechange and
circularroad have no intersection: there every step of the episode counts.

How the steps add up, `--rule` (the functions are in intent.py):
- `posterior` (the course's, the default): the score of g is the sum of P(g | o, a) over
  the counted steps, an equal-weight vote of the steps.
- `loglik`: the score of g is the sum of log P(a | o, g), the log of the Bayes posterior of
  a goal that stays fixed through the drive (uniform prior, steps independent given the
  goal), up to a constant shared by the goals. A telling step weighs more than a vague one.

Who drives:
- you, with the arrow keys (no --driver, no --demonstrations): in the intersection you
  steer and accelerate; in the other scenarios you steer and the scripted driver gives the
  throttle, as in the course.
- `--driver expert` (the scripted expert) or `--driver human` (a simulated keyboard human,
  carlo.drivers; `noisy` is the same driver under its older name), in every scenario: the
  driver goes for a goal drawn per episode, or for `--goal`; no display is needed, all
  episodes run at once.
- `--demonstrations DIR`: the recorded drives of DIR/intersection_<goal>.npy, each file's
  goal the true goal of its drives (the files have no episode column; a position jump of
  more than 3 m starts a new drive, so only intersection files can be split). All rows go
  through the policies at once.
Headless, the script prints a confusion table, `Accuracy = X` (the share of drives whose
overall prediction is their goal) and, in the intersection, how early the rule knows the
goal: the median over drives of y - iy (metres past the crossing's centre, negative before
it) at the first counted step from which the running prediction stays the true goal, and
the share of drives that know it 5 m or more before the crossing.
"""
from __future__ import annotations

import argparse
import os
import sys
from dataclasses import dataclass, field

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")  # keep TensorFlow's start-up chatter out

import numpy as np

import carlo
from carlo.files import write_atomically
from training import fail
import intent
from carlo.drivers import DRIVERS, draw_episode_goals, make_driver
from carlo.scenarios.base import DT
from intent import RULES, scored_steps  # noqa: F401  (scored_steps: kept importable from here)
from utils import goals, obs_sizes, scenario_names

KEYBOARD_EPISODES = 15  # the course: drive each of the three directions five times
HEADLESS_EPISODES = 100
PLOT_EPISODES = 4  # --plot draws this many episodes' probabilities
VISUALIZE_EPISODES = 3  # --visualize replays this many
PLAYBACK_FPS = 20  # steps of 0.1 s shown at twice real time, as the course drew them
GIF_FRAME_STRIDE = 2  # a GIF keeps every 2nd step (at half the fps): the same speed, smaller
END_PAUSE_FRAMES = 20  # how long the overall prediction stays on screen after an episode
OUT_DIR = "out"
# The simulated drivers: carlo.drivers' own, and 'human' (the keyboard human, 'noisy' its
# older name) even before carlo.drivers offers it under that name (make_driver says so).
DRIVER_CHOICES = list(dict.fromkeys(["expert", "human", "noisy", *DRIVERS]))


# ---- the goals' Gaussian policies --------------------------------------------------------
class GoalPolicies:
    """Each goal's ILDIST network of a scenario, called once per goal on a whole batch."""

    def __init__(self, scenario: str, policy_dir: str):
        import training
        from evaluation import check_model, compiled

        self.scenario = scenario
        self.goal_names = goals[scenario]
        self._forward = []
        for goal in self.goal_names:
            path = training.policy_path(policy_dir, scenario, goal, "ILDIST")
            model = training.load_policy(path)
            check_model(model, scenario, "ILDIST", path)
            self._forward.append(compiled(model, [(obs_sizes[scenario], "float32")]))

    def gaussians(self, obs: np.ndarray):
        """Means (N, G, 2) and covariances (N, G, 2, 2) of P(a | o, g) at observations (N, d)."""
        outputs = np.stack([forward(obs) for forward in self._forward], axis=1).astype(np.float64)
        return outputs[..., :2], outputs[..., 2:6].reshape(outputs.shape[:2] + (2, 2))


def load_policies_or_exit(scenario: str, policy_dir: str, hint: str = "") -> GoalPolicies:
    """The scenario's goal policies, or a one-line error naming what to train (exit 2)."""
    try:
        return GoalPolicies(scenario, policy_dir)
    except (FileNotFoundError, ValueError) as err:
        fail(str(err) + hint)
    except Exception as err:  # training.TrainingError: an unreadable policy file
        if type(err).__name__ != "TrainingError":
            raise
        fail(str(err) + hint)


# ---- N episodes in lockstep, each with its own goal ---------------------------------------
class GoalBatchEnv:
    """N episodes of a scenario stepped together, episode i seeded `seeds[i]` with goal
    `goals[i]`: one `carlo.CarloVectorEnv` per goal, so that each episode ends and is
    scored by its own goal's rules. Episode i is the one a scalar env of goal goals[i]
    reset with seed seeds[i] would run."""

    def __init__(self, scenario: str, episode_goals, seeds):
        self.scenario = scenario
        self.goals = np.asarray(episode_goals, dtype=np.int64)
        self.seeds = np.asarray(seeds, dtype=np.int64)
        self.num_envs = len(self.goals)
        self.rows = {int(g): np.flatnonzero(self.goals == g) for g in np.unique(self.goals)}
        self.envs = {g: carlo.CarloVectorEnv(scenario, num_envs=len(rows), goal=g)
                     for g, rows in self.rows.items()}

    def reset(self) -> np.ndarray:
        obs = np.empty((self.num_envs, obs_sizes[self.scenario]))
        for g, env in self.envs.items():
            obs[self.rows[g]], _ = env.reset(seed=[int(s) for s in self.seeds[self.rows[g]]])
        return obs

    def step(self, actions: np.ndarray):
        """(obs, terminated, truncated, info) for all N episodes, in episode order."""
        obs = np.empty((self.num_envs, obs_sizes[self.scenario]))
        terminated = np.zeros(self.num_envs, dtype=bool)
        truncated = np.zeros(self.num_envs, dtype=bool)
        info = {"collision": np.zeros(self.num_envs, dtype=bool),
                "is_success": np.zeros(self.num_envs, dtype=bool),
                "reached_goal": np.full(self.num_envs, -1, dtype=np.int64)}
        for g, env in self.envs.items():
            rows = self.rows[g]
            obs[rows], _, terminated[rows], truncated[rows], sub_info = env.step(actions[rows])
            for key in info:
                info[key][rows] = sub_info[key]
        return obs, terminated, truncated, info

    def poses(self) -> np.ndarray:
        """(N, 3): x, y, heading of each car now."""
        poses = np.empty((self.num_envs, 3))
        for g, env in self.envs.items():
            state = env.state
            poses[self.rows[g]] = np.stack([state.x, state.y, state.heading], axis=1)
        return poses


# ---- headless intent inference -----------------------------------------------------------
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

    def knowing_positions(self, rule: str | None = None) -> np.ndarray:
        """(N,) y - iy where each episode comes to know its goal under `rule` (default the
        result's): intent.knowing_positions over the counted steps; NaN if never."""
        steps, n, num_goals = self.log_likelihoods.shape
        return intent.knowing_positions(
            self.log_likelihoods.reshape(steps * n, num_goals), np.tile(np.arange(n), steps),
            self.goals, self.offsets.reshape(-1), self.scored.reshape(-1), rule or self.rule)


def run_intent_inference(scenario: str, driver, policies: GoalPolicies, episode_goals,
                         seeds, rule: str = "posterior") -> IntentResult:
    """Drive N episodes with `driver` in lockstep, inferring each step's P(g | o, a); the
    overall prediction by `rule` (intent.RULES) over the counted steps."""
    env = GoalBatchEnv(scenario, episode_goals, seeds)
    obs = env.reset()
    n, num_goals = env.num_envs, len(goals[scenario])
    running = np.ones(n, dtype=bool)
    steps = np.zeros(n, dtype=np.int64)
    reached = np.full(n, -1, dtype=np.int64)
    log_likelihoods, scored, offsets, poses = [], [], [], [env.poses()]
    while running.any():
        actions = driver.act(obs)
        means, covariances = policies.gaussians(obs)
        log_likelihoods.append(intent.log_likelihoods(actions, means, covariances))
        scored.append(running & scored_steps(scenario, obs))
        offsets.append(intent.crossing_offsets(scenario, obs))
        obs, terminated, truncated, info = env.step(np.where(running[:, None], actions, 0.0))
        poses.append(env.poses())
        steps += running
        ended = running & (terminated | truncated)
        reached[ended] = info["reached_goal"][ended]
        running &= ~ended
    log_likelihoods, scored = np.array(log_likelihoods), np.array(scored)
    flat = log_likelihoods.reshape(-1, num_goals)
    posteriors = intent.step_scores(flat, "posterior").reshape(log_likelihoods.shape)
    score, predictions = intent.drive_scores(flat, np.tile(np.arange(n), len(scored)),
                                             scored.reshape(-1), n, rule)
    return IntentResult(scenario, env.goals, env.seeds, predictions, score, steps, reached,
                        posteriors, scored, np.array(poses), log_likelihoods,
                        np.array(offsets), rule)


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


def infer_demonstrations(scenario: str, policies: GoalPolicies, data: np.ndarray,
                         drive: np.ndarray, true_goals: np.ndarray, files: dict,
                         rule: str = "posterior") -> DemonstrationResult:
    """The goal of every recorded drive (rows `data`, drive index `drive`): the counted rows
    of all drives go through the policies together, one call per goal."""
    n_obs = obs_sizes[scenario]
    obs, actions = data[:, :n_obs], data[:, n_obs:]
    counted = scored_steps(scenario, obs)
    log_likelihood = intent.counted_log_likelihoods(policies.gaussians, obs, actions, counted,
                                                    len(goals[scenario]))
    scores, predictions = intent.drive_scores(log_likelihood, drive, counted, len(true_goals), rule)
    knowing = intent.knowing_positions(log_likelihood, drive, true_goals,
                                       intent.crossing_offsets(scenario, obs), counted, rule)
    return DemonstrationResult(scenario, true_goals, predictions, scores, knowing, files, rule)


def confusion_lines(scenario: str, true_goals, predictions) -> list[str]:
    """Rows: the driver's goal; columns: the overall prediction ('none': nothing scored)."""
    names = goals[scenario]
    columns = names + (["none"] if np.any(predictions < 0) else [])
    width = max(len(name) for name in names + ["none", "goal"]) + 2
    lines = ["Confusion (rows: the driver's goal, columns: the overall prediction)",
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
    added = (result.posteriors[:, i] if result.rule == "posterior" or result.log_likelihoods is None
             else intent.step_scores(result.log_likelihoods[:, i], result.rule))
    texts, counted = [], False
    for t in range(result.steps[i]):
        counting = bool(result.scored[t, i])
        if counting:
            score = score + added[t]
        counted |= counting
        texts.append(overlay_text(names, result.posteriors[t, i], score, counting, counted and not counting))
    final = overlay_text(names, result.posteriors[result.steps[i] - 1, i], score, False, counted)
    return texts + [final]


# ---- pictures ----------------------------------------------------------------------------
def save_figure(figure, path: str) -> str:
    """Save a matplotlib figure as PNG atomically (a temporary file, then a rename)."""
    return write_atomically(path, lambda temporary: figure.savefig(temporary, format="png", dpi=100),
                            ".png")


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


def replay(scenario: str, episodes, window: bool, gif: str | None):
    """Show recorded episodes, (seed, poses (T, 3), texts (T,)) each, in a window at twice
    real time, or headless into the animated GIF `gif`. Returns the GIF's path or None."""
    from carlo.rendering import WorldRenderer, save_animation

    env = carlo.SCENARIOS[scenario](goal="all")
    renderer, frames = None, []
    try:
        for seed, poses, texts in episodes:
            env.reset(seed=int(seed))
            if renderer is None:
                renderer = WorldRenderer(env.world, mode="human" if window else "rgb_array",
                                         fps=PLAYBACK_FPS, title=f"CARLO: {scenario}")
            else:
                renderer.set_world(env.world)
            held = [len(poses) - 1] * (END_PAUSE_FRAMES // (1 if window else GIF_FRAME_STRIDE))
            for t in list(range(len(poses))) + held:
                env.ego.center = carlo.Point(poses[t, 0], poses[t, 1])
                env.ego.heading = poses[t, 2]
                renderer.write(texts[t])
                if window:
                    if not renderer.draw():
                        return None
                elif t % GIF_FRAME_STRIDE == 0 or t == len(poses) - 1:
                    frames.append(renderer.frame())
    finally:
        if renderer is not None:
            renderer.close()
    if window:
        return None
    return save_animation(frames, gif, fps=PLAYBACK_FPS / GIF_FRAME_STRIDE)


def show_intents(result: IntentResult, gif: str, episodes: int = VISUALIZE_EPISODES):
    from carlo.rendering import display_available

    shown = range(min(episodes, len(result.goals)))
    recorded = [(result.seeds[i], result.poses[:result.steps[i] + 1, i], episode_texts(result, i))
                for i in shown]
    return replay(result.scenario, recorded, display_available(), gif)


# ---- you at the keyboard -----------------------------------------------------------------
def drive_by_keyboard(args, policies: GoalPolicies) -> int:
    """The course's interactive intent inference: one window, `args.episodes` episodes."""
    from carlo.experts import get_expert
    from carlo.keyboard import open_driving_window
    from carlo.rendering import NoDisplayError

    scenario, names = args.scenario, goals[args.scenario]
    env = carlo.SCENARIOS[scenario](goal="all")
    env.reset(seed=args.seed)
    try:
        renderer, keyboard = open_driving_window(env, f"Intent inference: {scenario}", PLAYBACK_FPS)
    except NoDisplayError as err:
        fail(f"{err}; or run without a window: --driver expert", code=2)
    scripted_throttle = get_expert(scenario)
    rng = np.random.default_rng(args.seed)
    went, predicted, records = [], [], []
    try:
        for episode in range(args.episodes):
            obs, _ = env.reset(seed=args.seed + episode)
            renderer.set_world(env.world)
            score = np.zeros(len(names))
            counted, done, posteriors, counts = False, False, [], []
            while not done and not keyboard.closed:
                throttle = (keyboard.throttle if scenario == "intersection"  # the goal does not
                            else scripted_throttle(obs, 0, rng)[0, 1])      # change the throttle
                action = np.array([keyboard.steering, throttle])
                means, covariances = policies.gaussians(obs[None])
                log_likelihood = intent.log_likelihoods(action[None], means, covariances)
                posterior = intent.step_scores(log_likelihood, "posterior")[0]
                counting = bool(scored_steps(scenario, obs[None])[0])
                if counting:
                    score += intent.step_scores(log_likelihood, args.rule)[0]
                counted |= counting
                renderer.write(overlay_text(names, posterior, score, counting, counted and not counting))
                obs, _, terminated, truncated, info = env.step(action)
                done = terminated or truncated
                posteriors.append(posterior)
                counts.append(counting)
                if not renderer.draw():
                    break
            if keyboard.closed or renderer.closed:
                break
            prediction = int(np.argmax(score)) if counted else -1
            outcome = _keyboard_outcome(scenario, env, info, obs)
            went.append(outcome)
            predicted.append(prediction)
            records.append((np.array(posteriors), np.array(counts), prediction, outcome))
            right = sum(w == p for w, p in zip(went, predicted) if w >= 0)
            judged = sum(w >= 0 for w in went)
            verdict = ("no goal reached" if outcome < 0 else
                       f"you went {names[outcome]}: {'right' if prediction == outcome else 'wrong'}")
            line = (f"Episode {episode + 1}: overall prediction "
                    f"{names[prediction] if prediction >= 0 else 'none'}, {verdict} "
                    f"({right} of {judged} right so far)")
            print(line, flush=True)
            renderer.write(overlay_text(names, posterior, score, False, counted) + "\n" + verdict)
            for _ in range(END_PAUSE_FRAMES):
                if not renderer.draw():
                    break
    finally:
        renderer.close()
    judged = [(w, p) for w, p in zip(went, predicted) if w >= 0]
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


def _keyboard_outcome(scenario: str, env, info: dict, obs: np.ndarray) -> int:
    """The goal the driver reached: its target, or in circularroad the lane it ended in."""
    if info["collision"]:
        return -1
    if scenario == "circularroad":
        from carlo.scenarios.circularroad import in_lane

        lanes = [g for g in range(len(env.goals)) if in_lane(np.array([obs[0]]), g)[0]]
        return lanes[0] if lanes else -1
    return int(info["reached_goal"])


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


# ---- the command line --------------------------------------------------------------------
def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        epilog="--rule posterior (default) sums P(g | o, a) over the counted steps, the "
               "course's equal-weight vote; --rule loglik sums log P(a | o, g), the Bayes "
               "posterior of a goal fixed through the drive. Headless runs print a confusion "
               "table, 'Accuracy = X' and, in the intersection, how far before the crossing "
               "(y - iy) the running prediction settles on the true goal.")
    parser.add_argument("--scenario", required=True, choices=scenario_names, help="the driving scenario")
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--driver", choices=DRIVER_CHOICES, default=None,
                        help="a simulated driver instead of you at the keyboard, in every "
                             "scenario: 'expert' (the scripted expert) or 'human' (a simulated "
                             "keyboard human; 'noisy' is the same driver); runs headless")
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
                             "episode from --seed)")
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
                        help=f"with --driver: show the first {VISUALIZE_EPISODES} episodes at "
                             "twice real time (a window, or without a display a GIF in --out-dir)")
    parser.add_argument("--out-dir", default=OUT_DIR, help="where pictures go (default out)")
    args = parser.parse_args(argv)
    names = goals[args.scenario]
    if args.goal is not None:
        if args.driver is None:
            parser.error("argument --goal: sets the simulated driver's goal; use it with --driver")
        if args.goal not in names:
            parser.error(f"argument --goal: invalid choice: {args.goal!r} for scenario "
                         f"{args.scenario!r} (choose from {', '.join(names)})")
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


def counted_text(scenario: str) -> str:
    return "the steps approaching the intersection" if scenario == "intersection" else "every step"


def report_demonstrations(args) -> int:
    """--demonstrations DIR: the goal of every recorded drive, by args.rule."""
    scenario = args.scenario
    try:  # before loading TensorFlow: a missing or unsplittable file is said at once
        data, drive, true_goals, files = intent.read_demonstrations(scenario, args.demonstrations)
    except (FileNotFoundError, ValueError) as err:
        fail(str(err), code=2)
    policies = load_policies_or_exit(scenario, args.policy_dir)
    try:
        result = infer_demonstrations(scenario, policies, data, drive, true_goals, files, args.rule)
    except ValueError as err:  # e.g. a policy whose covariance is not positive definite
        fail(str(err), code=1)
    read = ", ".join(f"{count} from {path}" for path, count in files.items())
    print(f"Intent inference, {scenario}, {len(true_goals)} recorded drives ({read}); the "
          f"score {intent.RULE_DESCRIPTIONS[args.rule]} over {counted_text(scenario)}")
    print("\n".join(confusion_lines(scenario, result.goals, result.predictions)))
    print(f"Accuracy = {round(result.accuracy, 4)}")
    if scenario == "intersection":
        print(intent.knowing_line(result.knowing))
    return 0


def main(argv=None) -> int:
    args = parse_args(argv)
    scenario = args.scenario
    if args.demonstrations is not None:
        return report_demonstrations(args)
    if args.driver is None:
        from carlo.rendering import NO_DISPLAY_MESSAGE, display_available

        if not display_available():  # say so before the seconds TensorFlow takes to load
            fail(f"{NO_DISPLAY_MESSAGE}; or run without a window: --driver expert", code=2)
        return drive_by_keyboard(args, load_policies_or_exit(scenario, args.policy_dir))

    episode_goals = draw_episode_goals(scenario, args.episodes, args.seed, args.goal)
    try:  # before loading TensorFlow: a driver that cannot drive here is said at once
        driver = make_driver(args.driver, scenario, episode_goals, np.random.default_rng([args.seed, 1]))
    except ValueError as err:
        fail(f"argument --driver: {err}", code=2)
    policies = load_policies_or_exit(scenario, args.policy_dir)
    seeds = np.arange(args.seed, args.seed + args.episodes)
    try:
        result = run_intent_inference(scenario, driver, policies, episode_goals, seeds, args.rule)
    except ValueError as err:  # e.g. a policy whose covariance is not positive definite
        fail(str(err), code=1)
    print(f"Intent inference, {scenario}, {args.driver} driver, {args.episodes} episodes "
          f"(seeds {seeds[0]}..{seeds[-1]}); the score {intent.RULE_DESCRIPTIONS[args.rule]} "
          f"over {counted_text(scenario)}")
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


if __name__ == "__main__":
    sys.exit(main())
