"""coursekit's checks, called through a sandbox without a whole grade (fast): valid answers
in other forms score full marks, slips cost only their own property's points, and constant
answers score nothing."""
from __future__ import annotations

import os

import pytest

from conftest import mutated
from coursekit.checks import training
from coursekit.sandbox import CallFailed, Sandbox
from coursekit.starter import make_starter
from hri.parts import PART_IDS


# ---- the checks, called through a sandbox (no grade: fast) ----------------------------------
CODE_CHECK_MODULES = [f"coursekit.{folder}.{module[:-3]}" for folder in ("checks", "grader.hidden")
                      for _, _, module in __import__("coursekit.checks", fromlist=["GROUPS"]).GROUPS
                      if module != "test_policies.py"]


def graded_checks(parts):
    """(check, its points, its part) of every graded check of `parts`, visible and hidden."""
    import importlib

    for name in CODE_CHECK_MODULES:
        for attribute, check in vars(importlib.import_module(name)).items():
            marks = [mark for mark in getattr(check, "pytestmark", []) if mark.name == "graded"]
            if attribute.startswith("test_") and marks and marks[0].kwargs["part"] in parts:
                yield check, marks[0].kwargs["points"], marks[0].kwargs["part"]


def check_scores(tree, parts, base, tensorflow=True):
    """Each graded check of `parts` run on `tree` as the grade runs it: {part: (got, most)}
    and {check's name: its failure's message}."""
    import inspect

    scores, failures = {}, {}
    with Sandbox(tree, tensorflow=tensorflow, base=base) as box, \
            Sandbox(tree, tensorflow=False, base=base) as numpy_box:
        fixtures = {"sandbox": box, "numpy_sandbox": numpy_box, "record_property": lambda *args: None}
        for check, points, part in graded_checks(parts):
            try:
                check(**{name: fixtures[name] for name in inspect.signature(check).parameters})
                got = points
            except Exception as err:  # a CheckFailed or the sandbox's error: the check fails
                got, failures[f"{check.__module__}.{check.__name__}"] = 0, str(err)
            before = scores.get(part, (0, 0))
            scores[part] = (before[0] + got, before[1] + points)
    return scores, failures


POSTERIOR_RETURN = "    return posterior[0] if single else posterior\n"  # in both posterior files


def posterior_returns(tree, expression: str):
    """Both posterior files' goal_posterior return `expression` of the solution's `posterior`."""
    for name in ("intent_inference.py", "shared_autonomy.py"):
        mutated(tree, name, POSTERIOR_RETURN, f"    return {expression}\n")


def test_a_posterior_scaled_by_a_constant_loses_the_normalization_alone(workspace):
    tree = make_starter(os.path.join(workspace, "scaled"), blank=set())
    posterior_returns(tree, "posterior / 3")
    scores, failures = check_scores(tree, {"intent_posterior", "sa_posterior"}, workspace, tensorflow=False)
    assert scores == {"intent_posterior": (10, 11), "sa_posterior": (3, 4)}, (scores, failures)
    assert sorted(failures) == ["coursekit.checks.test_intent.test_posterior_rows_are_distributions",
                                "coursekit.checks.test_shared_autonomy.test_posterior_rows_are_distributions"]
    assert all("do not sum to 1 (one sums to 0.333333)" in message for message in failures.values())


def test_branches_sharing_one_unseeded_initializer_get_the_network_points(workspace):
    """Keras 3 gives layers that share one unseeded initializer instance identical weights:
    the untrained branches ignore the command; the checks judge the command after training."""
    tree = make_starter(os.path.join(workspace, "shared-initializer"), blank=set())
    path = os.path.join(tree, "train_coil.py")
    with open(path, encoding="utf-8") as file:
        text = file.read()
    assert text.count("keras.initializers.GlorotUniform()") == 4
    text = text.replace("keras.initializers.GlorotUniform()", "initializer").replace(
        "    goal_names = utils.goals[scenario]\n",
        "    goal_names = utils.goals[scenario]\n    initializer = keras.initializers.GlorotUniform()\n")
    with open(path, "w", encoding="utf-8") as file:
        file.write(text)
    with Sandbox(tree, base=workspace) as box:
        note = training.command_matters(box)
    assert "untrained, commands u = 0 (left) and u = 1 (straight) give the same action" in note
    assert "share one unseeded initializer instance" in note
    scores, failures = check_scores(tree, {"coil_model"}, workspace)
    assert scores == {"coil_model": (6, 6)}, failures


