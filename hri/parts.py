"""The assignment's parts, read from the files a student fills in.

The scripts hand their parts to the library by argument. A bench, which is not one of
those scripts, asks for them here: `assignment_part("goal_posterior")` runs
intent_inference.py as a module (not as `__main__`) and returns its function. Which file
holds which part is the handout's; `root` points at another tree (a student's).
"""
from __future__ import annotations

import os
import runpy

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# Each part and the file of the handout that holds it; a part the handout asks for in two
# files (the goal posterior) is read from the first.
PART_FILES = {
    "build_model": ("train_il.py", "train_ildist.py", "train_coil.py"),
    "loss_fn": ("train_il.py", "train_ildist.py", "train_coil.py"),
    "train_step": ("train_il.py", "train_ildist.py", "train_coil.py"),
    "goal_posterior": ("intent_inference.py", "shared_autonomy.py"),
    "robot_action": ("shared_autonomy.py",),
}
_LOADED: dict = {}


def assignment_part(name: str, script: str | None = None, root: str = ROOT):
    """The function `name` of the assignment file `script` (default: the first file that
    PART_FILES gives for it) under `root`. Each file is run once per process."""
    if name not in PART_FILES:
        raise ValueError(f"unknown part {name!r}: choose one of {', '.join(PART_FILES)}")
    script = script or PART_FILES[name][0]
    if script not in PART_FILES[name]:
        raise ValueError(f"{script} holds no {name}: {name} is in {', '.join(PART_FILES[name])}")
    path = os.path.join(root, script)
    if path not in _LOADED:
        _LOADED[path] = runpy.run_path(path, run_name=os.path.splitext(script)[0] + "_part")
    return _LOADED[path][name]
