"""The demonstrations a train script learns from: `load` reads its goals' files, cut to
their first drives where asked, as `demonstrations.Demonstrations`, whose steps the script
then runs on a person's drives (the intersection's).
"""
from __future__ import annotations

import numpy as np

import utils
from hri.demonstrations import Demonstrations
from hri.errors import UserError


def load(args) -> Demonstrations:
    """The demonstrations for the script's arguments: the file of `args.goal` (of every goal
    of the scenario for "all"), each file's first `args.drives` drives where given, split
    into drives where the scenario's files can be (the intersection's). A missing or bad
    file is a UserError. `args.without` (where given) names the recipe's parts the steps
    leave out."""
    names = utils.goals[args.scenario] if args.goal == "all" else [args.goal]
    drives, files = {}, {}
    for name in names:
        files[name] = utils.data_path(args.scenario, name, args.data_dir)
        try:
            part = utils.load_data(args.scenario, name, args.data_dir)
            if getattr(args, "drives", None):
                part = first_drives(args.scenario, part, args.drives, files[name])
        except (FileNotFoundError, ValueError) as err:
            raise UserError(str(err)) from err
        rows = np.concatenate([part["x_train"], part["y_train"]], axis=1).astype(np.float64)
        drives[name] = (utils.split_drives(args.scenario, rows)
                        if args.scenario in utils.SPLIT_SCENARIOS else [rows])
    return Demonstrations(args.scenario, drives, files, getattr(args, "without", ()))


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
