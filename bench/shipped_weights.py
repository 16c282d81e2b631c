"""Do the train scripts still make the shipped policies, bit for bit?

    python -m bench.shipped_weights [--only intersection_left_IL ...] [--keep DIR]
        [--against DIR --label TEXT] [--out reports/shipped_weights.csv]

For each shipped policy (policies/, policies/expert/, policies/human/) it runs the command
that made it, as a subprocess from the repository root, into a temporary --policy-dir, and
compares every weight array of the new file with the shipped one (np.array_equal), the
Adam state's too. The command is the default one with the policy's --data-dir (policies/: the
default, data and data/people for the intersection's Gaussian policies; data/expert,
data/human, with --no-drive-check) and its seed (the log's `seed`); DAgger's policy is
train_dagger.py's default command. (A log without an `lr_half_life` column was written
before the log recorded it: the default rate schedule applied all the same.) Prints one line per policy (with the first epoch whose
logged loss leaves the reference's, if any), writes them as a CSV row each (--out; the
reference as --label names it) and exits 1 if any differs.

Training repeats bit for bit on one CPU, but not across CPUs (README, Reproduce): where
the shipped files came from another machine, train the reference here first with the code
to compare against (`--keep DIR` on that checkout), then `--against DIR` with the new code.
"""
import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
import pandas as pd

from carlo.files import write_atomically
from hri import policy_files

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")  # before policy_files loads Keras
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# (policy folder, data folder) of the shipped sets; None: the train scripts' default (data,
# and data/people for the intersection's Gaussian policies)
FOLDERS = (("policies", None), ("policies/expert", "data/expert"), ("policies/human", "data/human"))
# flags a set's command adds: the robot's models of the simulated human train without the
# driving check (reproduce.sh)
FLAGS = {"policies/human": ["--no-drive-check"]}


def shipped():
    """[(name, policy folder, data folder, kind, scenario, goal)] of every shipped policy."""
    found = []
    for folder, data in FOLDERS:
        for file in sorted(os.listdir(os.path.join(REPO, folder))):
            if not file.endswith(".keras"):
                continue
            name = file[:-len(".keras")]
            scenario, goal, kind = name.split("_")
            found.append((os.path.join(folder, name), folder, data, kind, scenario, goal))
    return found


def command(folder, data, kind, scenario, goal, policy_dir):
    log = pd.read_csv(os.path.join(REPO, folder, f"{scenario}_{goal}_{kind}.csv"))
    line = [sys.executable, policy_files.TRAIN_SCRIPTS[kind], "--scenario", scenario]
    line += [] if kind == "CoIL" else ["--goal", goal]
    line += ["--seed", str(int(log["seed"].iloc[-1])), "--policy-dir", policy_dir]
    line += [] if data is None else ["--data-dir", data]
    return line + FLAGS.get(folder, [])


def arrays(path):
    model = policy_files.load_policy(path, with_optimizer=True)
    optimizer = getattr(model, "optimizer", None)
    return ([np.asarray(w) for w in model.get_weights()],
            [np.asarray(v) for v in (optimizer.variables if optimizer is not None else [])])


def same(a, b):
    return len(a) == len(b) and all(x.shape == y.shape and np.array_equal(x, y) for x, y in zip(a, b))


def departs(log, reference_log) -> str:
    """", its loss leaves the reference's in epoch N" (rounds: DAgger's success), or ""."""
    new, old = pd.read_csv(log), pd.read_csv(reference_log)
    column = "loss" if "loss" in new.columns else "success"
    a, b = new[column].to_numpy(), old[column].to_numpy()
    if len(a) == len(b) and np.array_equal(a, b):
        return ""
    n = min(len(a), len(b))
    first = int(np.argmax(a[:n] != b[:n])) if np.any(a[:n] != b[:n]) else n
    return f", its {column} leaves the reference's at row {first + 1}"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="+", default=None,
                        help="names (e.g. intersection_left_IL, expert/intersection_all_CoIL) to check")
    parser.add_argument("--keep", default=None, help="train into this folder instead of a temporary one")
    parser.add_argument("--against", default="policies",
                        help="the policies to compare with, laid out as policies/ (default: the shipped)")
    parser.add_argument("--label", default="the shipped policies",
                        help="what --against holds, for the CSV (e.g. 'commit abc123 retrained here')")
    parser.add_argument("--out", default=os.path.join(REPO, "reports", "shipped_weights.csv"),
                        help="the CSV to write, a row a policy")
    args = parser.parse_args()
    rows = []
    work = args.keep or tempfile.mkdtemp(prefix="shipped_weights_")
    differ = 0
    for label, folder, data, kind, scenario, goal in shipped():
        short = os.path.relpath(label, "policies")
        if args.only and short not in args.only:
            continue
        policy_dir = os.path.join(work, os.path.relpath(folder, "policies"))
        line = command(folder, data, kind, scenario, goal, policy_dir)
        start = time.perf_counter()
        result = subprocess.run(line, cwd=REPO, capture_output=True, text=True)
        seconds = time.perf_counter() - start
        row = {"policy": short, "command": " ".join(["python"] + line[1:]).replace(work, "OUT"),
               "reference": args.label, "seconds": round(seconds, 1)}
        if result.returncode != 0:
            print(f"{short:<36} FAILED ({result.returncode}): {result.stderr.strip()[-500:]}", flush=True)
            rows.append({**row, "weights": "failed", "adam_state": "", "log_leaves_at_row": ""})
            differ += 1
            continue
        new = os.path.join(policy_dir, f"{scenario}_{goal}_{kind}.keras")
        reference = os.path.join(REPO, args.against, os.path.relpath(label, "policies"))
        (weights, adam), (old_weights, old_adam) = arrays(new), arrays(reference + ".keras")
        verdict = ("identical" if same(weights, old_weights) else "WEIGHTS DIFFER") + \
                  (", Adam state identical" if same(adam, old_adam) else ", ADAM STATE DIFFERS")
        differ += not same(weights, old_weights)
        leaves = departs(policy_files.log_path(new), reference + ".csv")
        verdict += leaves
        print(f"{short:<36} {verdict} ({len(weights)} arrays; {seconds:.0f} s): "
              f"{' '.join(line[1:])}", flush=True)
        rows.append({**row, "weights": "identical" if same(weights, old_weights) else "differ",
                     "adam_state": "identical" if same(adam, old_adam) else "differs",
                     "log_leaves_at_row": leaves.rpartition(" ")[2] if leaves else ""})
    if rows:
        write_atomically(args.out, lambda path: pd.DataFrame(rows).to_csv(path, index=False), ".csv")
    sys.exit(1 if differ else 0)


if __name__ == "__main__":
    main()
