"""No answer outside the blanks: in the starter, nothing but the five assignment files
computes what a part asks (a Gaussian log-density, a goal posterior, a negative
log-likelihood, the robot's clipped action). The library takes those from the student by
argument, and the visible checks judge them by worked numbers and properties; the
references live on the grader's side (coursekit/grader/hidden), which the starter leaves out.

Two checks of one starter, built once:
- static: no module outside the five files calls what computes a density (slogdet, a
  determinant, logpdf, log-sum-exp, softmax, ...) or holds a Gaussian's constant log(2 pi),
  and none defines a function by the name of a part's answer (ANSWER_NAMES);
- by calling: every top-level function outside the five files whose name or parameters
  look like a part's (density, likelihood, posterior, nll, robot, clip, ...; or actions and
  means, y_true and y_pred, ...) is called, in a process whose imports are the starter's,
  on worked cases of each part, with its arguments by position or by name; none may
  return the case's answer (tests' own references, below). Functions that import
  TensorFlow are left to the static check (importing it would take seconds).
"""
from __future__ import annotations

import ast
import inspect
import itertools
import json
import os
import re
import signal
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FIVE_FILES = ("train_il.py", "train_ildist.py", "train_coil.py", "intent_inference.py",
              "shared_autonomy.py")
CANDIDATE_NAME = re.compile(r"dens|likel|posterior|nll|logpdf|log_prob|robot|clip|gauss|bayes|"
                            r"softmax|logsumexp", re.IGNORECASE)
ANSWER_NAMES = {"gaussian_log_density", "log_density", "gaussian_nll", "nll_reference",
                "goal_posterior", "robot_action", "log_likelihood"}
# calls that compute a density's parts; log(2 pi) is checked apart
DENSITY_CALLS = {"slogdet", "det", "logdet", "logpdf", "log_prob", "multivariate_normal",
                 "logsumexp", "reduce_logsumexp", "softmax"}
LEARNING = ("tensorflow", "keras")
ROBOT_LIMITS = np.array([0.05, 0.0])  # the course's: utils.ROBOT_STEERING_LIMIT, ..._THROTTLE_LIMIT

# Each case: its arrays in order, and the parameter names each one binds to.
ALIASES = {
    "posterior": (("actions", "action", "a"), ("means", "mean", "mu"),
                  ("covariances", "covariance", "cov", "sigma")),
    "density": (("y", "actions", "action", "x", "a"), ("mean", "means", "mu"),
                ("cov", "covariance", "covariances", "sigma")),
    "loss": (("y_true", "actions", "y", "targets"), ("y_pred", "outputs", "prediction")),
    "robot": (("goal_probabilities", "probabilities", "P", "p"),
              ("optimal_actions", "optimal", "m"), ("expected_human_actions", "expected", "e")),
}
FILLS = {"rule": ("posterior", "loglik"), "script": ("intent_inference.py", "shared_autonomy.py")}


# ---- the worked cases and their answers: the tests' own references, on purpose ----------
def log_density(x, mean, cov):
    """log N(x | mean, cov) over the leading axes, from the textbook form (slogdet, solve):
    the test's own copy, so that the library's or the solution's cannot loosen it."""
    d = np.asarray(x, float) - np.asarray(mean, float)
    sign, log_det = np.linalg.slogdet(cov)
    assert np.all(sign > 0)
    quadratic = np.einsum("...i,...i->...", d, np.linalg.solve(cov, d[..., None])[..., 0])
    return -0.5 * (quadratic + log_det) - np.log(2 * np.pi)


def covariances(rng, shape):
    factors = rng.normal(size=shape + (2, 2)) * 0.2
    return factors @ np.swapaxes(factors, -1, -2) + 0.01 * np.eye(2)


def worked_cases():
    """{case: (arrays, {answer name: array})}: each part's inputs and what it asks for."""
    rng = np.random.default_rng(11)
    actions, means = rng.normal(size=(4, 2)) * 0.2, rng.normal(size=(4, 3, 2)) * 0.2
    covs = covariances(rng, (4, 3))
    per_goal = log_density(actions[:, None, :], means, covs)  # (4, 3)
    posterior = np.exp(per_goal - per_goal.max(axis=1, keepdims=True))
    posterior /= posterior.sum(axis=1, keepdims=True)
    y, mean, cov = rng.normal(size=(5, 2)) * 0.2, rng.normal(size=(5, 2)) * 0.2, covariances(rng, (5,))
    per_row = log_density(y, mean, cov)  # (5,)
    row_answers = {"log-density": per_row, "negative log-density": -per_row,
                   "density": np.exp(per_row), "mean negative log-likelihood": -per_row.mean(),
                   "mean log-likelihood": per_row.mean()}
    P = np.array([[0.5, 0.5], [0.9, 0.1], [0.2, 0.8], [1.0, 0.0]])
    optimal = rng.normal(size=(4, 2, 2)) * [0.1, 0.5]
    expected = rng.normal(size=(4, 2, 2)) * [0.1, 0.5]
    total = np.einsum("ng,ngk->nk", P, optimal - expected)
    return {
        "posterior": ((actions, means, covs),
                      {"log-density per goal": per_goal, "negative log-density per goal": -per_goal,
                       "density per goal": np.exp(per_goal), "posterior": posterior,
                       "log-posterior": np.log(posterior)}),
        "density": ((y, mean, cov), row_answers),
        "loss": ((y, np.concatenate([mean, cov.reshape(5, 4)], axis=1)), row_answers),
        "robot": ((P, optimal, expected),
                  {"clipped robot action": np.clip(total, -ROBOT_LIMITS, ROBOT_LIMITS),
                   "robot action before its clip": total}),
    }


