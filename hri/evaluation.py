"""Batched evaluation of driving policies: the loop the three test scripts share.

`rollout` drives N seeded episodes in lockstep through `carlo.CarloVectorEnv`, asking the
policy for the whole batch's actions once per step, so 100 episodes cost about 200 model
calls rather than 20,000. The `*_act` functions turn a saved Keras policy into the
NumPy-in, NumPy-out `act` that `rollout` takes; `show_episodes` draws episodes in a window
or, headless, into an animated GIF. TensorFlow is imported only when a Keras model is
wrapped, so `rollout` with a scripted `act` stays light.
"""
from __future__ import annotations

import argparse
import os
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

import carlo
from carlo.scenarios.base import DEFAULT_T, DT
from hri.errors import UserError
from utils import check_goal_argument, goal_help, goals, obs_sizes, scenario_names

VISUALIZE_EPISODES = 10  # the course's --visualize default
DEFAULT_EPISODES = 100
PLAYBACK_SPEEDUP = 2.0  # the course drew episodes at twice real time
GIF_FRAME_STRIDE = 2  # headless: keep every 2nd step, so a 10-episode GIF stays small
GIF_DIR = "out"
PLAYBACK_FPS = round(PLAYBACK_SPEEDUP / DT)  # frames a second that show one step each
END_PAUSE_FRAMES = 20  # a replayed episode's last picture stays this many frames

Act = Callable[[np.ndarray], np.ndarray]


# ---- the batched rollout ------------------------------------------------------------------
@dataclass
class RolloutResult:
    """Per-episode outcomes of one `rollout`, episode i seeded `seeds[i]`."""

    scenario: str
    goal: str
    seeds: np.ndarray
    success: np.ndarray  # bool (N,): info["is_success"] when the episode ended
    reached_goal: np.ndarray  # int (N,): index of the target reached, -1 if none
    collision: np.ndarray  # bool (N,)
    steps: np.ndarray  # int (N,): steps until the episode ended
    trajectories: list[np.ndarray] | None = field(default=None, repr=False)
    # with record=True: episode i's (steps[i] + 1, 3) array of x, y, heading, start included

    @property
    def episodes(self) -> int:
        return len(self.success)

    @property
    def successes(self) -> int:
        return int(self.success.sum())

    @property
    def success_rate(self) -> float:
        return self.successes / self.episodes


def episode_seeds(seed: int | Sequence[int], episodes: int) -> np.ndarray:
    """Seeds `seed .. seed+episodes-1`, or the given list of seeds (one per episode)."""
    if isinstance(seed, (int, np.integer)):
        return np.arange(int(seed), int(seed) + episodes)
    seeds = np.asarray(seed, dtype=np.int64)
    if seeds.shape != (episodes,):
        raise ValueError(f"got {seeds.size} seeds for {episodes} episodes")
    return seeds


def rollout(scenario: str, goal, act: Act, episodes: int, seed: int | Sequence[int] = 0,
            T: float = DEFAULT_T, record: bool = False) -> RolloutResult:
    """Run `episodes` episodes of `scenario` with `goal` in lockstep and score each.

    Episode i is the first episode of sub-env i, seeded `seed + i` (or `seed[i]` when a
    list is given), so it is the episode a scalar env reset with that seed would run.
    `act(obs)` gets the whole (episodes, obs_size) float64 batch once per step and returns
    (episodes, 2) actions; rows of episodes that have ended are ignored. The loop stops as
    soon as every episode has ended.
    """
    if int(episodes) < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    episodes = int(episodes)
    seeds = episode_seeds(seed, episodes)
    env = carlo.CarloVectorEnv(scenario, num_envs=episodes, goal=goal, T=T)
    obs, _ = env.reset(seed=[int(s) for s in seeds])
    running = np.ones(episodes, dtype=bool)
    success = np.zeros(episodes, dtype=bool)
    collision = np.zeros(episodes, dtype=bool)
    reached_goal = np.full(episodes, -1, dtype=np.int64)
    steps = np.zeros(episodes, dtype=np.int64)
    poses = [_poses(env.state)] if record else None
    step = 0
    while running.any():
        actions = np.asarray(act(obs), dtype=np.float64)
        if actions.shape != (episodes, 2):
            raise ValueError(f"the policy returned actions of shape {actions.shape}, "
                             f"expected ({episodes}, 2): [steering, throttle] per episode")
        # Ended episodes are about to autoreset and their rows are never scored: neutral
        # actions keep a policy's stray NaN there from stopping the batch.
        actions = np.where(running[:, None], actions, 0.0)
        if not np.all(np.isfinite(actions)):
            bad = np.flatnonzero(~np.isfinite(actions).all(axis=1))[0]
            raise ValueError(f"the policy returned a non-finite action {actions[bad]} in the "
                             f"episode seeded {seeds[bad]} at step {step}")
        obs, _, terminated, truncated, info = env.step(actions)
        step += 1
        if record:
            poses.append(_poses(env.state))
        ended = running & (terminated | truncated)
        success[ended] = info["is_success"][ended]
        collision[ended] = info["collision"][ended]
        reached_goal[ended] = info["reached_goal"][ended]
        steps[ended] = step
        running &= ~ended
    trajectories = None
    if record:
        stacked = np.stack(poses, axis=1)  # (episodes, step + 1, 3)
        trajectories = [stacked[i, :steps[i] + 1].copy() for i in range(episodes)]
    goal_name = _goal_name(scenario, env.goal)
    return RolloutResult(scenario, goal_name, seeds, success, reached_goal, collision, steps,
                         trajectories)


