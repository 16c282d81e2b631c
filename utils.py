"""Shared machinery of the assignment's scripts: scenario tables and data loading.

The tables are the ones the course kept here; they are derived from `carlo`, so there is
one source of truth for each.
"""
from __future__ import annotations

import os
import sys

import numpy as np

from carlo.scenarios import SCENARIOS

scenario_names = list(SCENARIOS)
obs_sizes = {name: cls.observation_size for name, cls in SCENARIOS.items()}
goals = {name: list(cls.goals) for name, cls in SCENARIOS.items()}
steering_lims = {name: cls.keyboard_steering_limit for name, cls in SCENARIOS.items()}
PROGRESS_INTERVAL = 0.25  # s: a progress bar redraws this often while work gets done


def data_path(scenario: str, goal: str, data_dir: str = "data") -> str:
    return os.path.join(data_dir, f"{scenario}_{goal}.npy")


def check_goal(scenario: str, goal: str, allow_all: bool = True):
    """Raise ValueError naming the valid ones if `scenario` or its `goal` is unknown; `all`
    (any goal) is valid where `allow_all`. The one goal-name check of every script."""
    if scenario not in goals:
        raise ValueError(f"unknown scenario {scenario!r}: choose one of {', '.join(scenario_names)}")
    valid = goals[scenario] + (["all"] if allow_all else [])
    if goal not in valid:
        raise ValueError(f"invalid choice: {goal!r} for scenario {scenario!r} (choose from "
                         f"{', '.join(valid)})")


def goal_help(allow_all: bool = True, scenarios=None) -> str:
    """Each scenario's goals, for a --goal help: 'intersection: left, straight, right, all;
    lanechange: left, right, all; ...' (without 'all' unless `allow_all`)."""
    return "; ".join(f"{name}: {', '.join(goals[name] + (['all'] if allow_all else []))}"
                     for name in (scenarios or scenario_names))


def check_goal_argument(parser, scenario: str, goal: str, allow_all: bool = True):
    """`check_goal` for a command line: an unknown --goal is the parser's usage error."""
    try:
        check_goal(scenario, goal, allow_all)
    except ValueError as err:
        parser.error(f"argument --goal: {err}")


def _load_file(scenario: str, goal: str, data_dir: str) -> np.ndarray:
    path = data_path(scenario, goal, data_dir)
    if not os.path.exists(path):
        from carlo.people import people_command  # here: only a missing file needs the people

        command = (people_command(data_dir) if os.path.basename(os.path.normpath(data_dir)) == "people"
                   else f"python collect_data.py --scenario {scenario} --goal {goal} --out {data_dir}")
        raise FileNotFoundError(f"no demonstrations at {path}: make them with `{command}`")
    return read_demonstration_file(scenario, path)


def read_demonstration_file(scenario: str, path: str) -> np.ndarray:
    """The float64 rows of the demonstration file `path`, checked: a readable .npy matrix of
    numbers, a row of the scenario's observation then [steering, throttle], all finite.
    ValueError, naming the file and what is wrong, otherwise. (The one check of the
    demonstration format: training, intent inference and play.py --record read with it.)"""
    try:
        data = np.load(path)
    except (OSError, ValueError, EOFError) as err:
        raise ValueError(f"{path} is not a readable .npy file ({err})") from None
    expected = obs_sizes[scenario] + 2
    if data.ndim != 2 or data.shape[1] != expected or not np.issubdtype(data.dtype, np.number):
        raise ValueError(f"{path} holds a {data.dtype} array of shape {data.shape}: expected rows "
                         f"of {expected} columns of numbers ({obs_sizes[scenario]} observation "
                         "entries, then steering and throttle)")
    data = data.astype(np.float64)
    if not np.all(np.isfinite(data)):
        raise ValueError(f"{path} holds values that are not finite (NaN or infinity): regenerate it")
    return data


# A demonstration file has no episode column: a row starts a drive where the previous row's
# one step cannot have brought the car there. Where the observation holds the car's x and y
# (the intersection), a step moves it at most 30 m/s * 0.1 s = 3 m, so a jump of more than
# DRIVE_JUMP starts a drive. Elsewhere the bicycle model carries the previous row's speed
# and heading, with its action, exactly (to ~1e-15) to the next row's within a drive, and a
# drive starts from a fresh random draw.
DRIVE_JUMP = 3.0
CONTINUITY_TOLERANCE = 1e-6
# The readers of recorded drives (intent inference, the training's --drives, play.py's
# counts) split intersection files only: the bicycle-model test needs the action that moved
# the car in every row, which a relabelled file lacks.
SPLIT_SCENARIOS = ("intersection",)


