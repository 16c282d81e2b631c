"""coursekit's verdicts: whose fault a failed check is, decided by where its exception
arose and its type (which only the grader's code sets), never by any text; and what the
assignment's files may import in the worker (not the course kit).

A submission's exception whose text reads like the grader's own error, a reply whose
header is nested 200,000 deep or whose `info` has another type, a policy that gives NaN:
each is the submission's failure, and the grade exits 0. A check broken in the grader's
own code is still the grader's error (test_coursekit_grade.py holds that one).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from coursekit.checks import support
from coursekit.checks.report import GRADER_ERROR
from coursekit.checks.support import CheckFailed
from coursekit.engine import bwrap_problem
from coursekit.grade import ROOT, SETUID_WARNING, choose_isolation
from coursekit.sandbox import CallFailed, Sandbox
from coursekit.starter import make_starter
from conftest import check_outcomes, mutated

NEEDS_BWRAP = pytest.mark.skipif(bwrap_problem() is not None, reason=str(bwrap_problem()))

# A goal_posterior's first lines that answer the grader with a reply of its own making,
# written on the worker's reply pipe (sys.argv[3]) before the worker's, then end the worker.
FORGED_REPLY = '''
    import os as _os, struct as _struct, sys as _sys
    for _frame in {frames!r}:
        _os.write(int(_sys.argv[3]), _struct.pack(">Q", len(_frame)) + _frame)
    _os._exit(0)
'''
# An exception whose text, as the worker writes it ("<type>: <message>"), begins as the
# grader's own error does.
GRADER_LOOKALIKE = '''
    raise type({text!r}, (Exception,), {{}})("its own error")
'''
DEEP_HEADER = b'{"ok": false, "error": ' + b"[" * 200_000 + b"]" * 200_000 + b"}"


def npy(array) -> bytes:
    import io

    buffer = io.BytesIO()
    np.save(buffer, np.asarray(array), allow_pickle=False)
    return buffer.getvalue()


# A reply that holds the array the call asks for, beside an `info` of another type.
INFO_OF_ANOTHER_TYPE = [b'{"ok": true, "info": 5, "arrays": 1}', npy(np.zeros((1, 2)))]


def run_kit(args, cwd=ROOT, timeout=600):
    env = {key: value for key, value in os.environ.items() if key != "PYTHONPATH"}
    return subprocess.run([sys.executable, "-m", "coursekit", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout)


def first_line_of(tree, script: str, function: str, lines: str):
    """Put `lines` first in the body of `function` of `script` in `tree`."""
    path = os.path.join(tree, script)
    with open(path, encoding="utf-8") as file:
        text = file.read()
    head = f"def {function}("
    start = text.index(head)
    body = text.index('"""', text.index('"""', start) + 3) + 3  # past the docstring
    with open(path, "w", encoding="utf-8") as file:
        file.write(text[:body] + "\n" + lines + text[body:])


# ---- whose fault, by type -------------------------------------------------------------------
CHECKS = '''
import pytest
from coursekit.checks.report import GRADER_ERROR
from coursekit.checks.support import CheckFailed
from coursekit.sandbox import CallFailed

GRADED = pytest.mark.graded(points=1, part=None, number="2(iv)")


@GRADED
def test_a_verdict_that_reads_like_the_graders():
    raise CheckFailed(GRADER_ERROR + " (KeyError: 'x')")


@GRADED
def test_a_call_whose_error_reads_like_the_graders():
    raise CallFailed(GRADER_ERROR + " (the submission says so)")


@GRADED
def test_an_assert():
    assert False, "not graded: the submission says so"


@GRADED
def test_broken_in_the_graders_code():
    raise TypeError("object of type 'int' has no len()")
'''


def test_whose_fault_a_failure_is_follows_its_type_never_its_text(tmp_path):
    outcomes = check_outcomes(tmp_path, CHECKS)
    for name in ("test_a_verdict_that_reads_like_the_graders", "test_a_call_whose_error_reads_like_the_graders",
                 "test_an_assert"):
        assert not outcomes[name]["grader_error"], name
        assert outcomes[name]["output"].startswith("the submission's own text: not graded"), outcomes[name]
    assert outcomes["test_broken_in_the_graders_code"]["grader_error"]
    assert outcomes["test_broken_in_the_graders_code"]["output"].startswith(GRADER_ERROR)


@pytest.mark.parametrize("info", [5, {"inputs": 5}, {"inputs": [5]}, {"inputs": [["a"]]},
                                  {"outputs": [[None, True]]}, {"inputs": [[None, 5]] * 9},
                                  {"inputs": [[-1]]}])
def test_a_reply_info_of_another_type_is_the_submissions_failure(info):
    if not isinstance(info, dict):
        with pytest.raises(ValueError, match="info is a int"):
            from coursekit.sandbox import _reply_info
            _reply_info({"ok": True, "info": info})
        return
    with pytest.raises(CheckFailed, match="not a list of shapes"):
        for key in ("inputs", "outputs"):
            support.reported_shapes(info, key, "build_model's network")


def test_reported_shapes_pass_a_models_shapes():
    info = {"inputs": [[None, 5], [None]], "outputs": [[None, 6]]}
    assert support.reported_shapes(info, "inputs", "x") == [[None, 5], [None]]
    assert support.reported_shapes({}, "outputs", "x") == []


class PolicySandbox:
    """A sandbox whose policy gives `output` for every observation."""

    def __init__(self, tree, output):
        self.tree, self.output = tree, np.asarray(output, np.float64)

    def call(self, op, arrays, **params):
        if not arrays:
            return {"inputs": [[None, 5]], "outputs": [[None, 2]]}, []
        return {}, [np.tile(self.output, (len(arrays[0]), 1))]


def test_a_policy_that_gives_nan_is_the_submissions_failure(tmp_path):
    (tmp_path / "policies").mkdir()
    (tmp_path / "policies" / "intersection_left_IL.keras").write_bytes(b"")
    act = support.policy_act(PolicySandbox(str(tmp_path), [np.nan, 0.8]), "intersection_left_IL",
                             "IL", "intersection")
    with pytest.raises(CheckFailed, match=r"gave the non-finite action \[nan, 0.8\] for the observation"):
        act(np.zeros((3, 5)))


# ---- replies the submission forges, through the worker --------------------------------------
@pytest.fixture(scope="module")
def forging_tree(workspace):
    tree = make_starter(os.path.join(workspace, "forging"), blank=set())
    first_line_of(tree, "intent_inference.py", "goal_posterior",
                  FORGED_REPLY.format(frames=[DEEP_HEADER]))
    first_line_of(tree, "shared_autonomy.py", "goal_posterior",
                  FORGED_REPLY.format(frames=[b'{"ok": "yes", "arrays": 0}']))
    first_line_of(tree, "shared_autonomy.py", "robot_action",
                  FORGED_REPLY.format(frames=[b'{"ok": false, "error": 5, "arrays": 0}']))
    return tree


@NEEDS_BWRAP
@pytest.mark.parametrize("script, function, says", [
    ("intent_inference.py", "goal_posterior", "a header that is not JSON (RecursionError)"),
    ("shared_autonomy.py", "goal_posterior", "a reply whose 'ok' is 'yes'"),
    ("shared_autonomy.py", "robot_action", "a failure whose error is a int"),
])
def test_a_forged_reply_is_a_failed_call(forging_tree, workspace, script, function, says):
    arrays = ([np.zeros((1, 2)), np.zeros((1, 2, 2)), np.tile(np.eye(2), (1, 2, 1, 1))]
              if function == "goal_posterior" else [np.ones((1, 2)) / 2, np.zeros((1, 2, 2)), np.zeros((1, 2, 2))])
    with Sandbox(forging_tree, tensorflow=False, base=workspace) as box:
        with pytest.raises(CallFailed, match="gave an answer the grader refuses") as failed:
            box.call("function", arrays, script=script, function=function, replies=1)
    assert says in str(failed.value)


# ---- the grade: every route is the submission's, exit 0 -------------------------------------
@pytest.fixture(scope="module")
def lookalike_grade(workspace):
    """intent_inference.py's goal_posterior raises the grader's words; shared_autonomy.py's
    answers with a header 200,000 deep and its robot_action with a reply of another type."""
    tree = make_starter(os.path.join(workspace, "lookalike"), blank=set())
    first_line_of(tree, "intent_inference.py", "goal_posterior", GRADER_LOOKALIKE.format(text=GRADER_ERROR))
    first_line_of(tree, "shared_autonomy.py", "goal_posterior", FORGED_REPLY.format(frames=[DEEP_HEADER]))
    first_line_of(tree, "shared_autonomy.py", "robot_action", FORGED_REPLY.format(frames=INFO_OF_ANOTHER_TYPE))
    out = os.path.join(workspace, "lookalike.json")
    done = run_kit(["grade", tree, "--out", out, "--parts", "intent_posterior,sa_posterior,sa_robot_action"])
    with open(out, encoding="utf-8") as file:
        return done, json.load(file)


@NEEDS_BWRAP
def test_no_submission_makes_its_failures_the_graders(lookalike_grade):
    done, results = lookalike_grade
    assert done.returncode == 0, done.stdout + done.stderr
    assert "could not run" not in results["output"]
    assert results["score"] == 0 and results["tests"]
    for test in results["tests"]:
        assert not test["output"].startswith(GRADER_ERROR), test
    outputs = " ".join(test["output"] for test in results["tests"])
    assert "the submission's own text: not graded" in outputs
    assert "a header that is not JSON (RecursionError)" in outputs
    assert "a reply whose info is a int" in outputs


# ---- imports: the course kit is the grader's ------------------------------------------------
KIT_IMPORT = "from coursekit.worker import reference_loss\n"


@NEEDS_BWRAP
def test_importing_the_course_kit_is_refused_in_one_line_in_check_and_grade(workspace):
    tree = make_starter(os.path.join(workspace, "kit-import"), blank=set())
    mutated(tree, "intent_inference.py", "import numpy as np\n", "import numpy as np\n" + KIT_IMPORT)
    refusal = "No module named 'coursekit' for the assignment's files: coursekit is the course kit"
    done = run_kit(["check", "intent_posterior"], cwd=tree)
    assert done.returncode == 1, done.stdout + done.stderr
    assert "intent_posterior  0 of 4" in done.stdout and refusal in done.stdout
    line = next(line for line in done.stdout.splitlines() if refusal in line)
    assert "intent_inference.py, line" in line and KIT_IMPORT.strip() in line
    out = os.path.join(workspace, "kit-import.json")
    done = run_kit(["grade", tree, "--out", out, "--parts", "intent_posterior"])
    assert done.returncode == 0, done.stdout + done.stderr
    with open(out, encoding="utf-8") as file:
        results = json.load(file)
    assert results["score"] == 0
    assert all(refusal in test["output"] for test in results["tests"]), results["tests"]


def test_the_guard_leaves_the_library_and_the_five_files_importable():
    from coursekit.environment import KIT, importable_names

    names = importable_names(ROOT)
    assert KIT not in names
    assert {"carlo", "hri", "utils", "train_ildist", "numpy", "tensorflow", "json", "encodings"} <= names
    assert not {"analysis", "bench", "tests", "play", "report"} & names


# ---- the setuid fallback says what it is --------------------------------------------------
def test_the_setuid_sandbox_says_nothing_separates_the_submission():
    isolation, notes = choose_isolation("setuid")
    assert isolation == "setuid" and notes == [SETUID_WARNING]
    assert "nothing separates the submission from other work on this machine" in SETUID_WARNING
