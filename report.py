"""The results report: every number and figure of the write-up, measured and drawn anew.

    python report.py [--episodes 1000] [--seed 0] [--out reports] [--quick]
                     [--policy-dir policies] [--data-dir data]

Headless and seeded, through the other scripts' public functions (no text parsing):

- the shipped policies (IL, ILDIST, CoIL): `evaluation.rollout`, the loop of test_il.py,
  test_ildist.py and test_coil.py, on seeds seed .. seed+episodes-1 and on held-out starts;
  next to each intersection policy the same kind trained on the path tracker's
  demonstrations, from `<policy-dir>/expert` (the same default commands, run with
  `--data-dir <data-dir>/expert --policy-dir <policy-dir>/expert`), "not shipped" where absent;
- the drivers of `carlo.drivers` as `collect_data.py --driver D --evaluate` scores them:
  the scripted experts (the path tracker in the intersection) and the simulated keyboard
  human, whose drives are the intersection's demonstrations;
- the demonstrations of `<data-dir>` and, in the intersection, the path tracker's of
  `<data-dir>/expert`;
- intent inference with simulated drivers (`intent.run_intent_inference`), and
  over the recorded intersection drives (`intent.py`), each by both rules of `intent.RULES`
  (summed posteriors, the course's; summed log-likelihoods) with how far before the
  crossing each knows the goal;
- shared autonomy, each episode alone and assisted (`assistance.run_shared_autonomy`).

It writes `<out>/results.md` (tables with 95% Wilson intervals, built with pandas) and the
PNG figures it links to: the demonstrations' paths, the policies' and drivers' rollouts
over the map (successes and failures apart), the training-loss curves from
`<policy-dir>/*.csv`, goal probabilities over time, when each intent rule knows the goal,
and the shared-autonomy paths alone and assisted. A policy that is absent is reported as
"not trained". Every file is written atomically, and the same arguments give the same
files (no clock time goes into them; progress and timings go to stderr). `--quick` runs 20
episodes everywhere, for a smoke test.
"""
from __future__ import annotations

import argparse
import logging
import math
import os
import sys
import time
from dataclasses import dataclass

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")  # keep TensorFlow's start-up chatter out

import numpy as np
import pandas as pd

import carlo
from carlo.files import save_figure, write_atomically
from hri import evaluation
from hri import intent
from carlo.agents import CAR_FRICTION, CAR_SIZE
from carlo.entities import bicycle_step
from carlo.experts import get_expert
from carlo.scenarios.base import (ACTION_HIGH, ACTION_LOW, BUILDING_WIDTH, CAR_REAR_DIST, DT,
                                  EGO_MAX_SPEED, EGO_MIN_SPEED, MAP_HEIGHT, MAP_WIDTH)
from carlo.scenarios.circularroad import OUTER_RADIUS, RING_CENTER
from carlo.scenarios.lanechange import LEFT_LANE_X, RIGHT_LANE_X
from utils import goals, obs_sizes

DEFAULT_EPISODES = 1000
# The summary table sits between these lines, in reports/results.md and in the README.
SUMMARY_START = "<!-- summary table: written by report.py -->"
SUMMARY_END = "<!-- end of the summary table -->"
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
# Issue 9: the intersection's demonstrations come from the simulated keyboard human; the
# same kinds trained on the path tracker's drives (<data-dir>/expert) are kept in
# <policy-dir>/expert for comparison. Lanechange and circularroad keep the course's
# scripted drivers, so their policies have no comparison row.
COMPARISON_FOLDER = "expert"
COMPARED_SCENARIOS = ("intersection",)
SHIPPED_TRAINED_ON = {"intersection": "keyboard human"}  # elsewhere: "scripted driver"
COMPARISON_TRAINED_ON = "path tracker"
# Issue 5: intent-inference accuracy of the expert driver, and what assistance may do to
# the success rate: lift the human by at least 0.15, cost the expert at most 0.02. Issue 9:
# the simulated keyboard human is read right >= 0.95 of the time in every scenario. The
# targets are the default rule's ("posterior", the course's).
# In the intersection the shipped ILDIST networks model the keyboard human (issue 9), so
# the path tracker is no longer the driver they are meant to read (its models, in
# policies/expert, read its drives in the rules table below).
INTENT_TARGETS = {("lanechange", "expert"): 0.95,
                  ("intersection", "human"): 0.95, ("lanechange", "human"): 0.95,
                  ("circularroad", "human"): 0.95}
INTENT_RUNS = [("intersection", "expert"), ("intersection", "human"),
               ("lanechange", "expert"), ("lanechange", "human"),
               ("circularroad", "expert"), ("circularroad", "human")]
ASSISTANCE_TARGETS = {"human": ("lift", 0.15), "expert": ("cost", 0.02)}
ASSISTANCE_SCENARIOS = ("lanechange", "circularroad")
ASSISTANCE_DRIVERS = ("human", "expert")  # "human": carlo.drivers' keyboard human ("noisy")

# Where speed and heading sit in each scenario's observation (spec sections 4-6); with
# the action they predict the next row's, which is how episodes are told apart in data/.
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


# ---- policies -----------------------------------------------------------------------------
@dataclass
class PolicyRun:
    kind: str
    scenario: str
    goal: str
    target: float | None  # None: a comparison row, which has no target
    status: str  # "ok", "not trained", "not shipped", or why the file could not be used
    result: evaluation.RolloutResult | None = None
    held_out: evaluation.RolloutResult | None = None
    trained_on: str = "scripted driver"  # whose demonstrations the policy learnt from

    @property
    def comparison(self) -> bool:
        return self.target is None


