"""The grader checks itself before it grades: its sandbox, on the grader's own known-good
work, must give the known answers.

`preflight(tree)` starts the two workers a grade uses (with TensorFlow, and NumPy alone)
on the staged tree and asks each for work that runs none of the submission: the grader's
network saved and loaded back as a policy file is (Keras' safe mode) and run, a shipped
policy of the solution loaded and run, one step of Keras' own training, a NumPy
factorization, and every module of the standard library found and read as the sandbox
user (an interpreter that user cannot read fails here, before any grade). Each answer is compared with the same computed here. Where any differs or
fails, the grade is refused (`PreflightFailed`, a line with the cause and the fix): a
sandbox that cannot load a policy file would charge every student for the grader's fault.
"""
from __future__ import annotations

import concurrent.futures
import os
import shutil
import sys

import numpy as np

from coursekit.checks import support
from coursekit.engine import bwrap_problem
from coursekit.sandbox import Sandbox, SandboxError

PREFLIGHT_FOLDER = ".preflight"  # in the staged tree: no submission's file can be there
SHIPPED_POLICY = os.path.join("policies", "intersection_left_IL.keras")
HIDDEN_UNITS = 8


class PreflightFailed(RuntimeError):
    """The grader's own sandbox failed on known-good work: one line, the cause and the fix."""


def _fix(cause: str, isolation: str) -> str:
    if any(name in cause for name in ("LookupError", "ModuleNotFoundError", "PermissionError",
                                      "ImportError")):
        where = sys.prefix
        if isolation == "setuid":
            return (f"the sandbox user cannot read all of the Python installation at {where}: "
                    "install bubblewrap (apt-get install bubblewrap), which shows it to the "
                    "worker whatever its folders' modes, or install Python where every user may read it")
        return f"the worker cannot import part of the Python installation at {where}: reinstall it"
    if "did not start" in cause or "ended" in cause:
        return ("the worker could not start: run `python -m coursekit grade` from the project's "
                "own Python (the one requirements.txt was installed into)")
    return "the grader's libraries give other answers in the sandbox: reinstall requirements.txt"


def preflight(tree: str, *, isolation: str | None = None, base: str | None = None,
              grader_root: str | None = None, start_timeout: float | None = None,
              tensorflow: bool = True) -> str:
    """Run the grader's known-good work in the sandbox on `tree`; returns the isolation used.
    `grader_root`: a solution's tree, whose shipped policy is loaded too; `tensorflow`:
    whether the grade starts the TensorFlow worker too (not for the NumPy parts alone)."""
    obs, targets, _ = support.demonstrations("intersection", 64, seed=0)
    obs = ((obs - obs.mean(axis=0)) / (obs.std(axis=0) + 1e-6)).astype(np.float32)
    rng = np.random.default_rng(0)
    weights = [rng.normal(size=(obs.shape[1], HIDDEN_UNITS)) * 0.5, rng.normal(size=HIDDEN_UNITS) * 0.1,
               rng.normal(size=(HIDDEN_UNITS, 2)) * 0.5, rng.normal(size=2) * 0.1]
    weights = [w.astype(np.float32) for w in weights]
    policy = None
    if grader_root and os.path.isfile(os.path.join(grader_root, SHIPPED_POLICY)):
        policy = os.path.join(PREFLIGHT_FOLDER, os.path.basename(SHIPPED_POLICY))
        os.makedirs(os.path.join(tree, PREFLIGHT_FOLDER), exist_ok=True)
        shutil.copyfile(os.path.join(grader_root, SHIPPED_POLICY), os.path.join(tree, policy))
        os.chmod(os.path.join(tree, PREFLIGHT_FOLDER), 0o755)
        os.chmod(os.path.join(tree, policy), 0o644)
    options = dict(isolation=isolation, base=base)
    if start_timeout is not None:
        options["start_timeout"] = start_timeout

    modules = standard_modules()

    def numpy_work():
        with Sandbox(tree, tensorflow=False, **options) as box:
            info, results = box.call("preflight", [obs.astype(np.float64)], replies=1, modules=modules)
            return box.isolation, (results, info.get("unreadable", []))

    def tensorflow_work():
        with Sandbox(tree, tensorflow=True, **options) as box:
            return box.isolation, box.call("preflight", [obs, targets.astype(np.float32), *weights],
                                           replies=3 if policy else 2, policy=policy)[1]

    # both workers at once: their starts (TensorFlow's import) are most of the preflight's time
    with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
        tasks = [pool.submit(numpy_work)] + ([pool.submit(tensorflow_work)] if tensorflow else [])
        try:
            (used, ((factor,), unreadable)), *rest = [task.result() for task in tasks]
        except SandboxError as err:
            used = isolation or ("bwrap" if bwrap_problem() is None else "setuid")
            raise PreflightFailed(f"the grader's own work failed in its sandbox ({used}): {err}; "
                                  f"{_fix(str(err), used)}") from None
        finally:  # the solution's network leaves the tree before any submission's code runs
            shutil.rmtree(os.path.join(tree, PREFLIGHT_FOLDER), ignore_errors=True)
    if unreadable:
        raise PreflightFailed(f"the sandbox ({used}) cannot import {len(unreadable)} of the standard "
                              f"library's {len(modules)} modules ({', '.join(unreadable[:5])}"
                              f"{', ...' if len(unreadable) > 5 else ''}), which a submission may "
                              f"import; {_fix('PermissionError', used)}")
    _require(np.allclose(factor, np.linalg.cholesky(obs.T.astype(np.float64) @ obs + np.eye(obs.shape[1])),
                         rtol=1e-6, atol=1e-8), "a NumPy factorization", used)
    if not tensorflow:
        return used
    (_, results), = rest
    expected = support.reference_actions([w.astype(np.float64) for w in weights], obs.astype(np.float64))
    _require(np.allclose(results[0], expected, rtol=1e-4, atol=1e-5),
             "the grader's network, saved and loaded back", used)
    if policy:
        _require(results[1].shape == (len(obs), 2) and np.all(np.isfinite(results[1])),
                 f"the shipped {SHIPPED_POLICY}", used)
    before = support.grader_loss(expected, targets)  # coursekit.worker.reference_loss
    _require(np.isclose(results[-1][0], before, rtol=1e-3, atol=1e-5), "one step of Keras' training", used)
    return used


def standard_modules() -> list[str]:
    """The standard library's public top-level modules that this interpreter finds (a
    submission may import any of them): the worker must find and read each too."""
    import importlib.util

    found = []
    for name in sorted(sys.stdlib_module_names):
        if name.startswith("_") or name in sys.builtin_module_names:
            continue
        try:
            if importlib.util.find_spec(name) is not None:
                found.append(name)
        except (ImportError, ValueError):
            pass
    return found


def _require(condition: bool, what: str, isolation: str):
    if not condition:
        raise PreflightFailed(f"the grader's own work gave another answer in its sandbox "
                              f"({isolation}): {what}; {_fix('', isolation)}")
