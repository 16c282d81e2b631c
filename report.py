"""The results report: every number and figure of the write-up, measured and drawn anew.

    python report.py [--episodes 1000] [--seed 0] [--out reports] [--quick]
                     [--policy-dir policies] [--data-dir data]

Headless and seeded, through the other scripts' public functions (no text parsing):

- the shipped policies (IL, ILDIST, CoIL): `evaluation.rollout`, the loop of test_il.py,
  test_ildist.py and test_coil.py, on seeds seed .. seed+episodes-1 and on held-out starts;
- the scripted experts of `carlo.experts` (the drivers behind data/), as
  `collect_data.py --evaluate` scores them;
- intent inference with simulated drivers (`intent_inference.run_intent_inference`);
- shared autonomy, each episode alone and assisted (`shared_autonomy.run_shared_autonomy`).

It writes `<out>/results.md` (tables with 95% Wilson intervals, built with pandas) and the
PNG figures it links to: the demonstrations' paths, the policies' and experts' rollouts
over the map (successes and failures apart), the training-loss curves from
`<policy-dir>/*.csv`, goal probabilities over time, and the shared-autonomy paths alone
and assisted. A policy that is absent is reported as "not trained". Every file is written
atomically, and the same arguments give the same files (no clock time goes into them;
progress and timings go to stderr). `--quick` runs 20 episodes everywhere, for a smoke test.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from dataclasses import dataclass

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")  # keep TensorFlow's start-up chatter out

import numpy as np
import pandas as pd

import carlo
from carlo.drivers import draw_episode_goals
from carlo.files import write_atomically
import evaluation
from carlo.agents import CAR_FRICTION, CAR_SIZE
from carlo.entities import bicycle_step
from carlo.experts import get_expert
from carlo.scenarios.base import (BUILDING_WIDTH, CAR_REAR_DIST, DT, EGO_MAX_SPEED, EGO_MIN_SPEED,
                                  MAP_HEIGHT, MAP_WIDTH)
from carlo.scenarios.circularroad import OUTER_RADIUS, RING_CENTER
from carlo.scenarios.lanechange import LEFT_LANE_X, RIGHT_LANE_X
from utils import goals, obs_sizes

DEFAULT_EPISODES = 1000
QUICK_EPISODES = 20
# Held-out starts: the demonstrations were collected from seeds 0, 1, ... (collect_data.py
# --seed 0), the same seeds the test scripts evaluate on by default. Seeds from here on
# give starts no policy was trained from.
HELD_OUT_SEED_OFFSET = 1_000_000
# The intersection's layout moves with its height iy. Paths are drawn relative to the
# crossing, over the map of this layout (the middle of iy's range, 30..90).
REFERENCE_INTERSECTION_Y = 60.0
DEMONSTRATIONS_DRAWN_QUICK = 40  # per goal with --quick (all of them otherwise)
PATHS_DRAWN = 200  # rollout figures draw the first 200 episodes; their titles count all

# Success targets (issue 4, item 5): (kind, scenario, goal, target). CoIL's goal is the
# command u; IL's "all" succeeds at any target.
POLICIES = [
    ("IL", "intersection", "left", 0.98),
    ("IL", "intersection", "straight", 0.98),
    ("IL", "intersection", "right", 0.98),
    ("IL", "intersection", "all", 0.90),
    ("ILDIST", "intersection", "left", 0.95),
    ("ILDIST", "intersection", "straight", 0.95),
    ("ILDIST", "intersection", "right", 0.95),
    ("ILDIST", "lanechange", "left", 0.99),
    ("ILDIST", "lanechange", "right", 0.99),
    ("ILDIST", "circularroad", "inner", 0.95),
    ("ILDIST", "circularroad", "outer", 0.95),
    ("CoIL", "intersection", "left", 0.98),
    ("CoIL", "intersection", "straight", 0.98),
    ("CoIL", "intersection", "right", 0.98),
]
# Issue 5: intent-inference accuracy of the expert driver, and what assistance may do to
# the success rate: lift the noisy human by at least 0.15, cost the expert at most 0.02.
INTENT_TARGETS = {("intersection", "expert"): 0.95, ("lanechange", "expert"): 0.95}
INTENT_RUNS = [("intersection", "expert"), ("lanechange", "expert"), ("circularroad", "expert"),
               ("lanechange", "noisy"), ("circularroad", "noisy")]
ASSISTANCE_TARGETS = {"noisy": ("lift", 0.15), "expert": ("cost", 0.02)}
ASSISTANCE_SCENARIOS = ("lanechange", "circularroad")
ASSISTANCE_DRIVERS = ("noisy", "expert")

# Where speed and heading sit in each scenario's observation (spec sections 4-6); with
# the action they predict the next row's, which is how episodes are told apart in data/.
SPEED_HEADING_COLUMNS = {"intersection": (2, 3), "lanechange": (1, 2), "circularroad": (2, 3)}
CONTINUITY_TOLERANCE = 1e-6  # within an episode the prediction is exact up to ~1e-15

# What the path figures show of each map (x range, y range), in metres: the road.
VIEWS = {"lanechange": ((BUILDING_WIDTH - 1.0, MAP_WIDTH - BUILDING_WIDTH + 1.0), (0.0, MAP_HEIGHT)),
         "circularroad": tuple((c - OUTER_RADIUS - 3.0, c + OUTER_RADIUS + 3.0) for c in RING_CENTER)}
PANEL_INCHES = {"intersection": (3.0, 4.5), "lanechange": (2.4, 4.5), "circularroad": (3.6, 3.9)}
SUCCESS_COLOR, FAILURE_COLOR = "#1a9850", "#d73027"
GOAL_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c")


# ---- progress -----------------------------------------------------------------------------
class Progress:
    """Timestamped lines on stderr: what is being measured, and the answer."""

    def __init__(self):
        self.start = time.perf_counter()

    def __call__(self, message: str):
        print(f"report [{time.perf_counter() - self.start:6.1f} s] {message}", file=sys.stderr, flush=True)


# ---- statistics and cells -----------------------------------------------------------------
def rate_cells(successes: int, n: int) -> tuple[str, str]:
    """('0.985', '[0.976, 0.991]'): the rate and its 95% Wilson interval."""
    low, high = evaluation.wilson_interval(int(successes), int(n))
    return f"{successes / n:.3f}", f"[{low:.3f}, {high:.3f}]"


def paired_difference(before: np.ndarray, after: np.ndarray) -> tuple[float, float, float]:
    """Mean of after - before over paired episodes, with a 95% normal-approximation interval
    (the pairs share their start and their random numbers, so the difference is the help)."""
    d = after.astype(float) - before.astype(float)
    mean = float(d.mean())
    if len(d) < 2:
        return mean, float("nan"), float("nan")
    half = 1.96 * float(d.std(ddof=1)) / math.sqrt(len(d))
    return mean, mean - half, mean + half


def markdown_table(frame: pd.DataFrame) -> str:
    """A pandas table as GitHub markdown (no extra dependency such as tabulate)."""
    escape = lambda value: str(value).replace("|", "\\|").replace("\n", " ")  # noqa: E731
    cells = lambda values: "| " + " | ".join(escape(v) for v in values) + " |"  # noqa: E731
    lines = [cells(frame.columns), "|" + "|".join("---" for _ in frame.columns) + "|"]
    lines += [cells(row) for row in frame.itertuples(index=False)]
    return "\n".join(lines)


# ---- files --------------------------------------------------------------------------------
def write_text(path: str, text: str):
    """Write `text` atomically: a temporary file beside `path`, then a rename."""
    def write(temporary):
        with open(temporary, "w", encoding="utf-8") as file:
            file.write(text)
    write_atomically(path, write)


def save_png(figure, path: str) -> str:
    """Save a matplotlib figure as a PNG atomically (`intent_inference.save_figure`)."""
    from intent_inference import save_figure

    return save_figure(figure, path)


# ---- policies -----------------------------------------------------------------------------
@dataclass
class PolicyRun:
    kind: str
    scenario: str
    goal: str
    target: float
    status: str  # "ok", "not trained", or why the file could not be used
    result: evaluation.RolloutResult | None = None
    held_out: evaluation.RolloutResult | None = None


def policy_act(kind: str, scenario: str, goal: str, policy_dir: str):
    """(act, status): the saved policy as an act function, as the test scripts build it,
    or None and the reason ("not trained" for a missing file)."""
    import training

    path = training.policy_path(policy_dir, scenario, goal, kind)
    if not os.path.exists(path):
        return None, "not trained"
    try:
        model = training.load_policy(path)
        evaluation.check_model(model, scenario, kind, path)
    except (ValueError, training.TrainingError) as err:
        return None, f"unusable: {err}"
    if kind == "IL":
        return evaluation.il_act(model, scenario), "ok"
    if kind == "ILDIST":
        return evaluation.ildist_act(model, scenario), "ok"  # the mean, as test_ildist.py
    return evaluation.coil_act(model, scenario, goals[scenario].index(goal)), "ok"


def evaluate_policies(args, progress) -> list[PolicyRun]:
    runs = []
    for kind, scenario, goal, target in POLICIES:
        act, status = policy_act(kind, scenario, goal, args.policy_dir)
        run = PolicyRun(kind, scenario, goal, target, status)
        if act is not None:
            run.result = evaluation.rollout(scenario, goal, act, args.episodes, args.seed, record=True)
            run.held_out = evaluation.rollout(scenario, goal, act, args.episodes,
                                              HELD_OUT_SEED_OFFSET + args.seed)
            progress(f"{kind} {scenario} {goal}: success {run.result.success_rate:.3f} "
                     f"(held-out {run.held_out.success_rate:.3f}) over {args.episodes} episodes")
        else:
            progress(f"{kind} {scenario} {goal}: {status}")
        runs.append(run)
    return runs


def policy_table(runs: list[PolicyRun]) -> pd.DataFrame:
    rows = []
    for run in runs:
        row = {"policy": run.kind, "scenario": run.scenario,
               "goal": run.goal + (" (command u)" if run.kind == "CoIL" else "")}
        if run.result is None:
            row.update({"success rate": run.status, "95% interval": "", "episodes": "",
                        "target": f">= {run.target:.2f}", "meets target": ""})
        else:
            rate, interval = rate_cells(run.result.successes, run.result.episodes)
            row.update({"success rate": rate, "95% interval": interval,
                        "episodes": run.result.episodes, "target": f">= {run.target:.2f}",
                        "meets target": "yes" if run.result.success_rate >= run.target else "**no**"})
        rows.append(row)
    return pd.DataFrame(rows)


def held_out_table(runs: list[PolicyRun]) -> pd.DataFrame:
    rows = []
    for run in runs:
        if run.held_out is None:
            continue
        rate, interval = rate_cells(run.held_out.successes, run.held_out.episodes)
        seen, _ = rate_cells(run.result.successes, run.result.episodes)
        rows.append({"policy": run.kind, "scenario": run.scenario, "goal": run.goal,
                     "success, held-out starts": rate, "95% interval": interval,
                     "success, default seeds": seen})
    return pd.DataFrame(rows)


def targets_reached_table(runs: list[PolicyRun]) -> pd.DataFrame:
    """For goal 'all' (Problem 3(i)): how many episodes ended at each target."""
    rows = []
    for run in runs:
        if run.goal != "all" or run.result is None:
            continue
        names = goals[run.scenario]
        row = {"policy": run.kind, "scenario": run.scenario, "episodes": run.result.episodes}
        for k, name in enumerate(names):
            row[f"reached {name}"] = int(np.sum(run.result.reached_goal == k))
        row["reached none"] = int(np.sum(run.result.reached_goal < 0))
        rows.append(row)
    return pd.DataFrame(rows)


# ---- experts ------------------------------------------------------------------------------
def evaluate_experts(args, progress) -> dict:
    """Each scenario's scripted expert per goal: seeds seed.., its noise from a generator
    seeded [seed, 0], so the rates equal `collect_data.py --evaluate`'s."""
    results = {}
    for scenario in goals:
        expert = get_expert(scenario)
        for g, goal in enumerate(goals[scenario]):
            rng = np.random.default_rng([args.seed, 0])
            act = lambda obs, g=g, rng=rng: expert(obs, g, rng)  # noqa: E731
            results[scenario, goal] = evaluation.rollout(scenario, goal, act, args.episodes,
                                                         args.seed, record=True)
            progress(f"expert {scenario} {goal}: success {results[scenario, goal].success_rate:.3f}")
    return results


