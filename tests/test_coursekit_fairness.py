"""coursekit's checks are fair to every valid answer and alike in check and grade.

Answers as students write them, appended to a staged solution (the later definition
replaces the solution's), graded check by check through a sandbox (no whole grade):

- valid answers in other forms keep their points: a goal posterior written for the
  intersection's three goals, shared autonomy's written for two, a Gaussian policy's
  network that reads raw observations through tanh layers;
- what a docstring says the checks require fails `check` (the visible checks), not only
  the hidden ones: a loss summed over the rows, a posterior of densities (no log space), a
  loss or step that reads the batch size from a static shape (None while training traces
  it), and the "helps the person" points ask the robot's limits;
- a network saturated on every observation is told so; the grader's own loss answers no
  part; the starter's docstrings say the Keras 3 traps.
"""
from __future__ import annotations

import argparse
import ast
import os

import numpy as np
import pytest

from coursekit.checks import support
from coursekit.starter import make_starter
from test_coursekit_checks import check_scores

# ---- answers as students write them ---------------------------------------------------------
THREE_GOAL_POSTERIOR = '''
def goal_posterior(actions, means, covariances):
    """Written for the intersection's three goals: left, straight, right."""
    actions, means, covariances = (np.asarray(x, np.float64) for x in (actions, means, covariances))
    log_p = np.zeros((len(actions), 3))
    for g in range(3):
        d = actions - means[:, g, :]
        quadratic = np.einsum("ni,nij,nj->n", d, np.linalg.inv(covariances[:, g]), d)
        log_p[:, g] = -0.5 * quadratic - 0.5 * np.log(np.linalg.det(covariances[:, g])) - np.log(2 * np.pi)
    p = np.exp(log_p - log_p.max(axis=1, keepdims=True))
    return p / p.sum(axis=1, keepdims=True)
'''
# Shared autonomy runs in lanechange and circularroad: two goals.
TWO_GOAL_POSTERIOR = (THREE_GOAL_POSTERIOR.replace("the intersection's three goals: left, straight, right",
                                                   "lanechange's two goals")
                      .replace("np.zeros((len(actions), 3))", "np.zeros((len(actions), 2))")
                      .replace("range(3)", "range(2)"))
TWO_GOAL_ROBOT = '''
def robot_action(goal_probabilities, optimal_actions, expected_human_actions,
                 steering_limit=0.05, throttle_limit=0.0):
    """Written for two goals."""
    P = np.asarray(goal_probabilities, np.float64)
    correction = np.asarray(optimal_actions, np.float64) - np.asarray(expected_human_actions, np.float64)
    action = P[:, 0:1] * correction[:, 0] + P[:, 1:2] * correction[:, 1]
    return np.clip(action, [-steering_limit, -throttle_limit], [steering_limit, throttle_limit])
'''
RAW_TANH_NETWORK = '''
def build_model(x_train, scenario, name, min_std=MIN_STD):
    """Raw observations through tanh layers, no normalization; Sigma = A A^T + min_std^2 I."""
    import keras
    from keras import ops

    obs = keras.Input(shape=(x_train.shape[1],), name="obs")
    h = obs
    for width in (64, 64):
        h = keras.layers.Dense(width, activation="tanh",
                               kernel_initializer=keras.initializers.GlorotUniform())(h)
    mean = keras.layers.Dense(2, kernel_initializer=keras.initializers.GlorotUniform())(h)
    a = keras.layers.Dense(4, kernel_initializer=keras.initializers.GlorotUniform())(h)
    a11, a12, a21, a22 = a[:, 0:1], a[:, 1:2], a[:, 2:3], a[:, 3:4]
    floor = min_std * min_std
    s11 = a11 * a11 + a12 * a12 + floor
    s12 = a11 * a21 + a12 * a22
    s22 = a21 * a21 + a22 * a22 + floor
    return keras.Model(obs, ops.concatenate([mean, s11, s12, s12, s22], axis=1), name=name)
'''
# Kernels all positive on raw observations (x about 40): every first-layer unit sits at
# exactly +1 on every observation, so nothing of the observation gets through.
SATURATED_NETWORK = RAW_TANH_NETWORK.replace(
    '''activation="tanh",
                               kernel_initializer=keras.initializers.GlorotUniform()''',
    '''activation="tanh",
                               kernel_initializer=keras.initializers.RandomUniform(0.0, 0.3)''')