def test_an_error_inside_a_traced_step_shows_its_cause_and_line(workspace):
    """Keras 3 rejects tape.watch of a model's variables; inside the compiled step TensorFlow
    says "in user code:" first, and the real error and the student's line after it."""
    tree = make_starter(os.path.join(workspace, "tape-watch"), blank=set())
    mutated(tree, "train_il.py", "    with tf.GradientTape() as tape:\n",
            "    with tf.GradientTape() as tape:\n        tape.watch(model.trainable_variables)\n")
    with open(os.path.join(tree, "train_il.py"), encoding="utf-8") as file:
        line = file.read().splitlines().index("        tape.watch(model.trainable_variables)") + 1
    with Sandbox(tree, base=workspace) as box, pytest.raises(CallFailed) as failed:
        training.step_lowers_loss(box, "IL")
    message = str(failed.value)
    assert "ValueError: Passed in object" in message and "in user code" not in message, message
    assert f"(train_il.py, line {line}, in train_step: tape.watch(model.trainable_variables))" in message


def test_a_summed_loss_was_told_mean_by_its_docstring(workspace):
    """A loss summed over the batch (tf.nn.l2_loss) fails the mean's checks; the starter's
    docstrings said that the loss is the mean over the rows, not their sum."""
    import ast

    starter = make_starter(os.path.join(workspace, "docstrings"))
    for name in ("train_il.py", "train_ildist.py", "train_coil.py"):
        with open(os.path.join(starter, name), encoding="utf-8") as file:
            functions = {node.name: node for node in ast.parse(file.read()).body
                         if isinstance(node, ast.FunctionDef)}
        said = " ".join(ast.get_docstring(functions["loss_fn"]).split())
        assert "a scalar float32 tensor" in said and "float32 tensors" in said, name
        assert "the MEAN over the batch's N rows" in said and "not their sum" in said, name
    tree = make_starter(os.path.join(workspace, "summed"), blank=set())
    mutated(tree, "train_il.py", "return tf.reduce_mean(tf.reduce_sum(tf.square(weighted), axis=1))",
            "return 2.0 * tf.nn.l2_loss(weighted)")
    scores, failures = check_scores(tree, {"il_loss"}, workspace)
    assert scores == {"il_loss": (2, 4)}, failures
    assert "the loss should be the mean over the rows" in " ".join(failures.values())


CONSTANT_ANSWERS = [  # (file, the solution's line, a constant answer in its place)
    ("train_il.py", "h = features.observation_features(obs, scenario, x_train)",
     "h = features.observation_features(obs * 0.0, scenario, x_train)"),
    ("train_il.py", "return tf.reduce_mean(tf.reduce_sum(tf.square(weighted), axis=1))",
     "return tf.constant(0.0)"),
    ("train_il.py", "    optimizer.apply_gradients(zip(gradients, model.trainable_variables))\n", ""),
    ("train_ildist.py", "h = features.observation_features(obs, scenario, x_train)",
     "h = features.observation_features(obs * 0.0, scenario, x_train)"),
    ("train_ildist.py", "return tf.reduce_mean(gaussian_nll(y_true, mean, covariance))",
     "return tf.constant(1.0)"),
    ("train_ildist.py", "    optimizer.apply_gradients(zip(gradients, model.trainable_variables))\n", ""),
    ("train_coil.py", "h = features.observation_features(obs, scenario, x_train)",
     "h = features.observation_features(obs * 0.0, scenario, x_train)"),
    ("train_coil.py", "ops.one_hot(u, len(goal_names))", "ops.one_hot(u * 0, len(goal_names))"),
    ("train_coil.py", "return tf.reduce_mean(tf.reduce_sum(tf.square(weighted), axis=1))",
     "return 0.0 * tf.reduce_mean(y_pred)"),
    ("train_coil.py", "    optimizer.apply_gradients(zip(gradients, model.trainable_variables))\n", ""),
    ("shared_autonomy.py", "return np.clip(action, -limits, limits)", "return np.zeros_like(action)"),
]


@pytest.mark.slow
def test_constant_answers_score_zero_on_every_code_part(workspace):
    """A network whose output ignores its input, a zero or constant loss, a step that never
    updates, a uniform posterior and a zero robot action: no check of their parts pays."""
    tree = make_starter(os.path.join(workspace, "constant"), blank=set())
    for name, old, new in CONSTANT_ANSWERS:
        mutated(tree, name, old, new)
    posterior_returns(tree, "np.full_like(posterior, 1.0 / posterior.shape[1])")
    scores, failures = check_scores(tree, set(PART_IDS), workspace)
    assert set(scores) == set(PART_IDS)
    assert all(got == 0 for got, _ in scores.values()), (scores, failures)
    outputs = " ".join(failures.values())
    assert "the action is the same for every observation" in outputs
    assert "that goal has the highest probability in" in outputs
    assert "the robot does not steer at the limit" in outputs