def _poses(state) -> np.ndarray:
    return np.stack([state.x, state.y, state.heading], axis=1)


def _goal_name(scenario: str, goal_index: int) -> str:
    names = goals[scenario] + ["all"]
    return names[goal_index]


def combine(results: Sequence[RolloutResult], goal: str = "all") -> RolloutResult:
    """Several rollouts' episodes as one result (test_coil.py --goal all: one per goal)."""
    join = lambda name: np.concatenate([getattr(r, name) for r in results])
    return RolloutResult(results[0].scenario, goal, join("seeds"), join("success"),
                         join("reached_goal"), join("collision"), join("steps"))


# ---- statistics and printing --------------------------------------------------------------
def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval for a success probability after `successes` of `n` trials.

    Unlike p +- z sqrt(p(1-p)/n) it stays inside [0, 1] and does not collapse to a point
    at 0 or n successes. z = 1.96 gives 95%.
    """
    if n < 1:
        raise ValueError(f"need at least one trial, got n={n}")
    if not 0 <= successes <= n:
        raise ValueError(f"successes must lie in 0..{n}, got {successes}")
    p = successes / n
    denominator = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denominator
    return max(0.0, float(centre - half)), min(1.0, float(centre + half))


MAX_STEPS = int(np.ceil(DEFAULT_T / DT))  # an evaluation episode's time limit: 200 steps


def success_text(scenario: str, goal: str = "left") -> str:
    """What counts as a success in `scenario`, in words (goal 'all': any target)."""
    if not has_targets(scenario):
        return f"a success ends the {MAX_STEPS} steps in the goal lane without a collision"
    target = "any target" if goal == "all" else "the goal's target"
    return (f"a success reaches {target} within {MAX_STEPS} steps ({MAX_STEPS * DT:g} s) "
            "without a collision")


def summary_lines(result: RolloutResult, terms: bool = True) -> list[str]:
    """The course's `Success Rate = 0.97` line, the 95% Wilson interval (with `terms`, what
    the interval and a success are) and, for goal 'all' in a scenario with targets, how
    many episodes reached each one."""
    low, high = wilson_interval(result.successes, result.episodes)
    interval = (f"95% Wilson interval [{low:.3f}, {high:.3f}] over {result.episodes} episodes "
                f"(seeds {result.seeds[0]}..{result.seeds[-1]})")
    if terms:
        interval += (": the policy's success rate lies in it with 95% confidence; "
                     + success_text(result.scenario, result.goal))
    lines = [f"Success Rate = {round(result.success_rate, 4)}", interval]
    if result.goal == "all" and has_targets(result.scenario):
        names = goals[result.scenario]
        counts = [f"{name} {int(np.sum(result.reached_goal == k))}" for k, name in enumerate(names)]
        counts.append(f"none {int(np.sum(result.reached_goal < 0))}")
        lines.append("Targets reached: " + ", ".join(counts))
    return lines


def has_targets(scenario: str) -> bool:
    """Whether the scenario's goals are target points (circularroad's are lanes)."""
    return "targets" in carlo.SCENARIOS[scenario].layout_geometry(np.zeros(1))


# ---- command lines ------------------------------------------------------------------------
def evaluation_parser(description: str, goal_default: str | None = None) -> argparse.ArgumentParser:
    """The options the three test scripts share: the course's command lines (and issue 4)."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--scenario", type=str, required=True, choices=scenario_names,
                        help="the driving scenario")
    parser.add_argument("--goal", type=str, required=goal_default is None, default=goal_default,
                        help="the goal of the policy: " + goal_help()
                             + (f" (default {goal_default})" if goal_default else ""))
    parser.add_argument("--visualize", action="store_true",
                        help=f"show {VISUALIZE_EPISODES} episodes (the course's number for "
                             "watching; --episodes N shows N) at twice real time (a window if a "
                             "display exists, else an animated GIF in out/)")
    parser.add_argument("--episodes", type=int, default=None,
                        help=f"episodes to run (default {DEFAULT_EPISODES}, "
                             f"{VISUALIZE_EPISODES} with --visualize)")
    parser.add_argument("--seed", type=int, default=0,
                        help="episodes use seeds seed .. seed+episodes-1")
    parser.add_argument("--data-dir", type=str, default="data",
                        help="folder of the demonstrations (taken by every script; "
                             "evaluating reads none)")
    parser.add_argument("--policy-dir", type=str, default="policies",
                        help="where the trained policies are")
    return parser