def expert_table(results: dict) -> pd.DataFrame:
    rows = []
    for (scenario, goal), result in results.items():
        rate, interval = rate_cells(result.successes, result.episodes)
        rows.append({"scenario": scenario, "goal": goal, "success rate": rate,
                     "95% interval": interval, "episodes": result.episodes,
                     "collisions": int(result.collision.sum()),
                     "mean steps": f"{result.steps.mean():.1f}"})
    return pd.DataFrame(rows)


# ---- demonstrations -----------------------------------------------------------------------
def split_episodes(data: np.ndarray, scenario: str) -> list[np.ndarray]:
    """The episodes of a demonstration file (it has no episode column).

    Within an episode, a row's speed and heading follow from the row before and its action
    by the bicycle model, exactly; a new episode starts from a fresh random draw. So a row
    whose speed or heading the previous row does not predict starts an episode.
    """
    speed_col, heading_col = SPEED_HEADING_COLUMNS[scenario]
    speed, heading = data[:, speed_col], data[:, heading_col]
    _, _, next_heading, vx, vy = _step(data, scenario, 0.0, 0.0)
    next_speed = np.hypot(vx, vy)
    heading_gap = np.abs(np.angle(np.exp(1j * (next_heading[:-1] - heading[1:]))))
    continues = (np.abs(next_speed[:-1] - speed[1:]) < CONTINUITY_TOLERANCE) & \
                (heading_gap < CONTINUITY_TOLERANCE)
    starts = np.concatenate([[0], np.flatnonzero(~continues) + 1, [len(data)]])
    return [data[a:b] for a, b in zip(starts[:-1], starts[1:])]


