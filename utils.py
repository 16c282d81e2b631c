"""Shared machinery of the assignment's scripts: scenario tables and data loading.

The tables are the ones the course kept here; they are derived from `carlo`, so there is
one source of truth for each.
"""
from __future__ import annotations

import os

import numpy as np

from carlo.scenarios import SCENARIOS

scenario_names = list(SCENARIOS)
obs_sizes = {name: cls.observation_size for name, cls in SCENARIOS.items()}
goals = {name: list(cls.goals) for name, cls in SCENARIOS.items()}
steering_lims = {name: cls.keyboard_steering_limit for name, cls in SCENARIOS.items()}


def data_path(scenario: str, goal: str, data_dir: str = "data") -> str:
    return os.path.join(data_dir, f"{scenario}_{goal}.npy")


def _check_scenario_goal(scenario: str, goal: str, allow_all: bool = True):
    if scenario not in goals:
        raise ValueError(f"unknown scenario {scenario!r}: choose one of {', '.join(scenario_names)}")
    valid = goals[scenario] + (["all"] if allow_all else [])
    if goal not in valid:
        raise ValueError(f"unknown goal {goal!r} for scenario {scenario!r}: choose one of {', '.join(valid)}")


def _load_file(scenario: str, goal: str, data_dir: str) -> np.ndarray:
    path = data_path(scenario, goal, data_dir)
    if not os.path.exists(path):
        raise FileNotFoundError(
            f"no demonstrations at {path}: make them with "
            f"`python collect_data.py --scenario {scenario} --goal {goal} --out {data_dir}`")
    data = np.load(path)
    expected = obs_sizes[scenario] + 2
    if data.ndim != 2 or data.shape[1] != expected:
        raise ValueError(f"{path} has shape {data.shape}: expected rows of {expected} columns "
                         f"({obs_sizes[scenario]} observation entries, then steering and throttle)")
    if not np.all(np.isfinite(data)):
        raise ValueError(f"{path} holds values that are not finite (NaN or infinity): regenerate it")
    return data


def load_data(scenario: str, goal: str, data_dir: str = "data") -> dict:
    """The demonstrations as float32 `x_train` (observations) and `y_train` (actions).

    Goal 'all' stacks every goal's file and adds `u_train`, the goal index of each row.
    """
    _check_scenario_goal(scenario, goal)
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
