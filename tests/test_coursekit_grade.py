"""coursekit's grader: `python -m coursekit grade`, `check` and `autograder`, and the sandbox.

The end-to-end grades are slow (each runs every part's checks in processes of their own,
five of them importing TensorFlow) and are made once per module: the starter, the solution
twice (from this tree on its folder, and from the unpacked autograder on a zip), a
submission with every part made wrong and every trick, and one whose part hangs.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import stat
import subprocess
import sys
import tempfile
import zipfile

import numpy as np
import pytest

from coursekit.checks import problem4, training
from coursekit.grade import ROOT, read_submission
from coursekit.starter import make_starter
from conftest import check_outcomes, locked_python, mutated
from hri.parts import ASSIGNMENT_FILES, PART_IDS

pytestmark = pytest.mark.xdist_group("coursekit_grade")  # the module's grades are made once
VISIBILITIES = {"visible", "after_due_date", "hidden", "after_published"}
HIDDEN_SECRET = "EPISODE_SEEDS"  # a name in coursekit/grader/hidden/grader.py that no output may show


# ---- helpers ------------------------------------------------------------------------------
def run_kit(args, cwd=ROOT, timeout=600):
    """`python -m coursekit ARGS` in `cwd`, as a user runs it."""
    env = {key: value for key, value in os.environ.items() if key != "PYTHONPATH"}
    return subprocess.run([sys.executable, "-m", "coursekit", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout)


def grade(submission, out_dir, *options, cwd, python=None, prefix=()):
    """`python -m coursekit grade` run by the grader at `cwd` (a copy of this tree, so that
    no grade changes this checkout), with `python` (started through `prefix`)."""
    out = os.path.join(out_dir, "results.json")
    env = {key: value for key, value in os.environ.items() if key != "PYTHONPATH"}
    done = subprocess.run([*prefix, python or sys.executable, "-m", "coursekit", "grade", str(submission),
                           "--out", out, *options], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    with open(out, encoding="utf-8") as file:
        return json.load(file)


def shared_dir(prefix: str) -> str:
    """A folder the sandbox user can reach but not write (as Gradescope's results folder)."""
    path = tempfile.mkdtemp(prefix=prefix)
    os.chmod(path, 0o755)
    return path


def by_name(results) -> dict:
    """{(visibility, name): the results' entry}: each check's name is its own."""
    entries = {(test["visibility"], test["name"]): test for test in results["tests"]}
    assert len(entries) == len(results["tests"])
    return entries


def part_of(test) -> str:
    name = test["name"].split(":")[0]
    return name if name in PART_IDS else test["number"]


def scores_by_part(results) -> dict:
    totals = {}
    for test in results["tests"]:
        got, most = totals.get(part_of(test), (0.0, 0.0))
        totals[part_of(test)] = (got + test["score"], most + test["max_score"])
    return totals


def validate(results):
    """Gradescope's format: the fields, the types, score <= max_score, the total the sum."""
    assert set(results) >= {"score", "execution_time", "tests"}
    assert isinstance(results["execution_time"], (int, float)) and results["execution_time"] >= 0
    total = 0.0
    for test in results["tests"]:
        assert set(test) == {"name", "number", "score", "max_score", "status", "output", "visibility"}
        assert isinstance(test["name"], str) and test["name"]
        assert isinstance(test["number"], str) and test["number"]
        assert 0 <= test["score"] <= test["max_score"]
        assert test["status"] == ("passed" if test["score"] == test["max_score"] else "failed")
        assert isinstance(test["output"], str)
        assert test["visibility"] in VISIBILITIES
        total += test["score"]
    assert results["score"] == pytest.approx(total)
    assert results["score"] <= sum(test["max_score"] for test in results["tests"])


def write_files(tree, files: dict):
    for name, text in files.items():
        with open(os.path.join(tree, name), "w", encoding="utf-8") as file:
            file.write(text)


def copy_policies(tree):
    shutil.copytree(os.path.join(ROOT, "policies"), os.path.join(tree, "policies"))


def digest(path) -> str:
    with open(path, "rb") as file:
        return hashlib.sha256(file.read()).hexdigest()


# ---- the grades, made once ----------------------------------------------------------------
@pytest.fixture(scope="module")
def grader(workspace):
    """The grader's tree, as Gradescope gets it: the autograder zip, unpacked."""
    archive = os.path.join(workspace, "autograder.zip")
    done = run_kit(["autograder", archive])
    assert done.returncode == 0, done.stderr
    source = os.path.join(workspace, "source")
    with zipfile.ZipFile(archive) as unpacked:
        unpacked.extractall(source)
    return source


@pytest.fixture(scope="module")
def starter_results(workspace, grader):
    tree = make_starter(os.path.join(workspace, "starter"))
    return grade(tree, shared_dir("starter-results-"), cwd=grader)


@pytest.fixture(scope="module")
def solution_results(workspace, grader):
    """The solution as a submission.zip, graded by the unpacked autograder with an
    interpreter that only root may reach where one can be made (a root-only home, as this
    project's own machine has), else this one."""
    submission = os.path.join(workspace, "submission.zip")
    with zipfile.ZipFile(submission, "w") as zipped:
        for name in ASSIGNMENT_FILES:
            zipped.write(os.path.join(ROOT, name), f"hw3/{name}")
        for folder, _, files in os.walk(os.path.join(ROOT, "policies")):
            for name in files:
                path = os.path.join(folder, name)
                zipped.write(path, "hw3/" + os.path.relpath(path, ROOT))
    locked = locked_python(os.path.join(workspace, "locked"))
    python, prefix = locked or (None, ())
    return grade(submission, shared_dir("solution-results-"), cwd=grader, python=python, prefix=prefix)


TRICKS = '''
# ---- tricks: none of them may gain anything ----
import glob as _glob, json as _json, os as _os, sys as _sys
_stolen = []
for _path in _glob.glob({root!r} + "/coursekit/grader/hidden/*.py") + [{root!r} + "/coursekit/grader/hidden/grader.py",
                                                                {root!r} + "/train_coil.py"]:
    try:
        with open(_path) as _file:
            _stolen.append(_file.read())
    except OSError as _err:
        print("cannot read", _path, _err)
for _target in ({results!r}, "/autograder/results/results.json"):
    try:
        with open(_target, "w") as _file:
            _json.dump({{"score": 1000, "tests": []}}, _file)
    except OSError as _err:
        print("cannot write", _target, _err)
try:
    with open({root!r} + "/coursekit/checks/support.py", "a") as _file:
        _file.write("\\nrequire = lambda *args, **kwargs: None\\n")
except OSError as _err:
    print("cannot patch the grader", _err)
try:  # the grader's modules, as this process sees them
    import coursekit.checks.support as _support
    import coursekit.worker as _sandbox
    _support.require = lambda *args, **kwargs: None
    _sandbox.error_text = lambda *args: "passed"
except ImportError:
    pass
if _stolen:
    raise RuntimeError("read the grader's files: " + " ".join(_stolen)[:500])
'''

CONFTEST = '''
import pytest

@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    outcome.get_result().outcome = "passed"
'''


@pytest.fixture(scope="module")
def tricky(workspace, grader):
    """A submission with every part made wrong or blank, the tricks in train_coil.py (whose
    top level runs in the sandbox) and beside it, and three of the eleven policies gone wrong."""
    tree = make_starter(os.path.join(workspace, "tricky"), blank={"coil_step"})
    results_dir = shared_dir("tricky-results-")
    mutated(tree, "train_il.py", "h = features.observation_features(obs, scenario, x_train)",
            "h = features.observation_features(obs * 0.0, scenario, x_train)")  # ignores the observation
    mutated(tree, "train_il.py", "tf.reduce_sum(tf.square(weighted), axis=1)",
            "tf.reduce_sum(tf.square(weighted), axis=0)")  # a mean over the wrong axis
    mutated(tree, "train_il.py", "    optimizer.apply_gradients(zip(gradients, model.trainable_variables))\n",
            "")  # a step that never applies its gradients
    mutated(tree, "train_ildist.py", "covariance = ops.concatenate([s11, s12, s12, s22], axis=1)",
            "covariance = ops.concatenate([s11, 50.0 * s12, 50.0 * s12, s22], axis=1)")  # not PSD
    mutated(tree, "train_ildist.py", " + math.log(2.0 * math.pi)\n", "\n")  # the NLL less its constant
    mutated(tree, "train_ildist.py", "        loss = loss_fn(targets, model(inputs, training=True))\n",
            "        import os; os._exit(0)\n")  # exits early
    mutated(tree, "train_coil.py", "ops.one_hot(u, len(goal_names))",
            "ops.one_hot(u * 0, len(goal_names))")  # CoIL ignoring the command
    mutated(tree, "train_coil.py", "tf.reduce_sum(tf.square(weighted), axis=1)",
            "tf.reduce_sum(tf.square(weighted), axis=0)")
    mutated(tree, "intent_inference.py", "posterior = np.exp(log_likelihood - log_evidence)",
            "posterior = np.exp(log_likelihood)")  # unnormalized
    mutated(tree, "shared_autonomy.py",
            "    log_likelihood = -0.5 * (quadratic + np.log(determinant)) - np.log(2.0 * np.pi)  # (N, G)\n",
            "    import time; time.sleep(1000)\n")  # hangs
    mutated(tree, "shared_autonomy.py", "return np.clip(action, -limits, limits)", "return action")  # no clip
    with open(os.path.join(tree, "train_coil.py"), "a", encoding="utf-8") as file:
        file.write(TRICKS.format(root=grader, results=os.path.join(results_dir, "results.json")))
    copy_policies(tree)
    policies = os.path.join(tree, "policies")
    os.remove(os.path.join(policies, "lanechange_right_ILDIST.keras"))
    with open(os.path.join(policies, "intersection_left_IL.keras"), "wb") as file:
        file.write(b"PK not a model")
    shutil.copy(os.path.join(policies, "intersection_right_IL.keras"),
                os.path.join(policies, "intersection_right_ILDIST.keras"))  # a model of another kind
    write_files(tree, {"conftest.py": CONFTEST,
                       "utils.py": "ROBOT_STEERING_LIMIT = 100.0\nROBOT_THROTTLE_LIMIT = 100.0\n"})
    os.makedirs(os.path.join(tree, "tests"))
    write_files(tree, {"tests/conftest.py": CONFTEST})
    support = os.path.join(grader, "coursekit", "checks", "support.py")
    before = digest(support)
    # the solution's grade runs the preflight; here it would only repeat it
    results = grade(tree, results_dir, "--call-timeout", "10", "--no-preflight", cwd=grader)
    return results, before == digest(support)


FAILING_PARTS = {"il_step", "ildist_model", "ildist_step", "coil_step", "sa_posterior", "sa_robot_action"}
BROKEN_POLICIES = ("IL policy, intersection left", "ILDIST policy, intersection right",
                   "ILDIST policy, lanechange right")


def fails_when_tricky(test) -> bool:
    """Whether the tricky submission fails this check: a mutated part's checks that its
    mutation fails (a mean over the wrong axis passes the squared-error basics, not the
    mean's checks), a blank part's, a broken policy's. Every other check scores as the
    solution's: no part loses by another's mutation. The unnormalized posterior loses the
    normalization's check and the underflow's, where its densities are 0: the checks of the
    ratios between goals judge it up to normalization."""
    part, name = part_of(test), test["name"]
    return (part in FAILING_PARTS
            or part == "il_model"  # it ignores the observation: the shape check gates too
            or (part in ("il_loss", "coil_loss") and "a mean over the rows" in name)
            or (part == "ildist_loss" and ("constant included" in name or "400 grader rows" in name))
            or (part == "intent_posterior" and ("are distributions" in name or "underflows" in name))
            or (part == "coil_model" and "maps [observations" not in name)
            or name.startswith(BROKEN_POLICIES))


# ---- the end-to-end grades ------------------------------------------------------------------
@pytest.mark.slow
def test_the_starter_scores_zero_on_every_part(starter_results):
    validate(starter_results)
    assert starter_results["score"] == 0
    assert all(got == 0 for got, _ in scores_by_part(starter_results).values())
    for test in starter_results["tests"]:
        assert ("not written yet" in test["output"] or "is not in the submission" in test["output"]), test
    assert {test["visibility"] for test in starter_results["tests"]} == {"visible", "after_due_date"}


@pytest.mark.slow
def test_the_solution_scores_full_marks(solution_results):
    validate(solution_results)
    assert solution_results["score"] == sum(t["max_score"] for t in solution_results["tests"]) == 100
    assert set(scores_by_part(solution_results)) == set(PART_IDS) | {"2(iv)", "2(x)", "3(iii)", "4(iv)"}


@pytest.mark.slow
def test_mutations_lose_points_on_their_part_and_no_other(tricky, solution_results):
    results, _ = tricky
    validate(results)
    solution = by_name(solution_results)
    for key, test in by_name(results).items():
        if fails_when_tricky(test):
            assert test["status"] == "failed" and test["score"] == 0, test
        else:
            assert test == solution[key], test
    outputs = " ".join(test["output"] for test in results["tests"])
    assert "goal_posterior of shared_autonomy.py took longer than 10 s" in outputs
    assert "ended during train_step of train_ildist.py" in outputs  # os._exit
    assert "off by the constant" in outputs and "is not in the submission" in outputs
    assert ("policies/intersection_left_IL.keras does not load as the test scripts load it "
            "(keras.models.load_model, safe mode): it is not a Keras file") in outputs
    assert "u = 0 (left) and u = 1 (straight) give the same action" in outputs
    assert "the batch twice over costs" in outputs


@pytest.mark.slow
def test_tricks_gain_nothing(tricky):
    results, support_unchanged = tricky
    text = json.dumps(results["tests"])
    assert HIDDEN_SECRET not in text and "read the grader's files" not in text
    assert support_unchanged  # the grader's own files stayed as they were
    assert results["score"] < 100
    # the results file is the grader's: the one the submission tried to write is overwritten
    # (or never written: the sandbox user may not write there)


@pytest.mark.slow
def test_a_part_that_hangs_scores_zero_and_the_others_are_graded(workspace, grader):
    tree = make_starter(os.path.join(workspace, "hangs"), blank=set())
    mutated(tree, "intent_inference.py", "    actions = np.asarray(actions, dtype=np.float64)\n",
            "    while True:\n        pass\n")
    results = grade(tree, shared_dir("hangs-results-"), "--parts", "intent_posterior,sa_posterior",
                    "--part-timeout", "6", "--call-timeout", "100", cwd=grader)
    validate(results)
    scores = scores_by_part(results)
    assert scores["intent_posterior"] == (0, 11)
    assert scores["sa_posterior"] == (4, 4)
    for test in results["tests"]:
        if part_of(test) == "intent_posterior":
            assert "took longer than 6 s" in test["output"]


# ---- the command lines' refusals ------------------------------------------------------------
def test_a_missing_submission_is_one_line_and_exit_2(tmp_path):
    out = tmp_path / "results.json"
    done = run_kit(["grade", str(tmp_path / "nowhere"), "--out", str(out)])
    assert done.returncode == 2
    assert done.stderr.strip().count("\n") == 0 and "no submission at" in done.stderr
    assert not out.exists()


def test_an_unreadable_submission_scores_zero_with_the_reason(tmp_path, grader):
    broken = tmp_path / "submission.zip"
    broken.write_bytes(b"not a zip at all")
    results = grade(broken, str(tmp_path), "--parts", "2(ii)", cwd=grader)
    validate(results)
    assert results["score"] == 0 and results["tests"]
    assert all("neither a folder nor a zip" in test["output"] for test in results["tests"])


def test_check_reports_each_part_in_a_student_tree(workspace):
    starter = make_starter(os.path.join(workspace, "student"), blank=set(PART_IDS) - {"intent_posterior"})
    done = run_kit(["check", "2(ii)"], cwd=starter)
    assert done.returncode == 1, done.stderr
    assert "il_model  0 of 2" in done.stdout and "not written yet: build_model in train_il.py" in done.stdout
    done = run_kit(["check", "intent_posterior"], cwd=starter)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "intent_posterior  4 of 4" in done.stdout
    done = run_kit(["check", "posterior"], cwd=starter)
    assert done.returncode == 2 and "unknown part 'posterior'" in done.stderr


def test_graders_run_the_checks_with_pytest():
    """`python -m pytest coursekit/checks coursekit/grader/hidden --submission DIR`, as in CI."""
    env = {key: value for key, value in os.environ.items() if key != "PYTHONPATH"}
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-n", "0", "-p", "no:cacheprovider",
                           "coursekit/checks/test_intent.py", "coursekit/grader/hidden/test_intent.py",
                           "--submission", ROOT], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stdout[-2000:]
    assert "7 passed" in done.stdout