def _step(rows: np.ndarray, scenario: str, x, y):
    """The bicycle model applied to each row's speed, heading and action from (x, y)."""
    speed_col, heading_col = SPEED_HEADING_COLUMNS[scenario]
    n_obs = obs_sizes[scenario]
    return bicycle_step(x, y, rows[:, heading_col], rows[:, speed_col], rows[:, n_obs],
                        rows[:, n_obs + 1], lr=CAR_REAR_DIST, friction=CAR_FRICTION,
                        min_speed=EGO_MIN_SPEED, max_speed=EGO_MAX_SPEED, dt=DT)


def demonstration_path(episode: np.ndarray, scenario: str) -> np.ndarray:
    """(T, 2) map positions of one demonstration, drawable over the reference map.

    intersection: (x, y) shifted with the crossing to iy = REFERENCE_INTERSECTION_Y.
    lanechange: the observation has no y; x is observed and y is integrated with the
    bicycle model from the rows' speed, heading and action, starting at y = 0 (the true
    start is 0..12 m up the road). circularroad: the car's centre at the observed angle,
    r + half the car's width from the ring's centre (exact when the car is tangent).
    """
    if scenario == "intersection":
        return np.stack([episode[:, 0], episode[:, 1] - episode[:, 4] + REFERENCE_INTERSECTION_Y], axis=1)
    if scenario == "lanechange":
        _, dy, _, _, _ = _step(episode, scenario, 0.0, 0.0)
        y = np.concatenate([[0.0], np.cumsum(dy)[:-1]])
        return np.stack([episode[:, 0], y], axis=1)
    radius = episode[:, 0] + CAR_SIZE.y / 2
    return RING_CENTER + radius[:, None] * np.stack([np.cos(episode[:, 1]), np.sin(episode[:, 1])], axis=1)


def load_demonstrations(args, progress) -> dict:
    """{(scenario, goal): list of episodes} for the files present in --data-dir."""
    from utils import data_path

    demos = {}
    for scenario in goals:
        for goal in goals[scenario]:
            path = data_path(scenario, goal, args.data_dir)
            if not os.path.exists(path):
                progress(f"demonstrations {path}: missing")
                continue
            demos[scenario, goal] = split_episodes(np.load(path), scenario)
            progress(f"demonstrations {path}: {len(demos[scenario, goal])} episodes")
    return demos


def demonstration_table(demos: dict) -> pd.DataFrame:
    rows = []
    for (scenario, goal), episodes in demos.items():
        lengths = np.array([len(e) for e in episodes])
        rows.append({"file": f"{scenario}_{goal}.npy", "episodes": len(episodes),
                     "rows": int(lengths.sum()),
                     "steps per episode": f"{lengths.min()}-{lengths.max()} (mean {lengths.mean():.0f})"})
    return pd.DataFrame(rows)


# ---- drawing ------------------------------------------------------------------------------
_BACKGROUNDS = {}


def map_background(scenario: str):
    """(image, extent) of the scenario's map without the car: a `carlo.rendering` frame."""
    if scenario not in _BACKGROUNDS:
        from carlo.rendering import WorldRenderer

        env = carlo.SCENARIOS[scenario]()
        world = env.build_world(REFERENCE_INTERSECTION_Y if scenario == "intersection" else 0.0)
        renderer = WorldRenderer(world, mode="rgb_array")
        _BACKGROUNDS[scenario] = (renderer.frame(), (0.0, world.width, 0.0, world.height))
        renderer.close()
    return _BACKGROUNDS[scenario]


