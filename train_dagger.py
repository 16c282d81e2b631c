"""DAgger for the behaviour-cloning policy (beyond the handout): the expert labels the states
the policy visits.

    python train_dagger.py --scenario intersection --goal straight
    python train_dagger.py --scenario intersection --goal left --drives 10 --rounds 12 --labels 500

Round 0 is behaviour cloning on the first --drives drives of the keyboard human
(data/intersection_<goal>.npy): train_il.py's own training, run on them. Each round then
rolls the current policy out over seeded episodes in lockstep (one model call per step for
the whole batch), lets the scripted expert (carlo.drivers' path tracker, --driver expert)
label at least --labels of the states it visited, adds them to the data and trains
train_il.py's network again from scratch on all of it (its default recipe and epochs,
without the driving check, so that every round trains as long; the aggregated
data go through the same recipe's steps as a person's drives). With
--beta p, round i drives each step with the expert's action with probability p^i and the
policy's otherwise (DAgger's mixture); the labels are the expert's either way.

Every round's policy is scored over --episodes seeded episodes (seeds 0 ..), and after
every round policies/<scenario>_<goal>_DAgger.keras is the latest policy, the log beside
it (.csv) has one line per round, and policies/DAgger_data/<scenario>_<goal>.npy the
aggregated data (`python train_il.py --data-dir policies/DAgger_data ...` retrains the
latest round), each written atomically. Ctrl-C or SIGTERM stops after the current round's
current epoch and keeps the rounds done (exit 130 or 143). Score the policy with
`python test_il.py --scenario intersection --goal straight --kind DAgger`.
"""
import argparse
import math
import os
import shutil
import sys
import tempfile

import numpy as np

from hri import dagger
from hri import evaluation
from hri.errors import UserError, reported
from hri.fitting import StopOnCtrlC
from hri.policy_files import TRAIN_SCRIPTS, load_policy, log_path, policy_path, written_line
from hri.train_args import check_policy_dir
from hri.training_data import first_drives
import utils
from carlo.files import save_array, write_atomically

SCRIPT_DIR = os.path.dirname(os.path.abspath(__file__))
TRAIN_IL = os.path.join(SCRIPT_DIR, TRAIN_SCRIPTS["IL"])
KIND = "DAgger"


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", required=True, choices=utils.scenario_names,
                        help="the driving scenario (DAgger here: the intersection)")
    parser.add_argument("--goal", required=True, help="the goal: left, straight or right")
    parser.add_argument("--drives", type=int, default=25,
                        help="human drives to start from, the first of the file (default 25)")
    parser.add_argument("--rounds", type=int, default=8,
                        help="DAgger rounds after the first behaviour cloning (default 8)")
    parser.add_argument("--labels", type=int, default=1000,
                        help="states the expert labels per round, at least (whole drives; "
                             "default 1000, about 8 drives)")
    parser.add_argument("--beta", type=float, default=0.5,
                        help="round i drives with the expert's action with probability "
                             "beta^i (default 0.5; 0: the policy alone)")
    parser.add_argument("--driver", choices=dagger.LABELLERS, default="expert",
                        help="who labels the states: the scripted expert (the path tracker)")
    parser.add_argument("--episodes", type=int, default=300,
                        help="seeded evaluation episodes per round (default 300)")
    parser.add_argument("--epochs", type=int, default=None,
                        help="train_il.py's --epochs in every round (default: its own, "
                             "without its driving check)")
    parser.add_argument("--seed", type=int, default=0,
                        help="seed of the training runs and the labelled rollouts (default 0)")
    parser.add_argument("--data-dir", default="data", help="folder of the human drives (default data)")
    parser.add_argument("--policy-dir", default="policies",
                        help="folder the policy, its log and DAgger_data/ go to (default policies)")
    args = parser.parse_args(argv)
    if args.scenario != "intersection":
        parser.error(f"argument --scenario: DAgger starts from a number of drives, and only the "
                     f"intersection's files can be split into drives, not {args.scenario}'s")
    utils.check_goal_argument(parser, args.scenario, args.goal, allow_all=False)
    for name in ("drives", "labels", "episodes"):
        if getattr(args, name) < 1:
            parser.error(f"argument --{name}: must be at least 1, got {getattr(args, name)}")
    if args.rounds < 0:
        parser.error(f"argument --rounds: must be 0 or more, got {args.rounds}")
    if not 0.0 <= args.beta <= 1.0:
        parser.error(f"argument --beta: must lie in [0, 1], got {args.beta}")
    if args.epochs is not None and args.epochs < 1:
        parser.error(f"argument --epochs: must be at least 1, got {args.epochs}")
    check_policy_dir(args.policy_dir, os.path.join(args.policy_dir, "DAgger_data"))
    return args