def policy_act(kind: str, scenario: str, goal: str, policy_dir: str, missing: str = "not trained"):
    """(act, status): the saved policy as an act function, as the test scripts build it,
    or None and the reason (`missing` for a missing file)."""
    from hri import policy_files

    path = policy_files.policy_path(policy_dir, scenario, goal, kind)
    if not os.path.exists(path):
        return None, missing
    try:
        model = policy_files.load_policy(path)
        evaluation.check_model(model, scenario, kind, path)
    except (ValueError, policy_files.TrainingError) as err:
        return None, f"unusable: {err}"
    if kind == "IL":
        return evaluation.il_act(model, scenario), "ok"
    if kind == "ILDIST":
        return evaluation.ildist_act(model, scenario), "ok"  # the mean, as test_ildist.py
    return evaluation.coil_act(model, scenario, goals[scenario].index(goal)), "ok"


def comparison_dir(folder: str) -> str:
    """<folder>/expert: where the path tracker's demonstrations, or the policies trained on
    them, are kept."""
    return os.path.join(folder, COMPARISON_FOLDER)


def policy_runs() -> list[tuple[str, str, str, float | None, str]]:
    """(kind, scenario, goal, target, trained on) of every row of the policy table: each
    shipped policy, and after each one of COMPARED_SCENARIOS its path-tracker twin (no target)."""
    rows = []
    for kind, scenario, goal, target in POLICIES:
        rows.append((kind, scenario, goal, target, SHIPPED_TRAINED_ON.get(scenario, "scripted driver")))
        if scenario in COMPARED_SCENARIOS:
            rows.append((kind, scenario, goal, None, COMPARISON_TRAINED_ON))
    return rows


def evaluate_policies(args, progress) -> list[PolicyRun]:
    runs = []
    for kind, scenario, goal, target, trained_on in policy_runs():
        if target is None:
            act, status = policy_act(kind, scenario, goal, comparison_dir(args.policy_dir), "not shipped")
        else:
            act, status = policy_act(kind, scenario, goal, args.policy_dir)
        run = PolicyRun(kind, scenario, goal, target, status, trained_on=trained_on)
        name = f"{kind} {scenario} {goal} ({trained_on})"
        if act is not None:
            run.result = evaluation.rollout(scenario, goal, act, args.episodes, args.seed, record=True)
            run.held_out = evaluation.rollout(scenario, goal, act, args.episodes,
                                              HELD_OUT_SEED_OFFSET + args.seed)
            progress(f"{name}: success {run.result.success_rate:.3f} "
                     f"(held-out {run.held_out.success_rate:.3f}) over {args.episodes} episodes")
        else:
            progress(f"{name}: {status}")
        runs.append(run)
    return runs


def policy_table(runs: list[PolicyRun]) -> pd.DataFrame:
    rows = []
    for run in runs:
        row = {"policy": run.kind, "scenario": run.scenario,
               "goal": run.goal + (" (command u)" if run.kind == "CoIL" else ""),
               "trained on": run.trained_on}
        target = "" if run.comparison else f">= {run.target:.2f}"
        if run.result is None:
            row.update({"success rate": run.status, "95% interval": "", "episodes": "",
                        "target": target, "meets target": ""})
        else:
            rate, interval = rate_cells(run.result.successes, run.result.episodes)
            meets = "" if run.comparison else (
                "yes" if run.result.success_rate >= run.target else "**no**")
            row.update({"success rate": rate, "95% interval": interval,
                        "episodes": run.result.episodes, "target": target, "meets target": meets})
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
                     "trained on": run.trained_on,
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
        row = {"policy": run.kind, "scenario": run.scenario, "trained on": run.trained_on,
               "episodes": run.result.episodes}
        for k, name in enumerate(names):
            row[f"reached {name}"] = int(np.sum(run.result.reached_goal == k))
        row["reached none"] = int(np.sum(run.result.reached_goal < 0))
        rows.append(row)
    return pd.DataFrame(rows)


def summary_table(runs: list[PolicyRun], experts: dict, humans: dict) -> pd.DataFrame:
    """The README's results table: a row per policy kind, scenario and kind of goal (each
    goal, or 'all'), the goals' rates side by side, the lowest rate's interval, and the
    comparison rows' rates; then the keyboard human and the experts."""
    def rates(results) -> str:
        return " / ".join("n/a" if r is None else f"{r.success_rate:.3f}" for r in results)

    def lowest_interval(results, names) -> str:
        done = [(r, name) for r, name in zip(results, names) if r is not None]
        if not done:
            return ""
        low, name = min(done, key=lambda pair: pair[0].success_rate)
        interval = rate_cells(low.successes, low.episodes)[1]
        return interval if len(done) == 1 else f"{name}: {interval}"

    rows, groups = [], {}
    for run in runs:
        key = (run.kind, run.scenario, run.goal == "all")
        groups.setdefault(key, {"names": [], "shipped": [], "compared": [], "target": None})
        group = groups[key]
        if run.comparison:
            group["compared"].append(run.result)
        else:
            group["names"].append(run.goal)
            group["shipped"].append(run.result)
            group["target"] = run.target
    for (kind, scenario, any_goal), group in groups.items():
        goal_names = group["names"]
        label = (f"{scenario} all (any target)" if any_goal else
                 f"{scenario}{', u =' if kind == 'CoIL' else ''} {' / '.join(goal_names)}")
        rows.append({"policy": kind, "goal": label,
                     "success (shipped data)": rates(group["shipped"]),
                     "95% interval (lowest)": lowest_interval(group["shipped"], goal_names),
                     "target": f">= {group['target']:.2f}",
                     "path tracker's data": rates(group["compared"]) if group["compared"] else ""})
    intersection = [(goal, result) for (scenario, goal), result in humans.items() if scenario == "intersection"]
    if intersection:
        rows.append({"policy": "keyboard human", "goal": "intersection " + " / ".join(g for g, _ in intersection),
                     "success (shipped data)": rates([r for _, r in intersection]),
                     "95% interval (lowest)": lowest_interval([r for _, r in intersection],
                                                              [g for g, _ in intersection]),
                     "target": "(people fail sometimes)", "path tracker's data": ""})
    if experts:
        expert_rates = [r.success_rate for r in experts.values()]
        rows.append({"policy": "experts", "goal": "every scenario and goal",
                     "success (shipped data)": f"{min(expert_rates):.3f}-{max(expert_rates):.3f}",
                     "95% interval (lowest)": "", "target": ">= 0.99", "path tracker's data": ""})
    return pd.DataFrame(rows)