def draw_map(ax, scenario: str):
    """The map under the paths, cropped to the road (VIEWS); lanechange is stretched
    sideways so that its two lanes, 4.9 m apart on a 120 m road, can be told apart."""
    image, extent = map_background(scenario)
    (x0, x1), (y0, y1) = VIEWS.get(scenario, (extent[:2], extent[2:]))
    ax.imshow(image, extent=extent, origin="upper", interpolation="bilinear", zorder=0,
              aspect="auto" if scenario == "lanechange" else "equal")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    if scenario == "lanechange":
        ax.set_xticks([LEFT_LANE_X, RIGHT_LANE_X], ["left lane", "right lane"], fontsize=7)
    else:
        ax.set_xticks([])
    ax.set_yticks([])


def draw_paths(ax, paths, color, alpha: float, width: float, label: str | None = None):
    from matplotlib.collections import LineCollection

    if not paths:
        return
    ax.add_collection(LineCollection([p[:, :2] for p in paths], colors=color, alpha=alpha,
                                     linewidths=width, zorder=2, label=label))


def rollout_paths(result: evaluation.RolloutResult) -> list[np.ndarray]:
    """Each episode's (x, y), intersection paths shifted to the reference crossing."""
    paths = [t[:, :2].copy() for t in result.trajectories]
    if result.scenario == "intersection":
        env = carlo.CarloVectorEnv("intersection", num_envs=len(result.seeds))
        obs, _ = env.reset(seed=[int(s) for s in result.seeds])
        for path, iy in zip(paths, obs[:, 4]):
            path[:, 1] += REFERENCE_INTERSECTION_Y - iy
    return paths


def draw_outcomes(ax, scenario: str, paths, success: np.ndarray, title: str):
    """The first PATHS_DRAWN episodes' paths over the map (a sample in seed order, so the
    picture is not crowded into one colour), successes in green under failures in red;
    the title counts every episode."""
    draw_map(ax, scenario)
    shown = list(zip(paths, success))[:PATHS_DRAWN]
    ok = [p for p, s in shown if s]
    bad = [p for p, s in shown if not s]
    draw_paths(ax, ok, SUCCESS_COLOR, _alpha(len(ok), 0.6), 0.8)
    draw_paths(ax, bad, FAILURE_COLOR, _alpha(len(bad), 0.9), 1.0)
    if bad:  # where each failure ended: a crash, or the car when time ran out
        ends = np.array([p[-1, :2] for p in bad])
        ax.scatter(ends[:, 0], ends[:, 1], marker="x", s=14, linewidths=0.9, color=FAILURE_COLOR,
                   alpha=_alpha(len(bad), 0.9) ** 0.5, zorder=3)
    drawn = f", first {PATHS_DRAWN} drawn" if len(paths) > PATHS_DRAWN else ""
    ax.set_title(f"{title}\n{int(np.sum(success))} of {len(paths)} succeeded{drawn}", fontsize=8)


def _alpha(lines: int, most: float) -> float:
    """Fainter lines the more there are, so that where many run together stands out."""
    return max(0.06, min(most, 15 / max(lines, 1)))


def new_figure(panels: int, scenario: str, rows: int = 1):
    from matplotlib.figure import Figure

    width, height = PANEL_INCHES[scenario]
    columns = math.ceil(panels / rows)
    figure = Figure(figsize=(width * columns, height * rows), layout="constrained")
    axes = figure.subplots(rows, columns, squeeze=False).ravel()
    for ax in axes[panels:]:
        ax.set_axis_off()
    return figure, axes[:panels]


def not_available(ax, scenario: str, title: str, status: str):
    draw_map(ax, scenario)
    ax.text(0.5, 0.5, status, transform=ax.transAxes, ha="center", va="center", fontsize=10,
            bbox=dict(facecolor="white", alpha=0.85, linewidth=0))
    ax.set_title(title, fontsize=8)


def view_note(scenario: str) -> str:
    """What a reader must know to read a path figure of `scenario`."""
    if scenario == "intersection":
        return (f"; paths are shifted with their crossing to iy = {REFERENCE_INTERSECTION_Y:g}, "
                "the map drawn (straight paths from a lower crossing run off the top)")
    if scenario == "lanechange":
        return "; the road is drawn stretched sideways"
    return ""


def plot_policy_rollouts(runs: list[PolicyRun], out: str) -> list[tuple[str, str]]:
    """One figure per (kind, scenario); returns [(file name, caption)]."""
    figures = []
    groups = {}
    for run in runs:
        groups.setdefault((run.kind, run.scenario), []).append(run)
    for (kind, scenario), group in groups.items():
        figure, axes = new_figure(len(group), scenario)
        for ax, run in zip(axes, group):
            title = f"{kind} {scenario} {run.goal}"
            if run.result is None:
                not_available(ax, scenario, title, run.status)
            else:
                draw_outcomes(ax, scenario, rollout_paths(run.result), run.result.success, title)
        figure.suptitle(f"{kind} policies, {scenario}: rollouts", fontsize=10)
        name = f"rollouts_{kind}_{scenario}.png"
        save_png(figure, os.path.join(out, name))
        figures.append((name, f"{kind} policies in {scenario}: the paths of the first {PATHS_DRAWN} evaluated episodes, "
                              f"successes green, failures red (x: where a failure ended){view_note(scenario)}."))
    return figures


def plot_expert_rollouts(results: dict, out: str) -> list[tuple[str, str]]:
    figures = []
    for scenario in goals:
        names = goals[scenario]
        figure, axes = new_figure(len(names), scenario)
        for ax, goal in zip(axes, names):
            result = results[scenario, goal]
            draw_outcomes(ax, scenario, rollout_paths(result), result.success, f"expert {scenario} {goal}")
        name = f"rollouts_expert_{scenario}.png"
        save_png(figure, os.path.join(out, name))
        figures.append((name, f"The scripted expert in {scenario}, successes green, failures red{view_note(scenario)}."))
    return figures


