"""The command line of the three train scripts: the course's flags, each script's defaults
(a person's drives in the intersection may have others), and their checks. Every check
happens before TensorFlow loads, so a mistyped flag is said at once.
"""
from __future__ import annotations

import argparse
import math
import os

import utils
from carlo.files import check_writable
from hri.errors import UserError
from hri.policy_files import policy_path, train_command

MAX_EPOCHS = 1000  # the course's training length: the most the driving check trains


def _shown(value) -> str:
    return f"{value:g}" if isinstance(value, (int, float)) else str(value)


def parse_args(kind: str, description: str, epochs: int, lr: float, lr_half_life: float,
               argv=None, intersection: dict | None = None,
               min_std: float | None = None) -> argparse.Namespace:
    """The course's command line for a train script of `kind`, plus --seed, --data-dir and
    --policy-dir. An unknown scenario or goal is an argparse error listing the choices.
    `intersection` may give other defaults of "epochs", "lr_half_life", "min_std" and
    "data_dir" there (people's drives). A Gaussian policy's script gives `min_std`, the default of its
    --min-std (the floor of the predicted standard deviations)."""
    from hri import demonstrations

    intersection = intersection or {}
    defaults = {"epochs": epochs, "lr_half_life": lr_half_life, "data_dir": "data"}
    if min_std is not None:
        defaults["min_std"] = min_std
    there = {name: f"; {_shown(intersection[name])} in the intersection" if name in intersection else ""
             for name in defaults}

    parser = argparse.ArgumentParser(description=description.strip().splitlines()[0])
    parser.add_argument("--scenario", required=True, choices=utils.scenario_names,
                        help="the driving scenario")
    if kind != "CoIL":
        parser.add_argument("--goal", required=True,
                            help="the goal to imitate: " + utils.goal_help())
    parser.add_argument("--epochs", type=int, default=None,
                        help="epochs to train, passes over the data, exactly (default "
                             f"{epochs}{there['epochs']}, then on until the policy drives its "
                             "validation episodes at its bar, at most "
                             f"{MAX_EPOCHS} epochs: the driving check, hri.fitting.Training)")
    parser.add_argument("--no-drive-check", action="store_true",
                        help="without --epochs: train the default epochs and stop, without the "
                             "driving check (a fixed schedule, as the learning-curve benches need)")
    parser.add_argument("--lr", type=float, default=lr, help=f"Adam's learning rate (default {lr})")
    parser.add_argument("--restore", action="store_true",
                        help="continue training the saved policy, with its optimizer state; "
                             "the epoch count and the shuffling continue (keep the same --seed)")
    parser.add_argument("--seed", type=int, default=0,
                        help="seed of the initial weights, the shuffling and the recovery "
                             "examples (default 0)")
    parser.add_argument("--lr-half-life", type=float, default=None,
                        help="epochs over which Adam's learning rate halves, counted from the "
                             f"policy's first epoch (default {lr_half_life:g}{there['lr_half_life']}; a "
                             "large number keeps it constant)")
    if min_std is not None:
        parser.add_argument("--min-std", type=float, default=None,
                            help="the smallest standard deviation the Gaussian may predict, in "
                                 f"both action dimensions (default {min_std:g}{there['min_std']}; "
                                 "--restore keeps the saved policy's)")
    parser.add_argument("--data-dir", default=None,
                        help=f"folder of the demonstrations (default data{there['data_dir']})")
    parser.add_argument("--policy-dir", default="policies",
                        help="folder the policy and its training log go to (default policies)")
    parser.add_argument("--drives", type=int, default=None,
                        help="learn from the first N drives of each goal's file only "
                             "(intersection, whose files can be split into drives; default all)")
    parser.add_argument("--without", nargs="+", default=(), metavar="PART",
                        choices=demonstrations.PARTS,
                        help="for ablations, intersection only: leave parts of the recipe out "
                             f"(the steps of demonstrations.Demonstrations: {', '.join(demonstrations.PARTS)})")
    args = parser.parse_args(argv)
    # The default length is checked by driving (fitting.Training); a given --epochs is exact.
    args.drive_check = args.epochs is None and not args.no_drive_check
    for name, default in defaults.items():
        if getattr(args, name) is None:
            setattr(args, name, intersection.get(name, default) if args.scenario == "intersection"
                    else default)
    if args.without and args.scenario != "intersection":
        parser.error(f"argument --without: the recipe is the intersection's, not {args.scenario}'s")
    if kind == "CoIL":
        args.goal = "all"
    else:
        utils.check_goal_argument(parser, args.scenario, args.goal)
    policy_file = policy_path(args.policy_dir, args.scenario, args.goal, kind)
    if args.restore and not os.path.exists(policy_file):
        parser.error(f"--restore: no saved policy at {policy_file} to continue; train it first "
                     f"without --restore: `{train_command(args.scenario, args.goal, kind, args.policy_dir)}`")
    if args.epochs < 1:
        parser.error(f"argument --epochs: must be at least 1, got {args.epochs}")
    if not (math.isfinite(args.lr) and args.lr > 0):
        parser.error(f"argument --lr: must be a positive number, got {args.lr}")
    if args.drives is not None and args.drives < 1:
        parser.error(f"argument --drives: must be at least 1, got {args.drives}")
    if args.drives is not None and args.scenario != "intersection":
        parser.error(f"argument --drives: only the intersection's files can be split into "
                     f"drives, not {args.scenario}'s")
    if not args.lr_half_life > 0:
        parser.error(f"argument --lr-half-life: must be a positive number, got {args.lr_half_life}")
    if min_std is not None and not (math.isfinite(args.min_std) and args.min_std > 0):
        parser.error(f"argument --min-std: must be a positive number, got {args.min_std}")
    check_policy_dir(args.policy_dir)
    args.kind = kind
    args.policy_file = policy_file
    return args


def check_policy_dir(*folders: str):
    """A UserError (one line, exit 2) if a file cannot be written in one of `folders`, where
    a train script saves its policy, its log and its checkpoints: said before the data load
    and the training, which would otherwise run to the end and lose everything."""
    for folder in folders:
        try:
            check_writable(folder)
        except OSError as err:
            raise UserError(f"cannot write policies to {folder} ({err.strerror or err}): choose "
                            "a writable --policy-dir") from err