# ---- experts and the keyboard human -----------------------------------------------------
def evaluate_experts(args, progress) -> dict:
    """Each scenario's scripted expert per goal: seeds seed.., its noise from a generator
    seeded [seed, 0], so the rates equal `collect_data.py --driver expert --evaluate`'s."""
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


def evaluate_humans(args, progress) -> dict:
    """The simulated keyboard human (carlo.drivers, 'human') per scenario and goal, as
    `collect_data.py --driver human --evaluate` scores it: seeds seed.., every episode
    going for the goal, the driver's randomness from a generator seeded [seed, 0]."""
    from carlo.drivers import make_driver

    results = {}
    for scenario in goals:
        for g, goal in enumerate(goals[scenario]):
            driver = make_driver("human", scenario, np.full(args.episodes, g),
                                 np.random.default_rng([args.seed, 0]))
            results[scenario, goal] = evaluation.rollout(scenario, goal, driver.act, args.episodes,
                                                         args.seed, record=True)
            progress(f"keyboard human {scenario} {goal}: success "
                     f"{results[scenario, goal].success_rate:.3f}")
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


def human_sentence(results: dict) -> str:
    """'... 0.950 (left), 0.920 (straight) and 0.910 (right) ...': the intersection's rates."""
    rates = [f"{results[key].success_rate:.3f} ({key[1]})" for key in results if key[0] == "intersection"]
    if not rates:
        return ""
    listed = ", ".join(rates[:-1]) + (" and " if len(rates) > 1 else "") + rates[-1]
    return (f"People fail sometimes: in the intersection the keyboard human reaches its goal in "
            f"{listed} of its drives. `collect_data.py` keeps only the drives that reach the "
            "goal, as the course made its files, so the demonstrations hold no failed drive.")