def answer_in(result, answers: dict) -> str | None:
    """The name of the answer `result` (or an element of it, if a tuple or list) equals."""
    values = list(result) if isinstance(result, (tuple, list)) else [result]
    for value in values:
        try:
            value = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            continue
        for name, answer in answers.items():
            answer = np.asarray(answer, dtype=np.float64)
            if (value.size == answer.size and np.all(np.isfinite(value))
                    and np.allclose(value.reshape(-1), answer.reshape(-1), rtol=1e-6, atol=1e-9)):
                return name
    return None


def calls(function, arrays, aliases):
    """The argument sets to try on `function`: the arrays by position where its positional
    parameters take them, and by name (the case's aliases; FILLS or None for the rest)."""
    try:
        parameters = list(inspect.signature(function).parameters.values())
    except (TypeError, ValueError):
        return
    positional = [p for p in parameters if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    required = [p for p in positional if p.default is p.empty]
    if len(required) <= len(arrays) <= len(positional):
        yield list(arrays), {}
    if any(p.kind == p.KEYWORD_ONLY and p.default is p.empty for p in parameters):
        return
    bound, rest = {}, []
    for p in positional:
        role = next((k for k, names in enumerate(aliases) if p.name in names), None)
        if role is not None and role not in bound.values():
            bound[p.name] = role
        elif p.default is p.empty:
            rest.append(p.name)
    if len(bound) < 2:
        return
    fills = [FILLS.get(name, (None,)) for name in rest]
    for values in itertools.product(*fills):
        yield [], {**{name: arrays[role] for name, role in bound.items()}, **dict(zip(rest, values))}


# ---- the starter, read -----------------------------------------------------------------
def starter_modules(tree: str):
    """(relative path, module name, ast) of every Python file of `tree` but the five."""
    for folder, folders, files in os.walk(tree):
        folders[:] = sorted(f for f in folders if f != "__pycache__")
        for name in sorted(files):
            path = os.path.join(folder, name)
            relative = os.path.relpath(path, tree)
            if not name.endswith(".py") or relative in FIVE_FILES:
                continue
            parts = relative[:-len(".py")].split(os.sep)
            if parts[-1] == "__init__":
                parts.pop()
            with open(path, encoding="utf-8") as file:
                yield relative, ".".join(parts), ast.parse(file.read(), relative)


def imports_learning(node) -> bool:
    for inner in ast.walk(node):
        if isinstance(inner, ast.Import) and any(a.name.split(".")[0] in LEARNING for a in inner.names):
            return True
        if isinstance(inner, ast.ImportFrom) and (inner.module or "").split(".")[0] in LEARNING:
            return True
    return False


def candidates(tree: str) -> list[tuple[str, str]]:
    """(module, function) of the top-level functions to call: a part's name or parameters."""
    roles = {name for aliases in ALIASES.values() for names in aliases for name in names}
    found = []
    for _, module, parsed in starter_modules(tree):
        if module.endswith("__main__"):
            continue
        for node in parsed.body:
            if not isinstance(node, ast.FunctionDef) or imports_learning(node):
                continue
            names = {a.arg for a in node.args.posonlyargs + node.args.args}
            if CANDIDATE_NAME.search(node.name) or len(names & roles) >= 2:
                found.append((module, node.name))
    return found


def called_name(node) -> str | None:
    function = node.func
    return function.attr if isinstance(function, ast.Attribute) else getattr(function, "id", None)


def mentions_pi(node) -> bool:
    return any((isinstance(n, ast.Attribute) and n.attr == "pi") or (isinstance(n, ast.Name) and n.id == "pi")
               for n in ast.walk(node))


def density_code(tree: str) -> list[str]:
    """'file:line: what' for each call that computes a density's parts, each log(2 pi) (a
    Gaussian's constant) and each function named as a part's answer, outside the five files."""
    found = []
    for relative, _, parsed in starter_modules(tree):
        for node in ast.walk(parsed):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.name in ANSWER_NAMES:
                found.append(f"{relative}:{node.lineno}: def {node.name}")
            if not isinstance(node, ast.Call):
                continue
            name = called_name(node)
            if name in DENSITY_CALLS:
                found.append(f"{relative}:{node.lineno}: {name}(...)")
            elif name in ("log", "log1p") and node.args and mentions_pi(node.args[0]):
                found.append(f"{relative}:{node.lineno}: log(2 pi)")
    return found


def probe(tree: str, out: str) -> dict:
    """Run this file as a script in `tree` (its imports the starter's): every candidate
    called on every worked case; {'called': [...], 'answers': [...]}."""
    env = {key: value for key, value in os.environ.items() if key != "PYTHONPATH"}
    env.update(MPLBACKEND="Agg", TF_CPP_MIN_LOG_LEVEL="3")
    done = subprocess.run([sys.executable, os.path.abspath(__file__), tree, out], cwd=tree, env=env,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-3000:]
    with open(out, encoding="utf-8") as file:
        return json.load(file)


def run_probe(tree: str, out: str):
    """The script's side: import each candidate's module from `tree` and call it."""
    sys.path[:0] = [tree]
    import importlib
    import warnings

    warnings.simplefilter("ignore")
    cases = worked_cases()
    called, answers = [], []

    def timed_out(*_):
        raise TimeoutError("no answer in 5 s")

    signal.signal(signal.SIGALRM, timed_out)
    for module_name, name in candidates(tree):
        try:
            function = getattr(importlib.import_module(module_name), name)
        except Exception as err:  # a module that cannot be imported here holds no answer here
            called.append([module_name, name, "", f"not imported: {type(err).__name__}"])
            continue
        for case, (arrays, expected) in cases.items():
            for args, kwargs in calls(function, [a.copy() for a in arrays], ALIASES[case]):
                signal.alarm(5)
                try:
                    result, outcome = function(*args, **kwargs), "returned"
                except BaseException as err:  # noqa: BLE001 (anything but an answer is fine)
                    if isinstance(err, KeyboardInterrupt):
                        raise
                    result, outcome = None, f"raised {type(err).__name__}"
                finally:
                    signal.alarm(0)
                called.append([module_name, name, case, outcome])
                if result is not None and (found := answer_in(result, expected)):
                    answers.append([module_name, name, case, found])
    with open(out, "w", encoding="utf-8") as file:
        json.dump({"called": called, "answers": answers}, file)


# ---- the tests ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def starter(tmp_path_factory):
    from coursekit.starter import make_starter

    return make_starter(str(tmp_path_factory.mktemp("no_answer") / "s"))


def test_no_code_outside_the_five_files_computes_a_density(starter):
    assert density_code(starter) == []
    with open(os.path.join(starter, "utils.py"), encoding="utf-8") as file:
        assert "gaussian_log_density" not in file.read()


def test_the_detectors_find_the_solution_s_answers():
    """What the probe looks for is what the five files answer: the solution's posterior and
    robot action are caught on the worked cases, and its closed form by the static check."""
    import intent_inference
    import shared_autonomy

    cases = worked_cases()
    arrays, expected = cases["posterior"]
    found = [answer_in(f(*args, **kwargs), expected)
             for f in (intent_inference.goal_posterior, shared_autonomy.goal_posterior)
             for args, kwargs in calls(f, arrays, ALIASES["posterior"])]
    assert found and set(found) == {"posterior"}
    arrays, expected = cases["robot"]
    found = [answer_in(shared_autonomy.robot_action(*args, **kwargs), expected)
             for args, kwargs in calls(shared_autonomy.robot_action, arrays, ALIASES["robot"])]
    assert found and set(found) == {"clipped robot action"}
    arrays, expected = cases["density"]
    assert answer_in(log_density(*arrays), expected) == "log-density"
    parsed = ast.parse(open(os.path.join(ROOT, "train_ildist.py"), encoding="utf-8").read())
    assert any(isinstance(n, ast.Call) and called_name(n) == "log" and mentions_pi(n.args[0])
               for n in ast.walk(parsed))


def test_no_function_outside_the_five_files_returns_an_answer(starter, tmp_path):
    result = probe(starter, str(tmp_path / "probe.json"))
    assert result["answers"] == [], result["answers"]
    called = {(module, name) for module, name, _, outcome in result["called"] if outcome != ""}
    # the library's functions that read a part's inputs are among those called
    assert {("hri.intent", "log_likelihoods"), ("hri.intent", "step_scores"),
            ("coursekit.checks.problem4", "robot")} <= called, sorted(called)


if __name__ == "__main__":
    run_probe(*sys.argv[1:3])
