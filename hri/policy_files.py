"""The policy files' contract: their names, where they lie, the command that trains each,
and loading one.

Policy files are `<policy_dir>/<scenario>_<goal>_<kind>.keras` (CoIL: goal "all"), with the
training log `<same name>.csv` beside them. A policy file holds the network *and* the
state of its Adam optimizer, so `--restore` continues a run exactly. The networks are
built from Keras layers and `keras.ops` alone, so a policy file loads in any process with
plain `keras.models.load_model`; there are no custom layers to register.
"""
from __future__ import annotations

import json
import os
import re
import zipfile

import utils

POLICY_KINDS = ("IL", "ILDIST", "CoIL")
TRAIN_SCRIPTS = {"IL": "train_il.py", "ILDIST": "train_ildist.py", "CoIL": "train_coil.py",
                 "DAgger": "train_dagger.py"}
_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))  # the repository's root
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
    shipped = os.path.join(_ROOT, "policies")
    inside = os.path.commonpath([os.path.realpath(path), os.path.realpath(shipped)])
    return inside == os.path.realpath(shipped) and os.path.exists(os.path.join(_ROOT, ".git"))


def load_policy(path: str, with_optimizer: bool = False):
    """The Keras model saved at `path`, its optimizer state left out unless `with_optimizer`.

    A missing file is a FileNotFoundError that names the command which trains it; a file
    that cannot be read is a TrainingError that says what it is (not a Keras file, a zip
    cut short, saved by a newer Keras) and what remakes it.
    """
    if not os.path.exists(path):
        raise FileNotFoundError(f"no trained policy at {path}: {_train_hint(path)}")
    # Keras calls a file that is no zip archive "File not found": tell what it is first.
    problem = _not_a_keras_file(path)
    if problem:
        raise TrainingError(f"cannot read the policy file {path}: {problem}; {_remake_hint(path)}")
    import keras

    try:
        return keras.models.load_model(path, compile=with_optimizer)
    except Exception as err:
        # Keras's message can run over many lines, the cause last
        lines = [line for line in str(err).splitlines() if line.strip()] or [""]
        failure = f"{type(err).__name__}: {lines[-1].removeprefix('Exception encountered: ')}"
        newer = _newer_keras(path, keras.__version__)
        if newer:
            raise TrainingError(f"cannot read the policy file {path}: it was saved by Keras "
                                f"{newer}, newer than this Keras {keras.__version__}, which fails "
                                f"on it ({failure}); upgrade Keras (`pip install -U keras`) or "
                                f"{_remake_hint(path)}") from err
        raise TrainingError(f"cannot read the policy file {path} ({failure}); "
                            f"{_remake_hint(path)}") from err


KERAS_MEMBERS = ("metadata.json", "config.json", "model.weights.h5")  # what a .keras zip holds


def file_problem(path: str, installed_keras: str) -> str | None:
    """Why the file at `path` may not load, as far as the file itself tells: not a Keras
    file, a zip cut short, or saved by a Keras newer than `installed_keras`; None where it
    looks whole (for a caller whose load failed, to say more than Keras does)."""
    problem = _not_a_keras_file(path)
    if problem is None and (newer := _newer_keras(path, installed_keras)):
        problem = f"it was saved by Keras {newer}, newer than the grader's Keras {installed_keras}"
    return problem


def _not_a_keras_file(path: str) -> str | None:
    """What keeps the file at `path` from being a Keras file, as far as its zip archive
    tells (None if the archive is whole and holds KERAS_MEMBERS)."""
    size = os.path.getsize(path)
    if size == 0:
        return "it is empty (0 bytes)"
    with open(path, "rb") as file:
        head = file.read(16)
    if not zipfile.is_zipfile(path):
        if head.startswith(b"PK\x03\x04"):  # a zip's first entry, without the index at its end
            return f"it is truncated, a zip archive cut short ({size} bytes, its index missing)"
        return f"it is not a Keras file (a .keras file is a zip archive; this one begins {head!r})"
    try:
        with zipfile.ZipFile(path) as archive:
            names = set(archive.namelist())
    except (zipfile.BadZipFile, OSError) as err:
        return f"it is a damaged zip archive ({err})"
    missing = [name for name in KERAS_MEMBERS if name not in names]
    if missing:
        return f"it is a zip archive but not a Keras file (no {', '.join(missing)} in it)"
    return None


def _newer_keras(path: str, installed: str) -> str | None:
    """The Keras version the file at `path` says saved it, where newer than `installed`."""
    try:
        with zipfile.ZipFile(path) as archive:
            saved = str(json.loads(archive.read("metadata.json"))["keras_version"])
    except (OSError, KeyError, TypeError, ValueError, zipfile.BadZipFile):
        return None
    return saved if _version(saved) > _version(installed) else None


def _version(text: str) -> tuple:
    """'3.16.0' -> (3, 16, 0); a part's leading digits only ('0rc1' -> 0)."""
    return tuple(int(match.group()) if (match := re.match(r"\d+", part)) else 0
                 for part in text.split("."))


def _remake_hint(path: str) -> str:
    """The command that trains the policy file at `path` again, and for a shipped one the
    command that brings it back."""
    hint = _train_hint(path)
    if _in_shipped_folder(path):
        shipped = os.path.relpath(os.path.realpath(path), os.path.realpath(_ROOT))
        hint += f", or bring back the shipped one with `git checkout {shipped}` (in {_ROOT})"
    return hint


def _train_hint(path: str) -> str:
    """'train it with `python train_x.py ...`', recovered from a policy file's name."""
    name = os.path.splitext(os.path.basename(path))[0]
    parts = name.split("_")
    if len(parts) == 3 and parts[2] in TRAIN_SCRIPTS and parts[0] in utils.goals:
        return f"train it with `{train_command(parts[0], parts[1], parts[2], os.path.dirname(path) or '.')}`"
    return "train it with train_il.py, train_ildist.py or train_coil.py"