def plot_demonstrations(demos: dict, out: str, quick: bool) -> list[tuple[str, str]]:
    notes = {
        "intersection": "(x, y) as recorded, shifted with the crossing to "
                        f"iy = {REFERENCE_INTERSECTION_Y:g}",
        "lanechange": "x as recorded; the observation has no y, so y is integrated with the "
                      "bicycle model from each row's speed, heading and action, from y = 0 "
                      "(the true start is 0-12 m higher)",
        "circularroad": "the car's centre at the recorded angle, r + 1 m (half the car's "
                        "width) from the ring's centre",
    }
    figures = []
    for scenario in goals:
        names = [g for g in goals[scenario] if (scenario, g) in demos]
        if not names:
            continue
        figure, axes = new_figure(len(names), scenario)
        for ax, goal, color in zip(axes, names, GOAL_COLORS):
            episodes = demos[scenario, goal]
            shown = episodes[:DEMONSTRATIONS_DRAWN_QUICK] if quick else episodes
            draw_map(ax, scenario)
            draw_paths(ax, [demonstration_path(e, scenario) for e in shown], color, _alpha(len(shown), 0.6), 0.8)
            ax.set_title(f"{scenario} {goal}: {len(shown)} of {len(episodes)} demonstrations", fontsize=8)
        name = f"demonstrations_{scenario}.png"
        save_png(figure, os.path.join(out, name))
        figures.append((name, f"Demonstrations in data/ for {scenario}, one line per episode: "
                              f"{notes[scenario]}{view_note(scenario) if scenario == 'lanechange' else ''}."))
    return figures


# ---- training logs ------------------------------------------------------------------------
def training_logs(policy_dir: str) -> dict:
    """{(kind, scenario, goal): log DataFrame} for the shipped policies' CSV logs."""
    import training

    logs = {}
    for kind, scenario, goal, _ in POLICIES:
        key = (kind, scenario, "all" if kind == "CoIL" else goal)
        path = training.log_path(training.policy_path(policy_dir, scenario, goal, kind))
        if key in logs or not os.path.exists(path):
            continue
        try:
            log = pd.read_csv(path)
        except Exception:  # an unreadable log leaves its row out, not the report
            continue
        if {"epoch", "loss", "lr"} <= set(log.columns) and len(log):
            logs[key] = log
    return logs


def schedule(log: pd.DataFrame) -> str:
    """'0.003 x 300, then 0.001 x 100 (--restore)': the learning rate per stretch of epochs,
    a new stretch where the rate changes or the clock restarts (a --restore run)."""
    seconds = log["seconds"].to_numpy() if "seconds" in log else np.zeros(len(log))
    lr = log["lr"].to_numpy()
    breaks = np.flatnonzero((lr[1:] != lr[:-1]) | (seconds[1:] < seconds[:-1])) + 1
    bounds = np.concatenate([[0], breaks, [len(log)]])
    parts = []
    for k, (a, b) in enumerate(zip(bounds[:-1], bounds[1:])):
        restored = k > 0 and seconds[a] < seconds[a - 1]
        parts.append(f"{lr[a]:g} x {b - a}" + (" (--restore)" if restored else ""))
    return ", then ".join(parts)


def training_seconds(log: pd.DataFrame) -> float:
    """Training time over all runs: each run's clock starts at 0, so add each run's end."""
    if "seconds" not in log:
        return float("nan")
    seconds = log["seconds"].to_numpy()
    ends = np.flatnonzero(np.concatenate([seconds[1:] < seconds[:-1], [True]]))
    return float(seconds[ends].sum())


def training_table(logs: dict) -> pd.DataFrame:
    rows = []
    for (kind, scenario, goal), log in logs.items():
        rows.append({"policy": kind, "scenario": scenario, "goal": goal,
                     "epochs": int(log["epoch"].iloc[-1]),
                     "learning rate x epochs": schedule(log),
                     "batch size": ", ".join(str(int(b)) for b in pd.unique(log["batch_size"]))
                     if "batch_size" in log else "",
                     "final loss": f"{log['loss'].iloc[-1]:.4g}",
                     "training time (s)": f"{training_seconds(log):.0f}"})
    return pd.DataFrame(rows)


def plot_training(logs: dict, out: str) -> list[tuple[str, str]]:
    from matplotlib.figure import Figure

    kinds = ("IL", "ILDIST", "CoIL")
    labels = {"IL": "range-scaled squared error", "ILDIST": "mean negative log-likelihood",
              "CoIL": "range-scaled squared error"}
    figure = Figure(figsize=(13, 4), layout="constrained")
    axes = figure.subplots(1, len(kinds))
    for ax, kind in zip(axes, kinds):
        mine = {key: log for key, log in logs.items() if key[0] == kind}
        for (_, scenario, goal), log in mine.items():
            line, = ax.plot(log["epoch"], log["loss"], lw=1.2, label=f"{scenario} {goal}")
            changes = np.flatnonzero(log["lr"].to_numpy()[1:] != log["lr"].to_numpy()[:-1])
            for k in changes:
                ax.axvline(log["epoch"].iloc[k], color=line.get_color(), ls=":", lw=0.8)
        if mine and kind != "ILDIST" and all((log["loss"] > 0).all() for log in mine.values()):
            ax.set_yscale("log")
        if mine:
            ax.legend(fontsize=7)
        else:
            ax.text(0.5, 0.5, "no training logs", transform=ax.transAxes, ha="center")
        ax.set_title(f"{kind}: {labels[kind]}", fontsize=9)
        ax.set_xlabel("epoch")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("training loss (epoch mean)")
    name = "training_loss.png"
    save_png(figure, os.path.join(out, name))
    return [(name, "Training loss per epoch from the policies' CSV logs; a dotted line marks "
                   "a change of learning rate.")]


# ---- intent inference ---------------------------------------------------------------------
@dataclass
class IntentRun:
    scenario: str
    driver: str
    status: str
    result: object = None


