"""Networks unlike ours, trained by the default train commands: their epochs, seconds and
success against the policy bars.

    python -m bench.foreign_networks                       # every network and policy (about 1 h)
    python -m bench.foreign_networks --networks raw --policies IL:intersection:left
    python -m bench.foreign_networks --extra="--epochs 1000 --lr-half-life 250"   # other flags
    python -m bench.foreign_networks --policies IL:intersection:left ILDIST:intersection:left \
        ILDIST:lanechange:left                               # reports/foreign_networks.csv (25 min)

A student's network need not be ours, and the default training must bring any network the
handout allows to the bars (docs/training.md). Each network here fills the model blank of
train_il.py and train_ildist.py in a copy of the repository (`BEGIN SOLUTION ... il_model`,
`ildist_model`), everything else ours:

- `raw`: 64-64 ReLU on the raw observation, no normalization (x up to 100 m, heading in
  radians), Glorot-uniform;
- `tanh`: the observation normalized by its training mean and spread (a keras
  Normalization layer adapted on x_train, heading as it comes), 64-64 tanh;
- `wide`: our normalized features, 256-256-256 ReLU;

and `ours`, the solution's networks as they are, for comparison.

For each policy of `--policies` (kind:scenario:goal; default the intersection's three goals
for IL and ILDIST, and lanechange's two for ILDIST) the copy runs the default command,
`python train_<kind>.py --scenario S --goal G` (plus `--extra`), timed from start to exit,
then the test script over `--episodes` seeded episodes. One row per network and policy goes
to the CSV (default reports/foreign_networks.csv): network, kind, scenario, goal, epochs
(the log's last), seconds (the command's, TensorFlow's import included), final loss, the
driving checks run and the last one's validation success (hri.fitting.Training),
success, the bar (hri.targets) and whether the success meets it, the command.
`--jobs` trainings run side by side (default 2: one per core of a 2-core machine).
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor

import pandas as pd

from hri import targets
from carlo.files import write_atomically

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CSV = "reports/foreign_networks.csv"
COPIED = ("carlo", "hri", "data", "utils.py", "train_il.py", "train_ildist.py", "test_il.py", "test_ildist.py")
POLICIES = ["IL:intersection:left", "IL:intersection:straight", "IL:intersection:right",
            "ILDIST:intersection:left", "ILDIST:intersection:straight", "ILDIST:intersection:right",
            "ILDIST:lanechange:left", "ILDIST:lanechange:right"]
RATE = re.compile(r"Success Rate = ([0-9.]+)")

# Each network's trunk: from `obs` (a keras.Input) to `h`, the last hidden layer.
TRUNKS = {
    "raw": '''    h = obs  # the raw observation, not normalized
    for width in (64, 64):
        h = keras.layers.Dense(width, activation="relu",
                               kernel_initializer=keras.initializers.GlorotUniform())(h)
''',
    "tanh": '''    normalize = keras.layers.Normalization()
    normalize.adapt(x_train)
    h = normalize(obs)
    for width in (64, 64):
        h = keras.layers.Dense(width, activation="tanh",
                               kernel_initializer=keras.initializers.GlorotUniform())(h)
''',
    "wide": '''    h = features.observation_features(obs, scenario, x_train)
    for width in (256, 256, 256):
        h = keras.layers.Dense(width, activation="relu",
                               kernel_initializer=keras.initializers.GlorotUniform())(h)
''',
}
HEADS = {
    "il_model": '''    action = keras.layers.Dense(2, kernel_initializer=keras.initializers.GlorotUniform())(h)
    return keras.Model(obs, action, name=name)
''',
    "ildist_model": '''    mean = keras.layers.Dense(2, kernel_initializer=keras.initializers.GlorotUniform())(h)
    factor = keras.layers.Dense(3, kernel_initializer=keras.initializers.GlorotUniform())(h)
    l11, l21, l22 = ops.softplus(factor[:, 0:1]), factor[:, 1:2], ops.softplus(factor[:, 2:3])
    floor = min_std * min_std
    covariance = ops.concatenate([l11 * l11 + floor, l11 * l21, l11 * l21,
                                  l21 * l21 + l22 * l22 + floor], axis=1)
    return keras.Model(obs, ops.concatenate([mean, covariance], axis=1), name=name)
''',
}
OURS = "ours"  # the solution's networks, unchanged: the baseline the others are held to
SCRIPTS = {"IL": ("train_il.py", "test_il.py", "il_model"), "ILDIST": ("train_ildist.py", "test_ildist.py", "ildist_model")}


def network_source(network: str, part: str) -> str:
    return ('    obs = keras.Input(shape=(x_train.shape[1],), name="obs")\n'
            + TRUNKS[network] + HEADS[part])


def filled(text: str, part: str, body: str) -> str:
    """`text` with the blank of `part` (its BEGIN SOLUTION ... END SOLUTION lines) holding `body`."""
    pattern = re.compile(rf"(# BEGIN SOLUTION [^\n]* {part}\n)(.*?)(\s*# END SOLUTION)", re.S)
    new, count = pattern.subn(lambda m: m.group(1) + body.rstrip("\n") + m.group(3), text)
    if count != 1:
        raise RuntimeError(f"no single blank {part} to fill")
    return new


def make_tree(folder: str, network: str) -> str:
    """A copy of the repository's training files in folder/network, the network in the blanks."""
    tree = os.path.join(folder, network)
    for name in COPIED:
        source, target = os.path.join(ROOT, name), os.path.join(tree, name)
        if os.path.isdir(source):
            shutil.copytree(source, target, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            os.makedirs(tree, exist_ok=True)
            shutil.copy2(source, target)
    for kind, (script, _, part) in SCRIPTS.items():
        if network == OURS:
            break  # the solution's own networks, the baseline
        path = os.path.join(tree, script)
        with open(path, encoding="utf-8") as file:
            text = file.read()
        with open(path, "w", encoding="utf-8") as file:
            file.write(filled(text, part, network_source(network, part)))
    return tree


def run_policy(tree: str, network: str, policy: str, args) -> dict:
    kind, scenario, goal = policy.split(":")
    train, test, _ = SCRIPTS[kind]
    policy_dir = os.path.join(tree, "trained")
    command = ["--scenario", scenario, "--goal", goal] + args.extra.split()
    start = time.perf_counter()
    trained = subprocess.run([sys.executable, train, *command, "--policy-dir", policy_dir],
                             cwd=tree, capture_output=True, text=True)
    seconds = time.perf_counter() - start
    row = {"network": network, "kind": kind, "scenario": scenario, "goal": goal,
           "seconds": round(seconds, 1), "command": " ".join(["python", train, *command])}
    bar = targets.find(targets.SUCCESS, kind, scenario, goal).bar
    if trained.returncode != 0:
        print(f"{network} {policy}: training failed: {trained.stderr.strip()[-400:]}", flush=True)
        return {**row, "epochs": 0, "final_loss": float("nan"), "success": float("nan"), "bar": bar,
                "meets": False}
    log = pd.read_csv(os.path.join(policy_dir, f"{scenario}_{goal}_{kind}.csv"))
    tested = subprocess.run([sys.executable, test, "--scenario", scenario, "--goal", goal,
                             "--policy-dir", policy_dir, "--episodes", str(args.episodes)],
                            cwd=tree, capture_output=True, text=True)
    found = RATE.search(tested.stdout)
    success = float(found.group(1)) if found else float("nan")
    checked = log["validation"].dropna() if "validation" in log else pd.Series(dtype=float)
    row.update(epochs=int(log["epoch"].iloc[-1]), final_loss=float(log["loss"].iloc[-1]),
               checks=len(checked), validation=float(checked.iloc[-1]) if len(checked) else float("nan"),
               success=success, bar=bar, meets=bool(success >= bar))
    print(f"{network:5s} {policy:30s} {row['epochs']:5d} epochs {seconds:6.1f} s  success {success:.3f} "
          f"(bar {bar})", flush=True)
    return row


KEYS = ["network", "kind", "scenario", "goal"]


def updated(old: pd.DataFrame, new: pd.DataFrame) -> pd.DataFrame:
    """`old`'s rows, each replaced by `new`'s row of the same network and policy where there
    is one, then `new`'s other rows."""
    fresh = {tuple(row[KEYS]): row for _, row in new.iterrows()}
    rows = [fresh.pop(tuple(row[KEYS]), row) for _, row in old.iterrows()]
    return pd.DataFrame(rows + list(fresh.values())).reset_index(drop=True)[list(new.columns)]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--networks", nargs="+", choices=[OURS, *TRUNKS], default=[OURS, *TRUNKS])
    parser.add_argument("--policies", nargs="+", default=POLICIES, metavar="KIND:SCENARIO:GOAL")
    parser.add_argument("--episodes", type=int, default=200, help="test episodes per policy (default 200)")
    parser.add_argument("--extra", default="", help="flags added to every train command")
    parser.add_argument("--jobs", type=int, default=2, help="trainings side by side (default 2)")
    parser.add_argument("--csv", default=CSV, help=f"where the rows go (default {CSV})")
    parser.add_argument("--update", action="store_true",
                        help="replace only the CSV's rows of the networks and policies run, "
                             "keeping the others (after a change that only they can feel)")
    args = parser.parse_args(argv)

    with tempfile.TemporaryDirectory(prefix="foreign_networks_") as folder:
        trees = {network: make_tree(folder, network) for network in args.networks}
        jobs = [(network, policy) for network in args.networks for policy in args.policies]
        with ThreadPoolExecutor(args.jobs) as pool:
            rows = list(pool.map(lambda job: run_policy(trees[job[0]], job[0], job[1], args), jobs))
    frame = pd.DataFrame(rows)
    if args.update and os.path.exists(args.csv):
        frame = updated(pd.read_csv(args.csv), frame)
    write_atomically(args.csv, lambda path: frame.to_csv(path, index=False, float_format="%.6g"),
                     suffix=".csv")
    print(f"{int(frame.meets.sum())} of {len(frame)} policies meet their bars; wrote {args.csv}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
