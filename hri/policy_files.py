"""The policy files' contract: their names, where they lie, the command that trains each,
and loading one.

Policy files are `<policy_dir>/<scenario>_<goal>_<kind>.keras` (CoIL: goal "all"), with the
training log `<same name>.csv` beside them. A policy file holds the network *and* the
state of its Adam optimizer, so `--restore` continues a run exactly. The networks are
built from Keras layers and `keras.ops` alone, so a policy file loads in any process with
plain `keras.models.load_model`; there are no custom layers to register.
"""
from __future__ import annotations

import os

import utils

POLICY_KINDS = ("IL", "ILDIST", "CoIL")
TRAIN_SCRIPTS = {"IL": "train_il.py", "ILDIST": "train_ildist.py", "CoIL": "train_coil.py",
                 "DAgger": "train_dagger.py"}
# Policies that another script trains with the network of one of the three kinds: kind ->
# the network's kind (their files are <scenario>_<goal>_<kind>.keras all the same).
DERIVED_KINDS = {"DAgger": "IL"}


class TrainingError(ValueError):
    """A policy file that cannot be used (unreadable, foreign); a ValueError, so callers that
    report bad input without a traceback catch it too."""


def policy_name(scenario: str, goal: str, kind: str) -> str:
    if kind not in TRAIN_SCRIPTS:
        raise ValueError(f"unknown policy kind {kind!r}: choose one of {', '.join(TRAIN_SCRIPTS)}")
    return f"{scenario}_{'all' if kind == 'CoIL' else goal}_{kind}"


def policy_path(policy_dir: str, scenario: str, goal: str, kind: str) -> str:
    """`<policy_dir>/<scenario>_<goal>_<kind>.keras`; CoIL policies are `<scenario>_all_CoIL`."""
    return os.path.join(policy_dir, policy_name(scenario, goal, kind) + ".keras")


def log_path(policy_file: str) -> str:
    """The training log beside a policy file: the same name with `.csv`."""
    return os.path.splitext(policy_file)[0] + ".csv"


def train_command(scenario: str, goal: str, kind: str, policy_dir: str = "policies") -> str:
    """The command line that trains the policy file of (scenario, goal, kind)."""
    command = f"python {TRAIN_SCRIPTS[kind]} --scenario {scenario}"
    if kind != "CoIL":
        command += f" --goal {goal}"
    if policy_dir != "policies":
        command += f" --policy-dir {policy_dir}"
    return command


def written_line(policy_file: str, existed: bool, restored: bool = False) -> str:
    """A train script's last line: the policy file it wrote, and what that file held before
    (`existed`: a file was there; `restored`: the run continued it with --restore)."""
    if not existed:
        return f"wrote a new policy file: {policy_file}"
    if restored:
        return f"replaced {policy_file} with the policy continued from it (--restore)"
    line = f"replaced {policy_file}, the policy that was there"
    if _in_shipped_folder(policy_file):
        line += " (`git checkout policies/` brings back the shipped one; --policy-dir DIR keeps it)"
    return line


def _in_shipped_folder(path: str) -> bool:
    """Whether `path` lies in the repository's own policies/ folder, a git checkout's."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    shipped = os.path.join(root, "policies")
    inside = os.path.commonpath([os.path.realpath(path), os.path.realpath(shipped)])
    return inside == os.path.realpath(shipped) and os.path.exists(os.path.join(root, ".git"))


def load_policy(path: str):
    """The Keras model saved at `path` (optimizer state left out).

    A missing file is a FileNotFoundError that names the command which trains it.
    """
    if not os.path.exists(path):
        raise FileNotFoundError(f"no trained policy at {path}: {_train_hint(path)}")
    import keras

    try:
        return keras.models.load_model(path, compile=False)
    except Exception as err:  # a truncated or foreign file: say which and what to do
        raise TrainingError(f"cannot read the policy file {path} ({type(err).__name__}: {err}); "
                            f"{_train_hint(path)}") from err


def _train_hint(path: str) -> str:
    """'train it with `python train_x.py ...`', recovered from a policy file's name."""
    name = os.path.splitext(os.path.basename(path))[0]
    parts = name.split("_")
    if len(parts) == 3 and parts[2] in TRAIN_SCRIPTS and parts[0] in utils.goals:
        return f"train it with `{train_command(parts[0], parts[1], parts[2], os.path.dirname(path) or '.')}`"
    return "train it with train_il.py, train_ildist.py or train_coil.py"
