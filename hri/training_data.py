"""The demonstrations a train script learns from: its goals' files, cut to their first
drives where asked, and a person's drives made learnable (`demonstrations.learnable_drives`).
"""
from __future__ import annotations

import numpy as np

import utils
from hri.errors import UserError


def load_demonstrations(args) -> dict:
    """The demonstrations for the script's arguments (`utils.load_data`); a missing or bad
    file is a UserError. In the intersection, whose demonstrations are a person's drives at
    the keyboard, each goal's drives first go through `demonstrations.learnable_drives`
    (what fixes stopping and drifting); it says what it did in one line per file."""
    from hri import demonstrations

    names = utils.goals[args.scenario] if args.goal == "all" else [args.goal]
    parts = []
    for index, name in enumerate(names):
        try:
            part = utils.load_data(args.scenario, name, args.data_dir)
            if getattr(args, "drives", None):
                part = first_drives(args.scenario, part, args.drives,
                                    utils.data_path(args.scenario, name, args.data_dir))
        except (FileNotFoundError, ValueError) as err:
            raise UserError(str(err)) from err
        if args.scenario == "intersection":
            rng = np.random.default_rng([args.seed, index])
            part, note = demonstrations.learnable_drives(part["x_train"], part["y_train"], name,
                                                         rng, getattr(args, "without", ()))
            print(f"{utils.data_path(args.scenario, name, args.data_dir)}: {note}")
        parts.append(part)
    data = {key: np.concatenate([part[key] for part in parts]) for key in ("x_train", "y_train")}
    if args.goal == "all":
        data["u_train"] = np.concatenate([np.full(len(part["y_train"]), g, dtype=np.int32)
                                          for g, part in enumerate(parts)])
    return data


def first_drives(scenario: str, part: dict, drives: int, path: str) -> dict:
    """The first `drives` drives (utils.split_drives) of one file's {"x_train", "y_train"};
    a ValueError naming the file if it holds fewer."""
    rows = np.concatenate([part["x_train"], part["y_train"]], axis=1)
    found = utils.split_drives(scenario, rows)
    if len(found) < drives:
        raise ValueError(f"--drives {drives}: {path} holds only {len(found)} drives")
    kept = np.concatenate(found[:drives])
    n_obs = part["x_train"].shape[1]
    return {"x_train": kept[:, :n_obs], "y_train": kept[:, n_obs:]}