NAIVE_POSTERIOR = '''
def goal_posterior(actions, means, covariances):
    """The densities, then Bayes' rule: no log space."""
    actions, means, covariances = (np.asarray(x, np.float64) for x in (actions, means, covariances))
    d = actions[:, None, :] - means
    quadratic = np.einsum("ngi,ngij,ngj->ng", d, np.linalg.inv(covariances), d)
    density = np.exp(-0.5 * quadratic) / (2 * np.pi * np.sqrt(np.linalg.det(covariances)))
    return density / density.sum(axis=1, keepdims=True)
'''
SUMMED_LOSS = '''
def loss_fn(y_true, y_pred):
    import tensorflow as tf
    return tf.reduce_sum(tf.square((y_pred - y_true) * features.action_scale()))
'''
STATIC_BATCH_LOSS = '''
def loss_fn(y_true, y_pred):
    import tensorflow as tf
    batch_size = y_true.shape[0]
    return tf.reduce_sum(tf.square((y_pred - y_true) * features.action_scale())) / batch_size
'''
STATIC_BATCH_STEP = '''
def train_step(model, optimizer, loss_fn, inputs, targets):
    import tensorflow as tf
    with tf.GradientTape() as tape:
        loss = loss_fn(targets, model(inputs, training=True))
    gradients = tape.gradient(loss, model.trainable_variables)
    optimizer.apply_gradients(zip(gradients, model.trainable_variables))
    rows = tf.ones([targets.shape[0]])
    return loss * tf.reduce_mean(rows)
'''
STEERING_UNCLIPPED_ROBOT = '''
def robot_action(goal_probabilities, optimal_actions, expected_human_actions,
                 steering_limit=0.05, throttle_limit=0.0):
    """The sum, its throttle clipped, its steering not."""
    action = np.einsum("ng,ngk->nk", np.asarray(goal_probabilities, np.float64),
                       np.asarray(optimal_actions, np.float64) - np.asarray(expected_human_actions, np.float64))
    action[:, 1] = np.clip(action[:, 1], -throttle_limit, throttle_limit)
    return action
'''


def appended(tree, name: str, code: str):
    """Redefine functions of the file `name`: code at its end replaces the earlier ones."""
    with open(os.path.join(tree, name), "a", encoding="utf-8") as file:
        file.write("\n\n" + code)


def line_of(tree, name: str, code: str) -> int:
    """The number of the last line of the file `name` that is `code`, stripped."""
    with open(os.path.join(tree, name), encoding="utf-8") as file:
        lines = [line.strip() for line in file.read().splitlines()]
    return len(lines) - lines[::-1].index(code)


def by_check(failures: dict) -> dict:
    """{'visible' or 'hidden' module.check: message}, from check_scores' failures."""
    return {name.replace("coursekit.checks.", "visible ").replace("coursekit.grader.hidden.", "hidden "): text
            for name, text in failures.items()}


# ---- valid answers in other forms keep their points ----------------------------------------
@pytest.fixture(scope="module")
def other_forms(workspace):
    tree = make_starter(os.path.join(workspace, "other-forms"), blank=set())
    appended(tree, "intent_inference.py", THREE_GOAL_POSTERIOR)
    appended(tree, "shared_autonomy.py", TWO_GOAL_POSTERIOR + "\n\n" + TWO_GOAL_ROBOT)
    appended(tree, "train_ildist.py", RAW_TANH_NETWORK)
    scores, failures = check_scores(tree, {"intent_posterior", "sa_posterior", "sa_robot_action", "ildist_model"},
                                    workspace)
    return scores, by_check(failures)


@pytest.mark.slow
def test_a_three_goal_posterior_loses_only_the_two_goal_checks(other_forms):
    scores, failures = other_forms
    assert scores["intent_posterior"] == (9, 11), failures
    assert sorted(name for name in failures if "intent" in name) == [
        "hidden test_intent.test_posterior_with_two_goals_on_grader_draws",
        "visible test_intent.test_posterior_with_two_goals"]