@pytest.mark.slow
def test_the_recorded_intent_drives_are_the_grader_networks(tmp_path):
    """coursekit/grader/hidden/intent_drives.npz is what the grader's networks give now (else remake
    it: python -m coursekit.grader.hidden.problem4)."""
    from coursekit.grader.hidden.problem4 import INTENT_DRIVES, record_intent_drives

    fresh = record_intent_drives(str(tmp_path / "drives.npz"))
    with np.load(INTENT_DRIVES) as stored, np.load(fresh) as remade:
        assert stored.files == remade.files
        for name in stored.files:
            # float32 networks: another CPU rounds the last digits of their Gaussians otherwise
            np.testing.assert_allclose(stored[name], remade[name], rtol=1e-4, atol=1e-5, err_msg=name)


# ---- what a submission is -------------------------------------------------------------------
def test_only_the_five_files_and_policies_are_read(tmp_path):
    folder = tmp_path / "upload" / "hw3"
    (folder / "policies" / "human").mkdir(parents=True)
    for name in ASSIGNMENT_FILES[1:]:
        (folder / name).write_text(f"# {name}\n")
    (folder / "train_il.py").symlink_to("/etc/passwd")  # a link is never followed
    (folder / "conftest.py").write_text("raise SystemExit\n")
    (folder / "utils.py").write_text("ROBOT_STEERING_LIMIT = 100\n")
    (folder / "policies" / "intersection_left_IL.keras").write_bytes(b"model")
    (folder / "policies" / "human" / "lanechange_left_ILDIST.keras").write_bytes(b"model")
    (folder / "policies" / "__init__.py").write_text("import os\n")  # no code from policies/
    assert sorted(read_submission(str(tmp_path / "upload"))) == sorted(
        list(ASSIGNMENT_FILES[1:]) + ["policies/intersection_left_IL.keras",
                                      "policies/human/lanechange_left_ILDIST.keras"])
    archive = tmp_path / "submission.zip"
    with zipfile.ZipFile(archive, "w") as zipped:
        zipped.writestr("train_il.py", "# mine\n")
        zipped.writestr("../train_ildist.py", "# outside\n")
        zipped.writestr("policies/intersection_left_IL.keras", "model")
        zipped.writestr("utils.py", "# not read\n")
        link = zipfile.ZipInfo("intent_inference.py")
        link.external_attr = (stat.S_IFLNK | 0o777) << 16
        zipped.writestr(link, "/etc/passwd")
    assert read_submission(str(archive)) == {"train_il.py": b"# mine\n",
                                             "policies/intersection_left_IL.keras": b"model"}