def goal_policies(scenario: str, policy_dir: str):
    """(intent_inference.GoalPolicies, status)."""
    from intent_inference import GoalPolicies
    import training

    try:
        return GoalPolicies(scenario, policy_dir), "ok"
    except FileNotFoundError:
        return None, "not trained"
    except (ValueError, training.TrainingError) as err:
        return None, f"unusable: {err}"


def evaluate_intents(args, progress) -> list[IntentRun]:
    """intent_inference.py --driver D --episodes N --seed S, for each run: goals drawn per
    episode from default_rng(seed), the driver's noise from default_rng([seed, 1])."""
    from carlo.drivers import make_driver
    from intent_inference import run_intent_inference

    runs = []
    for scenario, driver in INTENT_RUNS:
        policies, status = goal_policies(scenario, args.policy_dir)
        run = IntentRun(scenario, driver, status)
        if policies is not None:
            episode_goals = draw_episode_goals(scenario, args.episodes, args.seed)
            seeds = np.arange(args.seed, args.seed + args.episodes)
            simulated = make_driver(driver, scenario, episode_goals, np.random.default_rng([args.seed, 1]))
            try:
                run.result = run_intent_inference(scenario, simulated, policies, episode_goals, seeds)
                progress(f"intent {scenario} {driver}: accuracy {run.result.accuracy:.3f}")
            except ValueError as err:
                run.status = f"failed: {err}"
        if run.result is None:
            progress(f"intent {scenario} {driver}: {run.status}")
        runs.append(run)
    return runs


def intent_table(runs: list[IntentRun]) -> pd.DataFrame:
    rows = []
    for run in runs:
        target = INTENT_TARGETS.get((run.scenario, run.driver))
        row = {"scenario": run.scenario, "driver": run.driver,
               "target": f">= {target:.2f}" if target else ""}
        if run.result is None:
            row.update({"accuracy": run.status, "95% interval": "", "episodes": ""})
            row["meets target"] = ""
        else:
            correct = int(np.sum(run.result.predictions == run.result.goals))
            accuracy, interval = rate_cells(correct, len(run.result.goals))
            row.update({"accuracy": accuracy, "95% interval": interval,
                        "episodes": len(run.result.goals)})
            row["meets target"] = ("yes" if run.result.accuracy >= target else "**no**") if target else ""
        rows.append(row)
    return pd.DataFrame(rows)[["scenario", "driver", "accuracy", "95% interval", "episodes",
                               "target", "meets target"]]


def confusion_table(run: IntentRun) -> pd.DataFrame:
    """Rows: the driver's goal; columns: the overall prediction ('none': no step scored)."""
    names = goals[run.scenario]
    label = lambda k: names[k] if k >= 0 else "none"  # noqa: E731
    truth = pd.Categorical([label(k) for k in run.result.goals], categories=names)
    columns = names + (["none"] if np.any(run.result.predictions < 0) else [])
    predicted = pd.Categorical([label(k) for k in run.result.predictions], categories=columns)
    table = pd.crosstab(truth, predicted, rownames=["goal"], colnames=["predicted"], dropna=False)
    table = table.reindex(index=names, columns=columns, fill_value=0)
    return table.reset_index().rename(columns={"goal": "driver's goal \\ predicted"})


def plot_intent_runs(runs: list[IntentRun], out: str) -> list[tuple[str, str]]:
    from intent_inference import plot_intents

    figures = []
    for run in runs:
        if run.result is None:
            continue
        name = f"intent_{run.scenario}_{run.driver}.png"
        plot_intents(run.result, os.path.join(out, name))
        counted = ("the steps approaching the intersection (shaded) count"
                   if run.scenario == "intersection" else "every step counts")
        figures.append((name, f"P(g | o, a) over time, {run.scenario}, {run.driver} driver, the "
                              f"first episodes; {counted} towards the overall prediction."))
    return figures


# ---- shared autonomy ----------------------------------------------------------------------
@dataclass
class AssistanceRun:
    scenario: str
    driver: str
    model: str  # which ILDIST networks the robot uses as its model of the human
    status: str
    result: object = None


def evaluate_assistance(args, progress) -> list[AssistanceRun]:
    """shared_autonomy.py --driver D --episodes N --seed S for each scenario and driver:
    goals from default_rng(seed), the driver's noise from default_rng([seed, 1]). Where
    <policy-dir>/human holds models of the noisy human, it is also run with those."""
    from shared_autonomy import run_shared_autonomy

    runs = []
    for scenario in ASSISTANCE_SCENARIOS:
        models = [("policies", args.policy_dir)]
        human_dir = os.path.join(args.policy_dir, "human")
        if all(os.path.exists(os.path.join(human_dir, f"{scenario}_{g}_ILDIST.keras")) for g in goals[scenario]):
            models.append(("human", human_dir))
        for model_name, model_dir in models:
            policies, status = goal_policies(scenario, model_dir)
            for driver in ASSISTANCE_DRIVERS:
                run = AssistanceRun(scenario, driver, model_name, status)
                if policies is not None:
                    episode_goals = draw_episode_goals(scenario, args.episodes, args.seed)
                    seeds = np.arange(args.seed, args.seed + args.episodes)
                    try:
                        run.result = run_shared_autonomy(scenario, driver, policies, episode_goals, seeds,
                                                         np.random.default_rng([args.seed, 1]))
                        progress(f"shared autonomy {scenario} {driver} ({model_name}): alone "
                                 f"{run.result.success_rate(False):.3f}, assisted {run.result.success_rate(True):.3f}")
                    except ValueError as err:
                        run.status = f"failed: {err}"
                if run.result is None:
                    progress(f"shared autonomy {scenario} {driver}: {run.status}")
                runs.append(run)
    return runs