def parse_test_args(parser: argparse.ArgumentParser, argv=None) -> argparse.Namespace:
    """Parse, then check the goal against the scenario's and fill in --episodes."""
    args = parser.parse_args(argv)
    check_goal_argument(parser, args.scenario, args.goal)
    args.episodes_given = args.episodes is not None
    if args.episodes is None:
        args.episodes = VISUALIZE_EPISODES if args.visualize else DEFAULT_EPISODES
    if args.episodes < 1:
        parser.error(f"argument --episodes: must be at least 1, got {args.episodes}")
    return args


def visualize_line(args: argparse.Namespace) -> str:
    """What a test script with --visualize runs, and why (args from `parse_test_args`)."""
    count = f"{args.episodes} episode{'s' if args.episodes != 1 else ''}"
    why = (f"--episodes {args.episodes}" if args.episodes_given else
           f"the course's --visualize default; --episodes N shows N, and without --visualize "
           f"the score is over {DEFAULT_EPISODES}")
    return f"--visualize: showing {count} at twice real time ({why})"


# ---- Keras policies as act functions ------------------------------------------------------
def compiled(model, input_specs: Sequence[tuple[int | None, str]]):
    """`model` as a NumPy-in, NumPy-out function traced once by `tf.function`.

    input_specs: one (feature size or None for a vector, dtype) per model input. The batch
    dimension is left free, so batches of any size share one graph. A traced call costs a
    fraction of `model(x, training=False)` in eager mode, less than `predict_on_batch` and
    far less than `predict` (bench/bench_evaluation.py measures the four ways).
    """
    import tensorflow as tf

    signature = [tf.TensorSpec([None] if size is None else [None, size], dtype)
                 for size, dtype in input_specs]

    @tf.function(input_signature=signature)
    def forward(*inputs):
        return model(list(inputs) if len(inputs) > 1 else inputs[0], training=False)

    def call(*arrays):
        tensors = [np.asarray(a, dtype=spec.dtype.as_numpy_dtype) for a, spec in zip(arrays, signature)]
        return forward(*tensors).numpy()

    return call


POLICY_OUTPUTS = {"IL": 2, "ILDIST": 6, "CoIL": 2}  # ILDIST: mean, then the 2x2 covariance


def load_checked_policy(args: argparse.Namespace, kind: str):
    """The saved `kind` policy for args.scenario and args.goal, checked against the
    scenario. A missing or unfit file is a UserError (exit 2) whose one line says what to
    do (for a missing file: the train command)."""
    from hri import policy_files

    path = policy_files.policy_path(args.policy_dir, args.scenario, args.goal, kind)
    try:
        model = policy_files.load_policy(path)  # a missing file names its train command
        check_model(model, args.scenario, policy_files.DERIVED_KINDS.get(kind, kind), path)
    except (FileNotFoundError, ValueError, policy_files.TrainingError) as err:
        raise UserError(str(err)) from err
    return model


def check_model(model, scenario: str, kind: str, path: str):
    """A clear ValueError when a loaded policy does not fit the scenario and kind."""
    obs_size, outputs = obs_sizes[scenario], POLICY_OUTPUTS[kind]
    inputs = 2 if kind == "CoIL" else 1
    shapes = [tuple(t.shape) for t in model.inputs]
    out_shape = tuple(model.outputs[0].shape)
    if len(shapes) != inputs or shapes[0][-1] != obs_size or out_shape[-1] != outputs:
        expected = f"observations of {obs_size} entries" + (" and a command u" if inputs == 2 else "")
        raise ValueError(f"{path} takes inputs {shapes} and gives {out_shape}, but a {kind} "
                         f"policy for {scenario} takes {expected} and gives {outputs} outputs")