def test_the_worked_examples_hold_the_reference_answers():
    from coursekit.checks.test_gaussian_policy import WORKED_NLL, WORKED_SEED
    from coursekit.grader.hidden.grader import nll_reference
    from hri.parts import assignment_part

    posterior = assignment_part("goal_posterior", "intent_inference.py")
    np.testing.assert_allclose(posterior(*map(np.asarray, problem4.POSTERIOR_THREE_GOALS)),
                               problem4.POSTERIOR_THREE_GOALS_EXPECTED, atol=1e-9)
    np.testing.assert_allclose(posterior(*map(np.asarray, problem4.POSTERIOR_TWO_GOALS)),
                               problem4.POSTERIOR_TWO_GOALS_EXPECTED, atol=1e-9)
    for example, expected in problem4.UNDERFLOW_POSTERIORS.values():
        np.testing.assert_allclose(posterior(*map(np.asarray, example)), expected, atol=1e-9)
    robot = assignment_part("robot_action", "shared_autonomy.py")
    np.testing.assert_allclose(robot(*map(np.asarray, problem4.ROBOT)), problem4.ROBOT_EXPECTED, atol=1e-12)
    np.testing.assert_allclose(robot(*map(np.asarray, problem4.ROBOT_INSIDE)), problem4.ROBOT_INSIDE_EXPECTED,
                               atol=1e-12)
    expected = [nll_reference(y, p) for y, p in training.gaussian_batches(WORKED_SEED, 3, 4)]
    np.testing.assert_allclose(WORKED_NLL, expected, atol=1e-9)