def assistance_table(runs: list[AssistanceRun]) -> pd.DataFrame:
    rows = []
    for run in runs:
        kind, bound = ASSISTANCE_TARGETS[run.driver]
        target = f"lift >= {bound:.2f}" if kind == "lift" else f"cost <= {bound:.2f}"
        row = {"scenario": run.scenario, "driver": run.driver, "robot's model of the human":
               "ILDIST (expert data)" if run.model == "policies" else "ILDIST (noisy-human data)"}
        if run.result is None:
            row.update({"alone": run.status, "alone 95%": "", "assisted": "", "assisted 95%": "",
                        "change [95%]": "", "saved / lost": "", "episodes": "", "target": target,
                        "meets target": ""})
        else:
            alone, assisted = run.result.success[0], run.result.success[1]
            n = len(alone)
            a_rate, a_interval = rate_cells(int(alone.sum()), n)
            b_rate, b_interval = rate_cells(int(assisted.sum()), n)
            change, low, high = paired_difference(alone, assisted)
            meets = change >= bound if kind == "lift" else change >= -bound
            row.update({"alone": a_rate, "alone 95%": a_interval, "assisted": b_rate,
                        "assisted 95%": b_interval, "change [95%]": f"{change:+.3f} [{low:+.3f}, {high:+.3f}]",
                        "saved / lost": f"{int(np.sum(~alone & assisted))} / {int(np.sum(alone & ~assisted))}",
                        "episodes": n, "target": target, "meets target": "yes" if meets else "**no**"})
        rows.append(row)
    return pd.DataFrame(rows)


def plot_assistance_runs(runs: list[AssistanceRun], out: str) -> list[tuple[str, str]]:
    from shared_autonomy import plot_assistance

    figures = []
    for scenario in ASSISTANCE_SCENARIOS:
        done = [r for r in runs if r.scenario == scenario and r.result is not None]
        if not done:
            continue
        figure, axes = new_figure(2 * len(done), scenario, rows=len(done))
        axes = axes.reshape(len(done), 2)
        for (alone_ax, assisted_ax), run in zip(axes, done):
            result = run.result
            for k, ax, label in ((0, alone_ax, "alone"), (1, assisted_ax, "assisted")):
                paths = [result.poses[:result.steps[k, i] + 1, k, i, :2] for i in range(len(result.goals))]
                model = "" if run.model == "policies" else ", human model"
                draw_outcomes(ax, scenario, paths, result.success[k], f"{run.driver} driver{model}, {label}")
        figure.suptitle(f"Shared autonomy, {scenario}", fontsize=10)
        name = f"shared_autonomy_paths_{scenario}.png"
        save_png(figure, os.path.join(out, name))
        figures.append((name, f"Shared autonomy in {scenario}, successes green, failures red: each row drives the same starts "
                              f"and random numbers twice, the human alone (left) and assisted (right){view_note(scenario)}."))
        for run in done:
            suffix = "" if run.model == "policies" else "_human_model"
            name = f"shared_autonomy_{scenario}_{run.driver}{suffix}.png"
            plot_assistance(run.result, os.path.join(out, name))
            figures.append((name, f"Shared autonomy, {scenario}, {run.driver} driver"
                                  f"{'' if run.model == 'policies' else ' (human model)'}: P_g and the "
                                  "human's and robot's steering over time, assisted runs."))
    return figures


# ---- results.md ---------------------------------------------------------------------------
def figure_lines(figures) -> list[str]:
    lines = []
    for name, caption in figures:
        lines += [f"![{name}]({name})", "", f"*{caption}*", ""]
    return lines


def build_markdown(args, command: str, sections: dict) -> str:
    s = sections
    lines = [
        "# Results",
        "",
        f"Generated by `{command}`; do not edit by hand, rerun it. Every number below comes "
        "from running the simulator, seeded, through the scripts' own functions; the same "
        "command gives the same file.",
        "",
        f"- Episodes: {args.episodes} per row of every table, episode i seeded {args.seed} + i "
        f"(what `python test_il.py --episodes {args.episodes} --seed {args.seed}` runs).",
        f"- Policies from `{args.policy_dir}/`, demonstrations from `{args.data_dir}/`.",
        "- Intervals: 95% Wilson score intervals, except the change in shared autonomy "
        "(a paired normal-approximation interval).",
    ]
    if args.quick:
        lines.append(f"- **--quick**: a smoke test of the report; {args.episodes} episodes are too "
                     "few to judge the targets.")
    lines += [
        "",
        "## Imitation policies",
        "",
        "IL drives with its output, ILDIST with the mean of its Gaussian (as `test_ildist.py`), "
        "CoIL with the command u set to the goal. A success is reaching the goal's target "
        "without a collision within 200 steps (circularroad: in the goal lane at the end, "
        "no collision); for IL 'all' any target counts.",
        "",
        markdown_table(s["policies"]),
        "",
    ]
    if len(s["targets_reached"]):
        lines += ["Which targets the goal-'all' policy reaches (Problem 3(i)):", "",
                  markdown_table(s["targets_reached"]), ""]
    if len(s["held_out"]):
        lines += [f"The demonstrations were recorded from seeds 0, 1, ..., so the default seeds "
                  f"replay their starts. On starts no policy was trained from (seeds "
                  f"{HELD_OUT_SEED_OFFSET + args.seed} onwards):", "",
                  markdown_table(s["held_out"]), ""]
    lines += figure_lines(s["policy_figures"])
    lines += ["## Training", "",
              "From each policy's CSV log (one row per epoch). The schedule lists the Adam "
              "learning rate per stretch of epochs; '(--restore)' marks a stretch that "
              "continued a saved run with its optimizer state.", ""]
    lines += [markdown_table(s["training"]), ""] if len(s["training"]) else ["No training logs found.", ""]
    lines += figure_lines(s["training_figures"])
    lines += ["## Experts and demonstrations", "",
              "The scripted experts of `carlo.experts`, which recorded `data/`, scored as "
              f"`python collect_data.py --evaluate --episodes {args.episodes} --seed {args.seed}` "
              "scores them:", "",
              markdown_table(s["experts"]), ""]
    if len(s["demonstrations"]):
        lines += ["The demonstration files, split into episodes (the files have no episode "
                  "column: a row whose speed and heading the previous row's bicycle-model step "
                  "does not predict starts an episode):", "",
                  markdown_table(s["demonstrations"]), ""]
    lines += figure_lines(s["demonstration_figures"]) + figure_lines(s["expert_figures"])
    lines += ["## Intent inference", "",
              "Headless `intent_inference.py --driver D`: a simulated driver goes for a goal "
              "drawn per episode; each step's P(g | o, a) comes from the goals' ILDIST "
              "networks with a uniform prior, and the overall prediction is the goal with the "
              "largest summed posterior (in the intersection over the steps approaching it). "
              "The noisy driver is the simulated keyboard human of shared autonomy (it only "
              "steers, so it drives lanechange and circularroad).", "",
              markdown_table(s["intent"]), ""]
    for run in s["intent_runs"]:
        if run.result is not None:
            lines += [f"Confusion, {run.scenario}, {run.driver} driver:", "",
                      markdown_table(confusion_table(run)), ""]
    lines += figure_lines(s["intent_figures"])
    lines += ["## Shared autonomy", "",
              "Headless `shared_autonomy.py --driver D`: every episode runs twice from the same "
              "start with the same random numbers, the simulated human alone and with the "
              "robot's action a_R = sum_g P_g [m(g, o) - E[a_H | o, g]] added (clipped to "
              "|steering| <= 0.05, throttle 0). The change is assisted minus alone.", "",
              markdown_table(s["assistance"]), ""]
    lines += figure_lines(s["assistance_figures"])
    return "\n".join(lines).rstrip() + "\n"