def il_act(model, scenario: str) -> Act:
    """A behavior-cloning policy (obs -> [steering, throttle]) as an act function."""
    forward = compiled(model, [(obs_sizes[scenario], "float32")])
    return lambda obs: forward(obs)


def gaussian_actions(outputs: np.ndarray, rng: np.random.Generator | None = None) -> np.ndarray:
    """Actions from ILDIST outputs (N, 6): the mean (first two columns), or with `rng` a
    sample of N(mean, covariance), the covariance being columns 2..5 row-major.

    Sampling uses the 2x2 Cholesky factor in closed form: a = mean + L z, z ~ N(0, I).
    """
    mean = outputs[:, :2].astype(np.float64)
    if rng is None:
        return mean
    cov = outputs[:, 2:6].astype(np.float64).reshape(-1, 2, 2)
    var_steering, var_throttle = cov[:, 0, 0], cov[:, 1, 1]
    covariance = (cov[:, 0, 1] + cov[:, 1, 0]) / 2  # symmetric up to rounding
    l11 = np.sqrt(np.maximum(var_steering, 0.0))
    l21 = np.divide(covariance, l11, out=np.zeros_like(l11), where=l11 > 0)
    l22 = np.sqrt(np.maximum(var_throttle - l21 ** 2, 0.0))
    z = rng.standard_normal((len(mean), 2))
    return np.stack([mean[:, 0] + l11 * z[:, 0],
                     mean[:, 1] + l21 * z[:, 0] + l22 * z[:, 1]], axis=1)


def ildist_act(model, scenario: str, rng: np.random.Generator | None = None) -> Act:
    """A Gaussian policy as an act function: drive with the mean, or sample with `rng`."""
    forward = compiled(model, [(obs_sizes[scenario], "float32")])
    return lambda obs: gaussian_actions(forward(obs), rng)


def coil_act(model, scenario: str, command) -> Act:
    """A conditional policy as an act function. `command` is the goal index for every
    episode, an (N,) array of them, or a function of no arguments read at each step
    (the keyboard's GoalController)."""
    forward = compiled(model, [(obs_sizes[scenario], "float32"), (None, "int32")])

    def act(obs):
        u = command() if callable(command) else command
        u = np.broadcast_to(np.asarray(u, dtype=np.int32), (len(obs),))
        return forward(obs, u)

    return act


# ---- the driving check of training ------------------------------------------------------
# The validation episodes the train scripts' driving check runs: seeds of their own, far from
# the test scripts' and the report's (0 on), the benches' and the recorded data's.
VALIDATION_SEED = 500_000
VALIDATION_EPISODES = 100


class DrivingCheck:
    """Whether a policy being trained drives its scenario at the project's bar
    (hri.targets): VALIDATION_EPISODES seeded episodes, driven as the test scripts drive
    them (an ILDIST policy with its mean; a CoIL policy once per command, each command held
    to its own goal's bar). Calling it rolls the model's current weights out and returns
    (passed, lowest success rate, a line saying so). `bars` is empty where no bar is set,
    and the check is then not run."""

    def __init__(self, model, kind: str, scenario: str, goal: str,
                 episodes: int = VALIDATION_EPISODES, seed: int = VALIDATION_SEED):
        from hri import targets

        self.scenario, self.episodes, self.seed = scenario, episodes, seed
        checked = goals[scenario] if kind == "CoIL" else [goal]
        found = [targets.find(targets.SUCCESS, kind, scenario, name) for name in checked]
        self.bars = {} if None in found else {name: t.bar for name, t in zip(checked, found)}
        self.model, self.kind = model, kind
        self._acts = None

    def _policy_acts(self) -> dict:
        if self._acts is None:  # traced once; later calls read the weights as they are then
            if self.kind == "CoIL":
                self._acts = {name: coil_act(self.model, self.scenario, index)
                              for index, name in enumerate(goals[self.scenario])}
            else:
                act = (ildist_act if self.kind == "ILDIST" else il_act)(self.model, self.scenario)
                self._acts = {name: act for name in self.bars}
        return self._acts

    def __call__(self) -> tuple[bool, float, str]:
        acts, parts, passed, lowest = self._policy_acts(), [], True, 1.0
        for name, bar in self.bars.items():
            result = rollout(self.scenario, name, acts[name], self.episodes, self.seed)
            passed &= result.success_rate >= bar
            lowest = min(lowest, result.success_rate)
            parts.append(f"{name} {result.successes} of {self.episodes} (bar {bar:.2f})")
        seeds = f"seeds {self.seed}..{self.seed + self.episodes - 1}"
        return passed, lowest, f"validation episodes driven: {', '.join(parts)} ({seeds})"


