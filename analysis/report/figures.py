"""The report's figures: paths over the map (demonstrations, rollouts, shared autonomy),
training losses, goal probabilities and when each intent rule knows the goal."""
from __future__ import annotations

import math
import os

import numpy as np

import carlo
from carlo.agents import CAR_SIZE
from carlo.files import save_figure
from carlo.scenarios.base import BUILDING_WIDTH, MAP_HEIGHT, MAP_WIDTH
from carlo.scenarios.circularroad import OUTER_RADIUS, RING_CENTER
from carlo.scenarios.lanechange import LEFT_LANE_X, RIGHT_LANE_X
from hri import evaluation, intent
from analysis.report.evaluations import (ASSISTANCE_SCENARIOS, COMPARISON_FOLDER, COMPARISON_TRAINED_ON,
                                    AssistanceRun, DemonstrationSet, IntentRun, PolicyRun, RuleResult)
from utils import goals, step_rows

# The intersection's layout moves with its height iy. Paths are drawn relative to the
# crossing, over the map of this layout (the middle of iy's range, 30..90).
REFERENCE_INTERSECTION_Y = 60.0
DEMONSTRATIONS_DRAWN_QUICK = 40  # per goal with --quick (all of them otherwise)
PATHS_DRAWN = 200  # rollout figures draw the first 200 episodes; their titles count all

# What the path figures show of each map (x range, y range), in metres: the road.
VIEWS = {"lanechange": ((BUILDING_WIDTH - 1.0, MAP_WIDTH - BUILDING_WIDTH + 1.0), (0.0, MAP_HEIGHT)),
         "circularroad": tuple((c - OUTER_RADIUS - 3.0, c + OUTER_RADIUS + 3.0) for c in RING_CENTER)}
PANEL_INCHES = {"intersection": (3.0, 4.5), "lanechange": (2.4, 4.5), "circularroad": (3.6, 3.9)}
SUCCESS_COLOR, FAILURE_COLOR = "#1a9850", "#d73027"
GOAL_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c")


# ---- a demonstration's path ----------------------------------------------------------------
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
        _, dy, _, _, _ = step_rows(scenario, episode)
        y = np.concatenate([[0.0], np.cumsum(dy)[:-1]])
        return np.stack([episode[:, carlo.LanechangeScenario.column("x")], y], axis=1)
    r, angle = carlo.CircularroadScenario.entries(episode, "r", "angle")
    radius = r + CAR_SIZE.y / 2
    return RING_CENTER + radius[:, None] * np.stack([np.cos(angle), np.sin(angle)], axis=1)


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