# ---- the command line ---------------------------------------------------------------------
def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=None,
                        help=f"episodes per evaluation (default {DEFAULT_EPISODES}; "
                             f"{QUICK_EPISODES} with --quick)")
    parser.add_argument("--seed", type=int, default=0,
                        help="episode i is seeded seed + i; the drivers' goals and noise derive from it")
    parser.add_argument("--out", default="reports", help="folder for results.md and the PNGs")
    parser.add_argument("--policy-dir", default="policies", help="where the trained policies are")
    parser.add_argument("--data-dir", default="data", help="where the demonstrations are")
    parser.add_argument("--quick", action="store_true",
                        help=f"a smoke test: {QUICK_EPISODES} episodes and "
                             f"{DEMONSTRATIONS_DRAWN_QUICK} demonstrations drawn per goal")
    args = parser.parse_args(argv)
    if args.episodes is None:
        args.episodes = QUICK_EPISODES if args.quick else DEFAULT_EPISODES
    if args.episodes < 1:
        parser.error(f"argument --episodes: must be at least 1, got {args.episodes}")
    if args.seed < 0:
        parser.error(f"argument --seed: must be a non-negative integer, got {args.seed}")
    # A missing input folder is not an error: its parts of the report say "not trained"
    # or are left out. It is said at once, in case it is a typo.
    for option, folder in (("--policy-dir", args.policy_dir), ("--data-dir", args.data_dir)):
        if not os.path.isdir(folder):
            print(f"report: warning: {option} {folder!r} is not a folder; the report goes on "
                  "without it", file=sys.stderr)
    if os.path.exists(args.out) and not os.path.isdir(args.out):
        parser.error(f"argument --out: {args.out!r} exists and is not a folder")
    return args


def command_line(args) -> str:
    parts = ["python report.py"]
    if args.quick:
        parts.append("--quick")
    if args.episodes != (QUICK_EPISODES if args.quick else DEFAULT_EPISODES):
        parts.append(f"--episodes {args.episodes}")
    if args.seed != 0:
        parts.append(f"--seed {args.seed}")
    for option, value, default in (("--policy-dir", args.policy_dir, "policies"),
                                   ("--data-dir", args.data_dir, "data")):
        if value != default:
            parts.append(f"{option} {value}")
    return " ".join(parts)


def main(argv=None) -> int:
    args = parse_args(argv)
    progress = Progress()
    os.makedirs(args.out, exist_ok=True)
    progress(f"{args.episodes} episodes per evaluation, seed {args.seed}, writing to {args.out}/")
    sections = {}

    runs = evaluate_policies(args, progress)
    sections["policies"] = policy_table(runs)
    sections["held_out"] = held_out_table(runs)
    sections["targets_reached"] = targets_reached_table(runs)
    sections["policy_figures"] = plot_policy_rollouts(runs, args.out)
    progress("drew the policies' rollouts")

    logs = training_logs(args.policy_dir)
    sections["training"] = training_table(logs)
    sections["training_figures"] = plot_training(logs, args.out)

    experts = evaluate_experts(args, progress)
    sections["experts"] = expert_table(experts)
    sections["expert_figures"] = plot_expert_rollouts(experts, args.out)
    demos = load_demonstrations(args, progress)
    sections["demonstrations"] = demonstration_table(demos)
    sections["demonstration_figures"] = plot_demonstrations(demos, args.out, args.quick)
    progress("drew the experts and the demonstrations")

    intents = evaluate_intents(args, progress)
    sections["intent_runs"] = intents
    sections["intent"] = intent_table(intents)
    sections["intent_figures"] = plot_intent_runs(intents, args.out)

    assistance = evaluate_assistance(args, progress)
    sections["assistance"] = assistance_table(assistance)
    sections["assistance_figures"] = plot_assistance_runs(assistance, args.out)

    path = os.path.join(args.out, "results.md")
    write_text(path, build_markdown(args, command_line(args), sections))
    print(markdown_table(sections["policies"]))
    print(f"wrote {path} and {sum(len(sections[k]) for k in sections if k.endswith('_figures'))} figures")
    progress("done")
    return 0


if __name__ == "__main__":
    sys.exit(main())