# ---- pictures -----------------------------------------------------------------------------
def gif_path(script: str, scenario: str, goal: str, out_dir: str = GIF_DIR) -> str:
    return os.path.join(out_dir, f"{script}_{scenario}_{goal}.gif")


def show_episodes(scenario: str, goal, act: Act, episodes: int, seed: int, gif: str,
                  on_window: Callable | None = None, on_episode: Callable | None = None,
                  headless: bool | None = None, caption: Callable[[], str] | None = None):
    """Drive `episodes` seeded episodes one by one in a scalar env and show them at twice
    real time: in a window when a display exists, else as an animated GIF at `gif`.
    (The envs draw at render_fps = 20 frames a second, two steps of dt = 0.1 s each.)

    `goal` is one goal for all episodes or a list of one goal per episode.
    `on_window(figure)` is called once the window exists (test_coil.py hooks the arrow
    keys there); `on_episode(i, goal_index)` before episode i starts. The picture says the
    episode, its seed and its goal, or instead of the goal `caption()`, read at every step
    (test_coil.py: the command the policy follows, which the arrow keys change). Closing the window
    (or q) ends the run after the episode under way, which the policy finishes unseen, so
    the result covers every episode begun. Returns (RolloutResult without trajectories,
    path of the GIF or None).
    """
    from carlo.rendering import display_available, save_animation

    window = display_available() if headless is None else not headless
    mode = "human" if window else "rgb_array"
    scenario_class = carlo.SCENARIOS[scenario]
    seeds = episode_seeds(seed, episodes)
    episode_goals = list(goal) if isinstance(goal, (list, tuple)) else [goal] * episodes
    if len(episode_goals) != episodes:
        raise ValueError(f"got {len(episode_goals)} goals for {episodes} episodes")
    envs = {}  # one env per goal: a window stays open while the goal does not change
    success = np.zeros(episodes, dtype=bool)
    collision = np.zeros(episodes, dtype=bool)
    reached_goal = np.full(episodes, -1, dtype=np.int64)
    steps = np.zeros(episodes, dtype=np.int64)
    goal_indices = np.zeros(episodes, dtype=np.int64)
    frames = []
    try:
        for i, (episode_seed, episode_goal) in enumerate(zip(seeds, episode_goals)):
            if episode_goal not in envs:
                envs[episode_goal] = scenario_class(goal=episode_goal, render_mode=mode)
            env = envs[episode_goal]
            goal_indices[i] = env.goal
            if on_episode is not None:
                on_episode(i, env.goal)
            obs, _ = env.reset(seed=int(episode_seed))
            heading = f"Episode {i + 1}/{episodes} (seed {episode_seed}), "
            env.write(heading + f"goal {_goal_name(scenario, env.goal)}")
            if window and i == 0 and on_window is not None:
                on_window(env.world.visualizer.figure)
            if caption is not None:
                env.write(heading + caption())
            if not window:
                frames.append(env.render())
            done, step = False, 0
            while not done:
                action = np.asarray(act(obs[None]), dtype=np.float64)[0]
                if caption is not None:  # what act followed at this step, drawn with it
                    env.write(heading + caption())
                obs, _, terminated, truncated, info = env.step(action)  # a window draws here
                step += 1
                done = terminated or truncated
                if not window and (step % GIF_FRAME_STRIDE == 0 or done):
                    frames.append(env.render())
            success[i], collision[i] = info["is_success"], info["collision"]
            reached_goal[i], steps[i] = info["reached_goal"], step
            if window and env.world.visualizer.closed:  # the user closed the window: stop
                seeds, episode_goals = seeds[:i + 1], episode_goals[:i + 1]
                break
    finally:
        for env in envs.values():
            env.close()
    shown = len(seeds)
    shown_goals = set(goal_indices[:shown].tolist())
    shown_goal = _goal_name(scenario, shown_goals.pop()) if len(shown_goals) == 1 else "all"
    result = RolloutResult(scenario, shown_goal, seeds, success[:shown], reached_goal[:shown],
                           collision[:shown], steps[:shown])
    if window:
        return result, None
    # Every GIF_FRAME_STRIDE-th step, at twice real time.
    save_animation(frames, gif, fps=PLAYBACK_SPEEDUP / (DT * GIF_FRAME_STRIDE))
    return result, gif


def replay(scenario: str, episodes, window: bool, gif: str | None):
    """Show recorded episodes, (seed, poses (T, 3), texts (T,)) each, at twice real time: in
    a window, or headless into the animated GIF `gif`. Returns the GIF's path, or None (a
    window; closing it ends the replay)."""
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