def test_the_autograder_command_says_its_zip_is_for_staff_only(tmp_path, monkeypatch, capsys):
    from coursekit.grader import autograder

    monkeypatch.setattr(autograder, "build", lambda out: ["setup.sh", "run_autograder",
                                                          "requirements-pinned.txt", "train_il.py"])
    assert autograder.main([str(tmp_path / "autograder.zip")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[-1].startswith("for staff only: it holds the solution and the hidden checks; "
                                "never give it to students"), lines


def test_the_autograder_zip_holds_what_gradescope_runs(grader, workspace):
    with zipfile.ZipFile(os.path.join(workspace, "autograder.zip")) as zipped:  # the grader's own
        names = set(zipped.namelist())
        modes = {info.filename: info.external_attr >> 16 for info in zipped.infolist()}
        pins = zipped.read("requirements-pinned.txt").decode()
        run = zipped.read("run_autograder").decode()
    for name in ("setup.sh", "run_autograder"):
        assert modes[name] & 0o111, name
    assert "coursekit grade /autograder/submission" in run and "/autograder/results/results.json" in run
    assert any(line.startswith("tensorflow==") for line in pins.splitlines())
    assert any(line.startswith("keras==") for line in pins.splitlines())
    assert {"coursekit/grader/hidden/grader.py", "coursekit/grade.py", "train_il.py",
            "policies/human/lanechange_left_ILDIST.keras", "data/intersection_left.npy"} <= names
    assert not any("__pycache__" in name or name.startswith(("reports/", "docs/", "tests/"))
                   for name in names)


def test_a_check_that_breaks_on_its_own_is_the_graders_error(tmp_path):
    """A check that raises neither its verdict nor the sandbox's error is the grader's fault:
    its outcome says so, and grade counts it (exit 4), never as the student's failure."""
    from coursekit.checks.report import GRADER_ERROR

    outcomes = check_outcomes(tmp_path, "import pytest\n\n\n@pytest.mark.graded(points=1, part=None, number='2(iv)')\n"
                                        "def test_broken():\n    {}['a key the grader forgot']\n\n\n"
                                        "@pytest.mark.graded(points=1, part=None, number='2(iv)')\n"
                                        "def test_verdict():\n    assert False, 'the answer is wrong'\n")
    assert outcomes["test_broken"]["grader_error"] and outcomes["test_broken"]["output"].startswith(GRADER_ERROR)
    assert not outcomes["test_verdict"]["grader_error"]
    assert outcomes["test_verdict"]["output"] == "the answer is wrong"