@pytest.mark.slow
def test_shared_autonomy_written_for_two_goals_keeps_its_points(other_forms):
    scores, failures = other_forms
    assert scores["sa_posterior"] == (4, 4) and scores["sa_robot_action"] == (12, 12), failures


@pytest.mark.slow
def test_a_raw_input_tanh_network_keeps_the_model_points(other_forms):
    scores, failures = other_forms
    assert scores["ildist_model"] == (6, 6), failures


# ---- what the docstrings require fails check, not only grade --------------------------------
@pytest.fixture(scope="module")
def required(workspace):
    tree = make_starter(os.path.join(workspace, "required"), blank=set())
    appended(tree, "intent_inference.py", NAIVE_POSTERIOR)
    appended(tree, "train_il.py", SUMMED_LOSS)
    appended(tree, "train_coil.py", STATIC_BATCH_LOSS)
    appended(tree, "train_ildist.py", SATURATED_NETWORK + "\n\n" + STATIC_BATCH_STEP)
    appended(tree, "shared_autonomy.py", STEERING_UNCLIPPED_ROBOT)
    parts = {"intent_posterior", "il_loss", "coil_loss", "ildist_model", "ildist_step", "sa_robot_action"}
    scores, failures = check_scores(tree, parts, workspace)
    return tree, scores, by_check(failures)


@pytest.mark.slow
@pytest.mark.parametrize("part, score, visible, hidden, says", [
    # a loss summed over the rows
    ("il_loss", (2, 4), "test_behavior_cloning.test_loss_is_a_mean_over_the_batch",
     "test_behavior_cloning.test_loss_is_a_mean_over_the_batch", ("the batch twice over costs", "not their sum")),
    # a posterior of densities, no log space
    ("intent_posterior", (9, 11), "test_intent.test_posterior_rows_are_distributions",
     "test_intent.test_posterior_where_every_density_underflows",
     ("where every density P(a | o, g) underflows to 0", "log-sum-exp")),
])
def test_what_the_docstrings_require_fails_check(required, part, score, visible, hidden, says):
    """The visible check fails, saying what to do; so does its hidden twin, on other inputs."""
    _, scores, failures = required
    assert scores[part] == score, failures
    assert all(words in failures[f"visible {visible}"] for words in says), failures[f"visible {visible}"]
    assert f"hidden {hidden}" in failures


@pytest.mark.slow
def test_a_batch_size_from_the_static_shape_fails_check_with_its_line_and_the_fix(required):
    tree, scores, failures = required
    assert scores["coil_loss"] == (0, 3), failures
    line = line_of(tree, "train_coil.py", "batch_size = y_true.shape[0]")
    for name in ("visible test_conditional.test_loss_is_zero_only_for_a_perfect_prediction",
                 "visible test_conditional.test_loss_is_a_mean_over_the_batch"):
        message = failures[name]
        assert "ValueError: None values not supported" in message, message
        assert f"line {line}: batch_size = y_true.shape[0] reads it from the static shape" in message
        assert "take the batch size from tf.shape(y_true)[0]" in message
    step = failures["visible test_gaussian_policy.test_step_returns_and_lowers_the_loss"]
    assert f"line {line_of(tree, 'train_ildist.py', 'rows = tf.ones([targets.shape[0]])')}: " in step, step
    assert "take the batch size from tf.shape(targets)[0]" in step
    assert scores["ildist_step"] == (0, 4), failures


@pytest.mark.slow
def test_a_saturated_network_is_told_so(required):
    _, scores, failures = required
    assert scores["ildist_model"] == (0, 6), failures
    messages = [failures[f"{folder} test_gaussian_policy.{name}"] for folder, name in (
        ("visible", "test_network_gives_a_mean_and_a_covariance"),
        ("hidden", "test_covariance_stays_positive_definite"), ("hidden", "test_network_reads_each_observation"))]
    for message in messages:
        assert "of its tanh and sigmoid units are saturated on these observations" in message, message
        assert "normalize them first (features.observation_features)" in message
        assert "are the kernels near 0" not in message