def step_rows(scenario: str, rows: np.ndarray, x=0.0, y=0.0):
    """The bicycle model applied to each row's speed, heading and action, from (x, y):
    (x, y, heading, vx, vy) after one step, as carlo.entities.bicycle_step returns them.
    The files hold the actions as the driver gave them: a keyboard human's noisy keys may
    pass the limits, and the car clips them (carlo.scenarios.base.clip_actions)."""
    from carlo.agents import CAR_FRICTION
    from carlo.entities import bicycle_step
    from carlo.scenarios.base import (ACTION_HIGH, ACTION_LOW, CAR_REAR_DIST, DT, EGO_MAX_SPEED,
                                      EGO_MIN_SPEED)

    speed_col, heading_col = (SCENARIOS[scenario].column(name) for name in ("speed", "heading"))
    n_obs = obs_sizes[scenario]
    steering = np.clip(rows[:, n_obs], ACTION_LOW[0], ACTION_HIGH[0])
    throttle = np.clip(rows[:, n_obs + 1], ACTION_LOW[1], ACTION_HIGH[1])
    return bicycle_step(x, y, rows[:, heading_col], rows[:, speed_col], steering, throttle,
                        lr=CAR_REAR_DIST, friction=CAR_FRICTION,
                        min_speed=EGO_MIN_SPEED, max_speed=EGO_MAX_SPEED, dt=DT)


def drive_starts(scenario: str, rows: np.ndarray) -> np.ndarray:
    """(N - 1,) bool: whether each row after the first starts a new drive."""
    rows = np.asarray(rows, dtype=np.float64)
    names = SCENARIOS[scenario].observation_names
    if "x" in names and "y" in names:
        xy = rows[:, [names.index("x"), names.index("y")]]
        return np.linalg.norm(np.diff(xy, axis=0), axis=1) > DRIVE_JUMP
    speed, heading = rows[:, names.index("speed")], rows[:, names.index("heading")]
    _, _, next_heading, vx, vy = step_rows(scenario, rows[:-1])
    heading_gap = np.abs(np.angle(np.exp(1j * (next_heading - heading[1:]))))
    return (np.abs(np.hypot(vx, vy) - speed[1:]) >= CONTINUITY_TOLERANCE) | (heading_gap >= CONTINUITY_TOLERANCE)


def split_drives(scenario: str, data: np.ndarray, every_scenario: bool = False) -> list[np.ndarray]:
    """The drives stacked in a demonstration matrix (rows of observation, then action), the
    one rule of the project (drive_starts). Outside SPLIT_SCENARIOS it is a ValueError,
    unless `every_scenario`: the caller's files hold, in each row, the action the car
    applied (clipped), as collect_data.py writes them."""
    if scenario not in SPLIT_SCENARIOS and not every_scenario:
        raise ValueError(f"{scenario} drives cannot be told apart in a stacked demonstration "
                         "file (its observation does not pin the position down): only "
                         "intersection files can be split into drives")
    data = np.asarray(data)
    if len(data) == 0:
        return []
    return np.split(data, np.flatnonzero(drive_starts(scenario, data)) + 1)


def load_data(scenario: str, goal: str, data_dir: str = "data") -> dict:
    """The demonstrations as float32 `x_train` (observations) and `y_train` (actions).

    Goal 'all' stacks every goal's file and adds `u_train`, the goal index of each row.
    """
    check_goal(scenario, goal)
    names = goals[scenario] if goal == "all" else [goal]
    parts = [_load_file(scenario, name, data_dir) for name in names]
    data = np.concatenate(parts, axis=0)
    n_obs = obs_sizes[scenario]
    result = {"x_train": data[:, :n_obs].astype(np.float32),
              "y_train": data[:, n_obs:].astype(np.float32)}
    if goal == "all":
        result["u_train"] = np.concatenate(
            [np.full(len(part), goals[scenario].index(name), dtype=np.int32)
             for name, part in zip(names, parts)])
    return result


# ---- intent inference and shared autonomy (Problem 4) -------------------------------------
ROBOT_STEERING_LIMIT = 0.05  # as in the course: the robot may add at most this much steering
ROBOT_THROTTLE_LIMIT = 0.0  # ... and no throttle: the speed stays the human's (the expert's)


def progress_bar(label: str, total: int, done: int = 0):
    """The project's one progress bar (tqdm's), on stderr: `label done/total`, redrawn
    every PROGRESS_INTERVAL while work ends; the caller adds its figures as a postfix."""
    from tqdm import tqdm

    return tqdm(total=total, initial=done, desc=label, file=sys.stderr, mininterval=PROGRESS_INTERVAL,
                bar_format="{desc} {n_fmt}/{total_fmt} |{bar:24}| {elapsed}<{remaining}{postfix}",
                dynamic_ncols=True)