def human_drives(args) -> np.ndarray:
    """The first --drives drives of the goal's file, as its rows; a UserError if missing."""
    try:
        part = utils.load_data(args.scenario, args.goal, args.data_dir)
        part = first_drives(args.scenario, part, args.drives,
                            utils.data_path(args.scenario, args.goal, args.data_dir))
    except (FileNotFoundError, ValueError) as err:
        raise UserError(str(err)) from err
    return np.concatenate([part["x_train"], part["y_train"]], axis=1).astype(np.float64)


def train_round(args, rows: np.ndarray, work: str, round_index: int) -> tuple[str, float]:
    """train_il.py's training on `rows` in `work`; (the policy file, training seconds)."""
    data_dir = os.path.join(work, f"data_{round_index}")
    policy_dir = os.path.join(work, f"policies_{round_index}")
    save_array(utils.data_path(args.scenario, args.goal, data_dir), rows)
    argv = ["--scenario", args.scenario, "--goal", args.goal, "--seed", args.seed,
            "--data-dir", data_dir, "--policy-dir", policy_dir]
    # every round trains train_il.py's default schedule, or --epochs, without the driving
    # check: the rounds compare data at a fixed training length
    argv += ["--no-drive-check"] if args.epochs is None else ["--epochs", args.epochs]
    dagger.run_train_script(TRAIN_IL, argv)
    policy = policy_path(policy_dir, args.scenario, args.goal, "IL")
    import pandas as pd

    return policy, float(pd.read_csv(log_path(policy))["seconds"].iloc[-1])


def save_round(args, policy: str, log_rows: list, rows: np.ndarray):
    """The round's policy, the log and the aggregated data into --policy-dir, atomically."""
    import pandas as pd

    target = policy_path(args.policy_dir, args.scenario, args.goal, KIND)
    write_atomically(target, lambda path: shutil.copyfile(policy, path), ".keras")
    write_atomically(log_path(target),
                     lambda path: pd.DataFrame(log_rows).to_csv(path, index=False), ".csv")
    data = utils.data_path(args.scenario, args.goal, os.path.join(args.policy_dir, "DAgger_data"))
    save_array(data, rows)
    return target


def main(argv=None) -> int:
    args = parse_args(argv)
    existed = os.path.exists(policy_path(args.policy_dir, args.scenario, args.goal, KIND))
    rows = human_drives(args)
    betas = [0.0] + dagger.beta_schedule(args.beta, args.rounds)
    log_rows, labelled_drives, labelled_states, target = [], 0, 0, None
    interrupted = None
    with tempfile.TemporaryDirectory() as work, StopOnCtrlC() as stop:
        act = None
        for round_index, beta in enumerate(betas):
            if stop.requested:
                interrupted = stop.signum
                break
            rollout_success = math.nan
            if round_index > 0:
                labelled = dagger.label_rollouts(args.scenario, args.goal, act, args.labels,
                                                 (args.seed, round_index), beta, args.driver)
                rows = np.concatenate([rows, labelled["rows"]])
                labelled_drives += labelled["drives"]
                labelled_states += len(labelled["rows"])
                rollout_success = labelled["success"]
            if stop.requested:
                interrupted = stop.signum
                break
            try:
                policy, seconds = train_round(args, rows, work, round_index)
            except dagger.ScriptExit as err:
                if err.code in (130, 143):  # Ctrl-C or SIGTERM during the round's training
                    interrupted = err.code - 128
                    break
                sys.stderr.write(err.output)
                return err.code
            model = load_policy(policy)
            act = evaluation.il_act(model, args.scenario)
            result = evaluation.rollout(args.scenario, args.goal, act, args.episodes, 0)
            low, high = evaluation.wilson_interval(result.successes, result.episodes)
            log_rows.append({"round": round_index, "beta": beta, "human_drives": args.drives,
                             "labelled_drives": labelled_drives, "labelled_states": labelled_states,
                             "rows": len(rows), "rollout_success": rollout_success,
                             "success": result.success_rate, "low": low, "high": high,
                             "episodes": args.episodes, "train_seconds": seconds, "seed": args.seed})
            target = save_round(args, policy, log_rows, rows)
            print(f"round {round_index}/{args.rounds}: beta {beta:.3g}, {args.drives} human drives "
                  f"+ {labelled_states} labelled states in {labelled_drives} drives ({len(rows)} "
                  f"rows), trained in {seconds:.1f} s: Success Rate = {result.success_rate:.4f} "
                  f"[{low:.3f}, {high:.3f}] over {args.episodes} episodes", flush=True)
    if interrupted is not None:
        if target is None:
            print("interrupted before the first round ended: nothing saved", file=sys.stderr)
        else:
            print(f"interrupted: kept rounds 0..{log_rows[-1]['round']} in {target}",
                  file=sys.stderr)
        return 128 + interrupted
    print(f"saved {target} (round {log_rows[-1]['round']}) and its log "
          f"{log_path(target)}")
    print(written_line(target, existed))
    return 0


if __name__ == "__main__":
    with reported():
        sys.exit(main())