@pytest.mark.slow
def test_the_help_counts_only_within_the_robots_limits(required):
    """A robot that steers past its limit lifts the simulated person's success (0.73 alone,
    1.0 assisted): the help's points require the limits."""
    _, scores, failures = required
    assert scores["sa_robot_action"] == (0, 12), failures
    message = failures["hidden test_shared_autonomy.test_robot_action_helps_the_simulated_person"]
    assert "during the drives the robot steers by up to" in message and "its limits are 0.05 and 0.0" in message


def test_training_traces_the_loss_with_an_unknown_batch_size(tmp_path):
    """What the checks hold a loss to is what training does: hri.fitting's compiled epoch
    fails on a batch size read from the static shape."""
    import keras

    from hri import features, fitting
    from train_il import train_step

    namespace = {"features": features}
    exec(STATIC_BATCH_LOSS, namespace)  # noqa: S102 -- the foreign answer, as the file holds it
    args = argparse.Namespace(policy_file=str(tmp_path / "policy.keras"), lr=1e-3, restore=False, epochs=1,
                              seed=0, lr_half_life=10, data_dir=str(tmp_path))
    model = keras.Sequential([keras.Input((5,)), keras.layers.Dense(2)])
    rows = np.zeros((16, 5), np.float32), np.zeros((16, 2), np.float32)
    with pytest.raises(ValueError, match="None values not supported"):
        with fitting.Training(model, *rows, args, batch_size=8) as training:
            training.compiled_epoch(train_step, namespace["loss_fn"])(training.shuffled(0))
    assert not os.path.exists(args.policy_file)


# ---- the grader's inputs and loss -----------------------------------------------------------
def test_off_path_observations_stay_in_the_datas_range():
    from utils import load_data

    data = load_data("intersection", "all", os.path.join(support.ROOT, "data"))["x_train"]
    obs = support.off_path_observations("intersection", 64, 0)
    assert obs.shape == (64, data.shape[1]) and obs.dtype == np.float32
    assert np.all(obs >= data.min(axis=0)) and np.all(obs <= data.max(axis=0))
    nearest = np.min(np.abs(obs[:, None, :2] - data[None, :5000, :2]).sum(axis=2), axis=1)
    assert np.median(nearest) > 1.0  # metres from the paths the drives took


def test_the_graders_loss_answers_no_part_and_its_numpy_twin_agrees():
    """Summed over the rows, the grader's loss fails the mean that every loss part asks;
    its NumPy twin (the checks' side) gives what the worker's gives."""
    import tensorflow as tf

    from coursekit.worker import reference_loss

    rng = np.random.default_rng(0)
    y = rng.normal(size=(32, 2)).astype(np.float32)
    predictions = (y + rng.normal(size=(32, 2)) * [0.1, 3.0]).astype(np.float32)
    once = float(reference_loss(tf.constant(y), tf.constant(predictions)))
    twice = float(reference_loss(tf.constant(np.tile(y, (2, 1))), tf.constant(np.tile(predictions, (2, 1)))))
    assert np.isclose(twice, 2 * once, rtol=1e-5)
    assert np.isclose(once, support.grader_loss(predictions, y), rtol=1e-5)
    wide = np.concatenate([predictions, np.ones((32, 4), np.float32)], axis=1)  # a Gaussian's outputs
    assert np.isclose(float(reference_loss(tf.constant(y), tf.constant(wide))), once, rtol=1e-6)


# ---- the starter's docstrings say the Keras 3 traps -----------------------------------------
def test_the_starter_docstrings_say_the_keras_3_traps(workspace):
    starter = make_starter(os.path.join(workspace, "docstrings"))
    for name in ("train_il.py", "train_ildist.py", "train_coil.py"):
        with open(os.path.join(starter, name), encoding="utf-8") as file:
            functions = {node.name: " ".join(ast.get_docstring(node).split())
                         for node in ast.parse(file.read()).body if isinstance(node, ast.FunctionDef)}
        assert "no tape.watch on them (Keras 3 rejects Keras variables there)" in functions["train_step"], name
        assert "use keras.ops, not TensorFlow's tf ops" in functions["build_model"], name
        assert "comes from tf.shape(y_true)[0]" in functions["loss_fn"], name