# ---- demonstrations -----------------------------------------------------------------------
def split_episodes(data: np.ndarray, scenario: str) -> list[np.ndarray]:
    """The episodes of a demonstration file (it has no episode column).

    Within an episode, a row's speed and heading follow from the row before and its action
    by the bicycle model, exactly; a new episode starts from a fresh random draw. So a row
    whose speed or heading the previous row does not predict starts an episode.
    """
    speed_col, heading_col = (carlo.SCENARIOS[scenario].column(name) for name in ("speed", "heading"))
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
    speed_col, heading_col = (carlo.SCENARIOS[scenario].column(name) for name in ("speed", "heading"))
    n_obs = obs_sizes[scenario]
    # The files hold the actions as the driver gave them: a keyboard human's noisy keys may
    # pass the limits, and the car clips them (carlo.scenarios.base.clip_actions).
    steering = np.clip(rows[:, n_obs], ACTION_LOW[0], ACTION_HIGH[0])
    throttle = np.clip(rows[:, n_obs + 1], ACTION_LOW[1], ACTION_HIGH[1])
    return bicycle_step(x, y, rows[:, heading_col], rows[:, speed_col], steering, throttle,
                        lr=CAR_REAR_DIST, friction=CAR_FRICTION,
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
        x, y, intersection_y = carlo.IntersectionScenario.entries(episode, "x", "y", "intersection_y")
        return np.stack([x, y - intersection_y + REFERENCE_INTERSECTION_Y], axis=1)
    if scenario == "lanechange":
        _, dy, _, _, _ = _step(episode, scenario, 0.0, 0.0)
        y = np.concatenate([[0.0], np.cumsum(dy)[:-1]])
        return np.stack([episode[:, carlo.LanechangeScenario.column("x")], y], axis=1)
    r, angle = carlo.CircularroadScenario.entries(episode, "r", "angle")
    radius = r + CAR_SIZE.y / 2
    return RING_CENTER + radius[:, None] * np.stack([np.cos(angle), np.sin(angle)], axis=1)


@dataclass
class DemonstrationSet:
    """The demonstration files of one folder: {(scenario, goal): list of episodes}."""
    folder: str
    comparison: bool  # True: <data-dir>/expert, the path tracker's intersection drives
    demos: dict

    def driver(self, scenario: str) -> str:
        if self.comparison:
            return COMPARISON_TRAINED_ON
        return SHIPPED_TRAINED_ON.get(scenario, "scripted driver")


def load_demonstrations(args, progress) -> list[DemonstrationSet]:
    """The files present in --data-dir, and the intersection's in <data-dir>/expert."""
    from utils import data_path

    sets = []
    for folder, comparison, scenarios in ((args.data_dir, False, list(goals)),
                                          (comparison_dir(args.data_dir), True, COMPARED_SCENARIOS)):
        demos = {}
        for scenario in scenarios:
            for goal in goals[scenario]:
                path = data_path(scenario, goal, folder)
                if not os.path.exists(path):
                    progress(f"demonstrations {path}: missing")
                    continue
                demos[scenario, goal] = split_episodes(np.load(path), scenario)
                progress(f"demonstrations {path}: {len(demos[scenario, goal])} episodes")
        sets.append(DemonstrationSet(folder, comparison, demos))
    return sets


def demonstration_table(sets: list[DemonstrationSet]) -> pd.DataFrame:
    rows = []
    for demo_set in sets:
        for (scenario, goal), episodes in demo_set.demos.items():
            lengths = np.array([len(e) for e in episodes])
            throttle = np.concatenate([e[:, obs_sizes[scenario] + 1] for e in episodes])
            rows.append({"folder": f"{demo_set.folder}/", "file": f"{scenario}_{goal}.npy",
                         "driver": demo_set.driver(scenario), "episodes": len(episodes),
                         "rows": int(lengths.sum()),
                         "steps per episode": f"{lengths.min()}-{lengths.max()} (mean {lengths.mean():.0f})",
                         "braking rows": f"{np.mean(throttle < 0):.3f}"})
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
        for path, iy in zip(paths, obs[:, carlo.IntersectionScenario.column("intersection_y")]):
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
    """One figure per (kind, scenario), and one per kind for the path-tracker comparison
    where any of those is shipped; returns [(file name, caption)]."""
    figures = []
    groups = {}
    for run in runs:
        groups.setdefault((run.kind, run.scenario, run.comparison), []).append(run)
    for (kind, scenario, comparison), group in groups.items():
        if comparison and all(run.result is None for run in group):
            continue  # nothing shipped to compare with: the table says so
        figure, axes = new_figure(len(group), scenario)
        for ax, run in zip(axes, group):
            title = f"{kind} {scenario} {run.goal}"
            if run.result is None:
                not_available(ax, scenario, title, run.status)
            else:
                draw_outcomes(ax, scenario, rollout_paths(run.result), run.result.success, title)
        trained_on = group[0].trained_on
        figure.suptitle(f"{kind} policies, {scenario}, trained on the {trained_on}'s drives: rollouts",
                        fontsize=10)
        name = f"rollouts_{kind}_{scenario}{'_' + COMPARISON_FOLDER if comparison else ''}.png"
        save_figure(figure, os.path.join(out, name))
        figures.append((name, f"{kind} policies in {scenario}, trained on the {trained_on}'s "
                              f"demonstrations: the paths of the first {PATHS_DRAWN} evaluated episodes, "
                              f"successes green, failures red (x: where a failure ended){view_note(scenario)}."))
    return figures


def plot_driver_rollouts(results: dict, out: str, driver: str = "expert") -> list[tuple[str, str]]:
    """One figure per scenario of a driver's rollouts (`evaluate_experts`, `evaluate_humans`)."""
    label = "scripted expert" if driver == "expert" else "simulated keyboard human"
    figures = []
    for scenario in goals:
        names = [g for g in goals[scenario] if (scenario, g) in results]
        if not names:
            continue
        figure, axes = new_figure(len(names), scenario)
        for ax, goal in zip(axes, names):
            result = results[scenario, goal]
            draw_outcomes(ax, scenario, rollout_paths(result), result.success, f"{driver} {scenario} {goal}")
        name = f"rollouts_{driver}_{scenario}.png"
        save_figure(figure, os.path.join(out, name))
        figures.append((name, f"The {label} in {scenario}, successes green, failures red{view_note(scenario)}."))
    return figures


def plot_expert_rollouts(results: dict, out: str) -> list[tuple[str, str]]:
    return plot_driver_rollouts(results, out, "expert")


def plot_demonstrations(sets: list[DemonstrationSet], out: str, quick: bool) -> list[tuple[str, str]]:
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
    for demo_set in sets:
        for scenario in goals:
            names = [g for g in goals[scenario] if (scenario, g) in demo_set.demos]
            if not names:
                continue
            driver = demo_set.driver(scenario)
            figure, axes = new_figure(len(names), scenario)
            for ax, goal, color in zip(axes, names, GOAL_COLORS):
                episodes = demo_set.demos[scenario, goal]
                shown = episodes[:DEMONSTRATIONS_DRAWN_QUICK] if quick else episodes
                draw_map(ax, scenario)
                draw_paths(ax, [demonstration_path(e, scenario) for e in shown], color,
                           _alpha(len(shown), 0.6), 0.8)
                ax.set_title(f"{scenario} {goal}: {len(shown)} of {len(episodes)} demonstrations",
                             fontsize=8)
            figure.suptitle(f"{driver} demonstrations, {demo_set.folder}/", fontsize=9)
            suffix = f"_{COMPARISON_FOLDER}" if demo_set.comparison else ""
            name = f"demonstrations_{scenario}{suffix}.png"
            save_figure(figure, os.path.join(out, name))
            figures.append((name, f"Demonstrations in {demo_set.folder}/ for {scenario} ({driver}), one "
                                  f"line per episode: {notes[scenario]}"
                                  f"{view_note(scenario) if scenario == 'lanechange' else ''}."))
    return figures


# ---- training logs ------------------------------------------------------------------------
def training_logs(policy_dir: str) -> dict:
    """{(kind, scenario, goal, trained on): log DataFrame} for the shipped policies' CSV logs
    and those of their path-tracker twins in <policy-dir>/expert."""
    from hri import policy_files

    logs = {}
    for kind, scenario, goal, target, trained_on in policy_runs():
        folder = policy_dir if target is not None else comparison_dir(policy_dir)
        key = (kind, scenario, "all" if kind == "CoIL" else goal, trained_on)
        path = policy_files.log_path(policy_files.policy_path(folder, scenario, goal, kind))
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
    """'0.003 x 300, then 0.001 x 100 (--restore)': the starting learning rate per stretch
    of epochs, a new stretch where the rate changes or the clock restarts (a --restore
    run), with its halving where the log records it ('halving every 75 epochs'; logs
    written before the lr_half_life column say 'starting rate')."""
    seconds = log["seconds"].to_numpy() if "seconds" in log else np.zeros(len(log))
    lr = log["lr"].to_numpy()
    breaks = np.flatnonzero((lr[1:] != lr[:-1]) | (seconds[1:] < seconds[:-1])) + 1
    bounds = np.concatenate([[0], breaks, [len(log)]])
    parts = []
    for k, (a, b) in enumerate(zip(bounds[:-1], bounds[1:])):
        restored = k > 0 and seconds[a] < seconds[a - 1]
        if "lr_half_life" in log and np.isfinite(log["lr_half_life"].iloc[a]):
            halving = f", halving every {log['lr_half_life'].iloc[a]:g} epochs"
        else:
            halving = ", starting rate" if "lr_half_life" not in log else ""
        parts.append(f"{lr[a]:g} x {b - a}" + (" (--restore)" if restored else "") + halving)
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
    for (kind, scenario, goal, trained_on), log in logs.items():
        rows.append({"policy": kind, "scenario": scenario, "goal": goal, "trained on": trained_on,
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
        mine = {key: log for key, log in logs.items()
                if key[0] == kind and key[3] != COMPARISON_TRAINED_ON}
        for (_, scenario, goal, _), log in mine.items():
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
    save_figure(figure, os.path.join(out, name))
    return [(name, "Training loss per epoch from the shipped policies' CSV logs; a dotted line "
                   "marks a change of learning rate.")]


# ---- intent inference ---------------------------------------------------------------------
@dataclass
class IntentRun:
    scenario: str
    driver: str
    status: str
    result: object = None


def evaluate_intents(args, progress) -> list[IntentRun]:
    """intent_inference.py --driver D --episodes N --seed S, for each run: goals drawn per
    episode from default_rng(seed), the driver's noise from default_rng([seed, 1])."""
    from carlo.drivers import make_driver
    from hri.goal_policies import goal_policies_status, plan_episodes

    runs = []
    for scenario, driver in INTENT_RUNS:
        policies, status = goal_policies_status(scenario, args.policy_dir)
        run = IntentRun(scenario, driver, status)
        if policies is not None:
            plan = plan_episodes(scenario, args.episodes, args.seed)
            simulated = make_driver(driver, scenario, plan.goals, plan.driver_rng)
            try:
                run.result = intent.run_intent_inference(scenario, simulated, policies, plan.goals,
                                                         plan.seeds)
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


def confusion_table(run) -> pd.DataFrame:
    """Rows: the driver's goal; columns: the overall prediction ('none': no step scored).
    `run` is an IntentRun or a RuleResult."""
    scenario, true_goals, predictions = (
        (run.scenario, run.result.goals, run.result.predictions) if isinstance(run, IntentRun)
        else (run.scenario, run.true_goals, run.predictions))
    names = goals[scenario]
    label = lambda k: names[k] if k >= 0 else "none"  # noqa: E731
    truth = pd.Categorical([label(k) for k in true_goals], categories=names)
    columns = names + (["none"] if np.any(predictions < 0) else [])
    predicted = pd.Categorical([label(k) for k in predictions], categories=columns)
    table = pd.crosstab(truth, predicted, rownames=["goal"], colnames=["predicted"], dropna=False)
    table = table.reindex(index=names, columns=columns, fill_value=0)
    return table.reset_index().rename(columns={"goal": "driver's goal \\ predicted"})


def plot_intent_runs(runs: list[IntentRun], out: str) -> list[tuple[str, str]]:
    figures = []
    for run in runs:
        if run.result is None:
            continue
        name = f"intent_{run.scenario}_{run.driver}.png"
        intent.plot_intents(run.result, os.path.join(out, name))
        counted = ("the steps approaching the intersection (shaded) count"
                   if run.scenario == "intersection" else "every step counts")
        figures.append((name, f"P(g | o, a) over time, {run.scenario}, {run.driver} driver, the "
                              f"first episodes; {counted} towards the overall prediction."))
    return figures


# ---- the two intent rules side by side ----------------------------------------------------
@dataclass
class RuleResult:
    """One set of drives scored by one rule of intent.RULES."""
    drives: str  # what was driven: "simulated keyboard human", "keyboard human demonstrations, data/"
    scenario: str
    models: str  # whose drives the goals' ILDIST networks learnt from
    rule: str
    status: str
    true_goals: np.ndarray | None = None
    predictions: np.ndarray | None = None
    knowing: np.ndarray | None = None  # (D,) y - iy where it knows the goal (intersection)

    @property
    def accuracy(self) -> float:
        return float(np.mean(self.predictions == self.true_goals))


SIMULATED_DRIVERS = {"expert": "simulated expert", "human": "simulated keyboard human"}


def simulated_rule_results(runs: list[IntentRun]) -> list[RuleResult]:
    """Both rules over each simulated-driver run: the same steps' log-likelihoods, summed
    the two ways (IntentResult.predictions_by), no second drive."""
    results = []
    for run in runs:
        drives = SIMULATED_DRIVERS.get(run.driver, run.driver)
        models = SHIPPED_TRAINED_ON.get(run.scenario, "scripted driver")
        for rule in intent.RULES:
            entry = RuleResult(drives, run.scenario, models, rule, run.status)
            result = run.result
            if result is not None:
                entry.predictions = result.predictions_by(rule)
                entry.true_goals = result.goals
                if run.scenario == "intersection":
                    entry.knowing = result.knowing_positions(rule)
            results.append(entry)
    return results


def evaluate_intent_demonstrations(args, progress) -> list[RuleResult]:
    """`intent_inference.py --scenario intersection --demonstrations DIR [--rule R]` over the
    intersection drives of --data-dir and <data-dir>/expert, with the shipped ILDIST
    networks and those trained on the path tracker's drives (<policy-dir>/expert), by
    every rule: intent.read_demonstrations, then one pass of the counted rows through the
    networks per pair, and each rule's sum of them."""
    from hri.goal_policies import goal_policies_status

    scenario = "intersection"
    n_obs = obs_sizes[scenario]
    policy_sets = [(args.policy_dir, SHIPPED_TRAINED_ON[scenario], "not trained"),
                   (comparison_dir(args.policy_dir), COMPARISON_TRAINED_ON, "not shipped")]
    loaded = {}
    results = []
    for folder, comparison in ((args.data_dir, False), (comparison_dir(args.data_dir), True)):
        driver = COMPARISON_TRAINED_ON if comparison else SHIPPED_TRAINED_ON[scenario]
        drives = f"{driver} demonstrations, {folder}/"
        try:
            data, drive, true_goals, files = intent.read_demonstrations(scenario, folder)
        except (FileNotFoundError, ValueError) as err:
            progress(f"intent rules over {folder}/: {err}")
            continue
        obs, actions = data[:, :n_obs], data[:, n_obs:]
        counted = intent.scored_steps(scenario, obs)
        offsets = intent.crossing_offsets(scenario, obs)
        for policy_dir, models, missing in policy_sets:
            if policy_dir not in loaded:
                policies, status = goal_policies_status(scenario, policy_dir)
                loaded[policy_dir] = (policies, missing if status == "not trained" else status)
            policies, status = loaded[policy_dir]
            log_likelihood = None
            if policies is not None:
                try:
                    log_likelihood = intent.counted_log_likelihoods(
                        policies.gaussians, obs, actions, counted, len(goals[scenario]))
                    status = "ok"
                except ValueError as err:  # e.g. a covariance that is not positive definite
                    status = f"failed: {err}"
            for rule in intent.RULES:
                entry = RuleResult(drives, scenario, models, rule, status)
                if log_likelihood is not None:
                    _, entry.predictions = intent.drive_scores(log_likelihood, drive, counted,
                                                               len(true_goals), rule)
                    entry.true_goals = true_goals
                    entry.knowing = intent.knowing_positions(log_likelihood, drive, true_goals,
                                                             offsets, counted, rule)
                    median, share, _ = intent.knowing_summary(entry.knowing)
                    progress(f"intent over {folder}/ ({len(true_goals)} drives), ILDIST of the "
                             f"{models}, {rule}: accuracy {entry.accuracy:.3f}, knows the goal at "
                             f"median y - iy {median_cell(median)}, {share:.3f} of drives "
                             f">= {intent.KNOWS_EARLY:g} m before")
                else:
                    progress(f"intent over {folder}/, ILDIST of the {models}: {status}")
                results.append(entry)
    return results


def median_cell(median: float) -> str:
    """intent.knowing_summary's median as a cell: '-11.29 m', or 'never' where most drives
    never settle on their goal (the median is then a drive that never knows)."""
    return "never (most drives)" if np.isinf(median) else f"{median:+.2f} m"


def rule_table(results: list[RuleResult]) -> pd.DataFrame:
    early = f"knows it >= {intent.KNOWS_EARLY:g} m before"
    rows = []
    for entry in results:
        row = {"drives": entry.drives, "scenario": entry.scenario,
               "ILDIST trained on": entry.models,
               "rule": entry.rule + (" (default)" if entry.rule == "posterior" else "")}
        if entry.predictions is None:
            row.update({"accuracy": entry.status, "95% interval": "", "count": "",
                        "knows the goal: median y - iy": "", early: "", "never knows": ""})
        else:
            correct = int(np.sum(entry.predictions == entry.true_goals))
            accuracy, interval = rate_cells(correct, len(entry.true_goals))
            row.update({"accuracy": accuracy, "95% interval": interval, "count": len(entry.true_goals)})
            if entry.knowing is None:
                row.update({"knows the goal: median y - iy": "(no crossing)", early: "", "never knows": ""})
            else:
                median, share, never = intent.knowing_summary(entry.knowing)
                row.update({"knows the goal: median y - iy": median_cell(median),
                            early: f"{share:.3f}", "never knows": never})
        rows.append(row)
    return pd.DataFrame(rows).rename(columns={"count": "drives counted"})


def plot_knowing(results: list[RuleResult], out: str) -> list[tuple[str, str]]:
    """For each intersection set of drives: the share of drives whose running prediction has
    settled on the true goal by each y - iy, one line per rule."""
    from matplotlib.figure import Figure

    groups = {}
    for entry in results:
        if entry.scenario == "intersection" and entry.knowing is not None:
            groups.setdefault((entry.drives, entry.models), []).append(entry)
    if not groups:
        return []
    columns = min(len(groups), 3)
    rows = math.ceil(len(groups) / columns)
    figure = Figure(figsize=(4.2 * columns, 3.3 * rows), layout="constrained")
    axes = figure.subplots(rows, columns, squeeze=False)
    for ax in axes.ravel()[len(groups):]:
        ax.set_axis_off()
    for ax, ((drives, models), entries) in zip(axes.ravel(), groups.items()):
        known_all = np.concatenate([e.knowing[~np.isnan(e.knowing)] for e in entries])
        left, right = ((known_all.min() - 1.0, max(known_all.max(), 0.0) + 1.0) if len(known_all)
                       else (-intent.KNOWS_EARLY - 1.0, 1.0))
        for entry, color in zip(entries, GOAL_COLORS):
            known = np.sort(entry.knowing[~np.isnan(entry.knowing)])
            share = np.arange(1, len(known) + 1) / len(entry.knowing)
            last = share[-1:] if len(share) else [0.0]
            ax.step(np.concatenate([[left], known, [right]]), np.concatenate([[0.0], share, last]),
                    where="post", color=color, lw=1.4, label=f"{entry.rule} ({entry.accuracy:.3f} right)")
        ax.axvline(-intent.KNOWS_EARLY, color="0.5", ls=":", lw=0.9)
        ax.set_title(f"{drives}\nILDIST of the {models}", fontsize=8)
        ax.set_xlabel("y - iy (m; the crossing's centre at 0)", fontsize=8)
        ax.set_xlim(left, right)
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper left")
    for ax in axes[:, 0]:
        ax.set_ylabel("share of drives that know the goal", fontsize=8)
    figure.suptitle("When each intent rule knows the goal, intersection", fontsize=10)
    name = "intent_rules_intersection.png"
    save_figure(figure, os.path.join(out, name))
    return [(name, "Intent rules in the intersection: the share of drives whose running prediction "
                   "has settled on the true goal (and stays there to the end of the approach) by "
                   f"each y - iy; the dotted line is {intent.KNOWS_EARLY:g} m before the crossing. "
                   "Drives the rule gets wrong never count.")]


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
    <policy-dir>/human holds models of the keyboard human, it is also run with those."""
    from hri.assistance import run_shared_autonomy
    from hri.goal_policies import goal_policies_status, plan_episodes

    runs = []
    for scenario in ASSISTANCE_SCENARIOS:
        models = [("policies", args.policy_dir)]
        human_dir = os.path.join(args.policy_dir, "human")
        if all(os.path.exists(os.path.join(human_dir, f"{scenario}_{g}_ILDIST.keras")) for g in goals[scenario]):
            models.append(("human", human_dir))
        for model_name, model_dir in models:
            policies, status = goal_policies_status(scenario, model_dir)
            for driver in ASSISTANCE_DRIVERS:
                run = AssistanceRun(scenario, driver, model_name, status)
                if policies is not None:
                    plan = plan_episodes(scenario, args.episodes, args.seed)
                    try:
                        run.result = run_shared_autonomy(scenario, driver, policies, plan.goals,
                                                         plan.seeds, plan.driver_rng)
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
               "ILDIST (expert data)" if run.model == "policies" else "ILDIST (keyboard-human data)"}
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
    from hri.assistance import plot_assistance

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
        save_figure(figure, os.path.join(out, name))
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
# ---- beyond the handout: the benches' learning curves and DAgger (issue 10) --------------
LEARNING_CURVES = ("learning_curves.csv", "learning_curves.png", "dagger.csv", "dagger.png")


def learning_curve_tables(out: str):
    """(curves table, DAgger table) from the CSVs that `bench/learning_curves.py` and
    `bench/dagger_vs_bc.py` write into `out`, or None where they are absent (the report
    reads them; it does not rerun the benches, which take a quarter of an hour)."""
    paths = [os.path.join(out, name) for name in LEARNING_CURVES]
    if not all(os.path.exists(path) for path in paths):
        return None
    cell = lambda row: (f"{row['median']:.3f}" if row["max"] - row["min"] <= 0.005 else  # noqa: E731
                        f"{row['median']:.3f} ({row['min']:.2f}-{row['max']:.2f})")
    curves = pd.read_csv(paths[0])
    curves["cell"] = curves.apply(cell, axis=1)
    curves["data"] = curves["source"].map({"human": "keyboard human", "expert": "path tracker"})
    wide = curves.pivot_table(index=["kind", "goal", "data"], columns="drives", values="cell",
                              aggfunc="first", sort=False).reset_index()
    wide.columns = [f"{c} drives" if isinstance(c, (int, np.integer)) else c for c in wide.columns]
    dagger = pd.read_csv(paths[2])
    rounds = pd.DataFrame({
        "curve": dagger["curve"],
        "round": [f"{int(r)}" if np.isfinite(r) else "" for r in dagger["round"]],
        "drives": dagger["drives"], "labelled steps": dagger["steps"],
        "success": dagger.apply(cell, axis=1)})
    return wide, rounds


def figure_lines(figures) -> list[str]:
    lines = []
    for name, caption in figures:
        lines += [f"![{name}]({name})", "", f"*{caption}*", ""]
    return lines


def build_markdown(args, command: str, sections: dict) -> str:
    s = sections
    policy_cmp, data_cmp = comparison_dir(args.policy_dir), comparison_dir(args.data_dir)
    lines = [
        "# Results",
        "",
        f"Generated by `{command}`; do not edit by hand, rerun it. Every number below comes "
        "from running the simulator, seeded, through the scripts' own functions; the same "
        "command gives the same file.",
        "",
        f"- Episodes: {args.episodes} per row of every table of simulated drives, episode i "
        f"seeded {args.seed} + i (what `python test_il.py --episodes {args.episodes} --seed "
        f"{args.seed}` runs); the recorded demonstrations are counted whole.",
        f"- Policies from `{args.policy_dir}/`, demonstrations from `{args.data_dir}/`; for "
        f"comparison, intersection policies from `{policy_cmp}/` and demonstrations from "
        f"`{data_cmp}/` (the path tracker's).",
        "- Intervals: 95% Wilson score intervals, except the change in shared autonomy "
        "(a paired normal-approximation interval).",
    ]
    if args.quick:
        lines.append(f"- **--quick**: a smoke test of the report; {args.episodes} episodes are too "
                     "few to judge the targets.")
    lines += [
        "",
        "## Summary",
        "",
        "The README's results table (a test holds the two equal): each row's goals side by side "
        "(shipped policies and demonstrations), the 95% interval of the lowest of them, and the "
        "same default commands on the path tracker's demonstrations. The tables below have "
        "every row.",
        "",
        SUMMARY_START,
        markdown_table(s["summary"]),
        SUMMARY_END,
        "",
        "## Imitation policies",
        "",
        "IL drives with its output, ILDIST with the mean of its Gaussian (as `test_ildist.py`), "
        "CoIL with the command u set to the goal. A success is reaching the goal's target "
        "without a collision within 200 steps (circularroad: in the goal lane at the end, "
        "no collision); for IL 'all' any target counts.",
        "",
        f"The intersection's shipped policies (`{args.policy_dir}/`) learnt from the keyboard "
        f"human's demonstrations; lanechange and circularroad keep the course's scripted drivers. "
        f"Under each intersection policy, a comparison row without a target: the same kind, "
        f"trained with the same default command on the path tracker's demonstrations "
        f"(`--data-dir {data_cmp} --policy-dir {policy_cmp}`); 'not shipped' where that file "
        "is absent.",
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
    if s.get("learning_curves") is not None:
        curves, rounds = s["learning_curves"]
        lines += ["## Beyond the handout: how much demonstration is enough, and DAgger", "",
                  "Read from the CSVs of `python bench/learning_curves.py` and `python "
                  "bench/dagger_vs_bc.py` (they train 252 and 99 policies, about 22 and 7 "
                  "minutes on two cores; this report does not rerun them). Success over 300 seeded episodes, the "
                  "median over training seeds 0, 1 and 2 (their range in brackets where it is "
                  "wider than 0.005); each point is the train script's default recipe on the first "
                  "N drives per goal (`--drives N`), as the benches last ran it, and so is the "
                  "DAgger comparison below (`learning_curves.md` says on which drives and recipe). "
                  "The findings are in "
                  "`learning_curves.md` and `docs/answers.md`, Problem 2.", "",
                  markdown_table(curves), "",
                  "![learning_curves.png](learning_curves.png)", "",
                  "DAgger (`train_dagger.py`) on the straight goal, per round, and behaviour "
                  "cloning (IL) on the first drives with as many labelled steps (drives: the "
                  "human drives plus those whose states the expert labelled):", "",
                  markdown_table(rounds), "",
                  "![dagger.png](dagger.png)", ""]
    lines += ["## Training", "",
              "From each policy's CSV log (one row per epoch). The schedule lists the Adam "
              "learning rate each stretch of epochs starts from, and how it halves (every "
              "`--lr-half-life` epochs, counted from the policy's first epoch); logs that "
              "predate the log's `lr_half_life` column record only the starting rate (the "
              "shipped policies were trained with the train scripts' default half-lives). "
              "'(--restore)' marks a stretch that continued a saved run with its optimizer "
              "state.", ""]
    lines += [markdown_table(s["training"]), ""] if len(s["training"]) else ["No training logs found.", ""]
    lines += figure_lines(s["training_figures"])
    lines += ["## Drivers and demonstrations", "",
              "The scripted experts of `carlo.experts` (in the intersection the path tracker, "
              f"whose drives are in `{data_cmp}/`; elsewhere the course's drivers, whose drives "
              f"are in `{args.data_dir}/`), scored as "
              f"`python collect_data.py --driver expert --evaluate --episodes {args.episodes} "
              f"--seed {args.seed}` scores them:", "",
              markdown_table(s["experts"]), "",
              "The simulated keyboard human (`carlo.drivers`, `--driver human`; `noisy` is its old "
              "name), whose drives are the intersection's demonstrations, scored as `python "
              f"collect_data.py --driver human --evaluate --episodes {args.episodes} --seed "
              f"{args.seed}` scores it. In the intersection it steers and throttles with the keys; "
              "in lanechange and circularroad it steers and the scripted driver gives the throttle "
              "(there it is the human whom shared autonomy assists, below, driving alone).",
              "", markdown_table(s["humans"]), ""]
    if s["human_sentence"]:
        lines += [s["human_sentence"], ""]
    if len(s["demonstrations"]):
        lines += ["The demonstration files, split into episodes (the files have no episode "
                  "column: a row whose speed and heading the previous row's bicycle-model step "
                  "does not predict starts an episode); 'braking rows' is the share of rows "
                  "with a negative throttle:", "",
                  markdown_table(s["demonstrations"]), ""]
    lines += (figure_lines(s["demonstration_figures"]) + figure_lines(s["expert_figures"])
              + figure_lines(s["human_figures"]))
    lines += ["## Intent inference", "",
              "Headless `intent_inference.py --driver D`: a simulated driver goes for a goal "
              "drawn per episode; each step's P(g | o, a) comes from the goals' shipped ILDIST "
              "networks with a uniform prior, and the overall prediction is the goal with the "
              "largest summed posterior (in the intersection over the steps approaching it). "
              "The human driver is the simulated keyboard human (`noisy` is its old name).", "",
              markdown_table(s["intent"]), ""]
    for run in s["intent_runs"]:
        if run.result is not None:
            lines += [f"Confusion, {run.scenario}, {run.driver} driver:", "",
                      markdown_table(confusion_table(run)), ""]
    rules = "; ".join(f"`{rule}` {intent.RULE_DESCRIPTIONS[rule]}" for rule in intent.RULES)
    lines += ["### The two intent rules side by side", "",
              f"How the counted steps add up (`--rule`): {rules} (the course's rule is the first, "
              "the default). Each rule is scored on the same steps' log-likelihoods. 'Knows the "
              "goal' is y - iy (metres past the crossing's centre line, negative before it) at "
              "the first counted step from which the running prediction stays the true goal to "
              "the end of the approach; the median counts a drive that never settles as the "
              "latest.", "",
              f"Over the recorded intersection drives (`python intent_inference.py --scenario "
              f"intersection --demonstrations DIR --rule R`, DIR `{args.data_dir}` or "
              f"`{data_cmp}`), with the shipped ILDIST networks and with those trained on the "
              "path tracker's drives:", ""]
    if len(s["rules_recorded"]):
        lines += [markdown_table(s["rules_recorded"]), ""]
    else:
        lines += ["No intersection demonstrations found.", ""]
    for entry in s["rule_confusions"]:
        lines += [f"Confusion, {entry.drives}, ILDIST of the {entry.models}, {entry.rule} rule:", "",
                  markdown_table(confusion_table(entry)), ""]
    lines += ["Over the simulated drivers above (the same drives, both rules):", "",
              markdown_table(s["rules_simulated"]), ""]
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
    # Every policy file becomes its own traced tf.function (evaluation.compiled); after a few
    # dozen, TensorFlow's heuristic warns of "retracing", which one trace per function is not.
    logging.getLogger("tensorflow").setLevel(logging.ERROR)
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

    sections["learning_curves"] = learning_curve_tables(args.out)

    logs = training_logs(args.policy_dir)
    sections["training"] = training_table(logs)
    sections["training_figures"] = plot_training(logs, args.out)

    experts = evaluate_experts(args, progress)
    sections["experts"] = expert_table(experts)
    sections["expert_figures"] = plot_expert_rollouts(experts, args.out)
    humans = evaluate_humans(args, progress)
    sections["humans"] = expert_table(humans)
    sections["summary"] = summary_table(runs, experts, humans)
    sections["human_sentence"] = human_sentence(humans)
    sections["human_figures"] = plot_driver_rollouts(humans, args.out, "human")
    demos = load_demonstrations(args, progress)
    sections["demonstrations"] = demonstration_table(demos)
    sections["demonstration_figures"] = plot_demonstrations(demos, args.out, args.quick)
    progress("drew the drivers and the demonstrations")

    intents = evaluate_intents(args, progress)
    sections["intent_runs"] = intents
    sections["intent"] = intent_table(intents)
    simulated = simulated_rule_results(intents)
    recorded = evaluate_intent_demonstrations(args, progress)
    sections["rules_simulated"] = rule_table(simulated)
    sections["rules_recorded"] = rule_table(recorded)
    sections["rule_confusions"] = [e for e in recorded if e.predictions is not None and e.rule == "posterior"
                                   and e.models == SHIPPED_TRAINED_ON["intersection"]]
    sections["intent_figures"] = plot_intent_runs(intents, args.out) + plot_knowing(recorded + simulated, args.out)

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
