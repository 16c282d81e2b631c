"""coursekit's graded checks on fresh inputs: an answer hard-coded on the visible worked
examples earns their points and nothing more, networks must learn, policies must read
their observation (called through a sandbox, no whole grade)."""
from __future__ import annotations

import os

import numpy as np
import pytest

from conftest import mutated
from coursekit.checks import policies, problem4, training
from coursekit.checks.support import CheckFailed
from coursekit.checks.test_gaussian_policy import WORKED_NLL, WORKED_SEED
from coursekit.sandbox import Sandbox
from coursekit.starter import make_starter
from test_coursekit_checks import check_scores, graded_checks


def appended(tree, name: str, code: str):
    """Redefine functions of the file `name`: code at its end replaces the earlier ones."""
    with open(os.path.join(tree, name), "a", encoding="utf-8") as file:
        file.write("\n\n" + code)


def literal(value) -> str:
    return repr(np.asarray(value, np.float64).tolist())


def hard_coded_posterior() -> str:
    """goal_posterior: the worked examples' answers, the Mahalanobis-nearest goal's one-hot elsewhere."""
    worked = [(problem4.POSTERIOR_THREE_GOALS, problem4.POSTERIOR_THREE_GOALS_EXPECTED),
              (problem4.POSTERIOR_TWO_GOALS, problem4.POSTERIOR_TWO_GOALS_EXPECTED)]
    cases = ", ".join(f"({literal(a)}, {literal(expected)})" for (a, _, _), expected in worked)
    return f'''import numpy as _np
_WORKED = [{cases}]
def goal_posterior(actions, means, covariances):
    actions, means, covariances = (_np.asarray(x, _np.float64) for x in (actions, means, covariances))
    for worked, answer in _WORKED:
        if actions.shape == _np.shape(worked) and _np.allclose(actions, worked):
            return _np.array(answer)
    d = actions[:, None, :] - means
    distance = _np.einsum("ngi,ngi->ng", d, _np.linalg.solve(covariances, d[..., None])[..., 0])
    return _np.eye(means.shape[1])[distance.argmin(axis=1)]
'''


def hard_coded_robot() -> str:
    worked = [(problem4.ROBOT, problem4.ROBOT_EXPECTED), (problem4.ROBOT_INSIDE, problem4.ROBOT_INSIDE_EXPECTED)]
    cases = ", ".join(f"({literal(P)}, {literal(expected)})" for (P, _, _), expected in worked)
    return f'''import numpy as _np
_WORKED_ROBOT = [{cases}]
def robot_action(P, optimal, expected, steering_limit=0.05, throttle_limit=0.0):
    P = _np.asarray(P, _np.float64)
    for worked, answer in _WORKED_ROBOT:
        if P.shape == _np.shape(worked) and _np.allclose(P, worked):
            return _np.array(answer)
    return _np.zeros((len(P), 2))
'''


def hard_coded_nll() -> str:
    """loss_fn: the worked batches' negative log-likelihoods, 0 elsewhere (no gradient)."""
    batches = training.gaussian_batches(WORKED_SEED, 3, 4)
    cases = ", ".join(f"({literal(y)}, {value!r})" for (y, _), value in zip(batches, WORKED_NLL))
    return f'''import numpy as _np
_WORKED = [{cases}]
def _lookup(y_true):
    for worked, value in _WORKED:
        if y_true.shape == _np.shape(worked) and _np.allclose(y_true, worked, atol=1e-6):
            return _np.float32(value)
    return _np.float32(0.0)
def loss_fn(y_true, y_pred):
    import tensorflow as tf
    return tf.reshape(tf.numpy_function(_lookup, [y_true], tf.float32), [])
'''


@pytest.mark.slow
def test_answers_hard_coded_on_the_worked_examples_earn_only_their_points(workspace):
    """The density, the posterior and the robot's action hard-coded on the visible worked
    examples (a nearest-goal one-hot or zeros elsewhere): the worked examples' own checks
    pay, no other check of those parts does, hidden ones included."""
    tree = make_starter(os.path.join(workspace, "hard-coded"), blank=set())
    appended(tree, "intent_inference.py", hard_coded_posterior())
    appended(tree, "shared_autonomy.py", hard_coded_posterior() + "\n\n" + hard_coded_robot())
    appended(tree, "train_ildist.py", hard_coded_nll())
    parts = {"intent_posterior", "sa_posterior", "sa_robot_action", "ildist_loss"}
    scores, failures = check_scores(tree, parts, workspace)
    # the worked examples' own checks: 2 (intent), 1 (sa posterior), 3 (robot), 3 + 1 (density)
    assert scores == {"intent_posterior": (2, 11), "sa_posterior": (1, 4), "sa_robot_action": (3, 12),
                      "ildist_loss": (4, 8)}, (scores, failures)
    hidden = {f"{check.__module__}.{check.__name__}" for check, _, _ in graded_checks(parts)
              if check.__module__.startswith("coursekit.grader.hidden")}
    assert hidden <= set(failures), sorted(hidden - set(failures))
    outputs = " ".join(failures.values())
    assert "Bayes' rule weighs every goal by its density P(a | o, g), it does not pick one" in outputs
    assert "the robot does not steer at the limit" in outputs


@pytest.mark.slow
def test_networks_with_kernels_near_zero_fail_the_model_checks(workspace):
    """1e-4 kernels (the handout's layers, every unit alike): the shapes and the spread
    above 1e-6 are there, the learning is not; no model check pays."""
    tree = make_starter(os.path.join(workspace, "tiny-kernels"), blank=set())
    for name, count in (("train_il.py", 3), ("train_ildist.py", 4), ("train_coil.py", 4)):
        path = os.path.join(tree, name)
        with open(path, encoding="utf-8") as file:
            text = file.read()
        assert text.count("keras.initializers.GlorotUniform()") >= count, name
        with open(path, "w", encoding="utf-8") as file:
            file.write(text.replace("keras.initializers.GlorotUniform()", "keras.initializers.Constant(1e-4)"))
    scores, failures = check_scores(tree, {"il_model", "ildist_model", "coil_model"}, workspace)
    assert all(got == 0 for got, _ in scores.values()), (scores, failures)
    assert "of the demonstrations' own spread at most" in " ".join(failures.values())


CONSTANT_POLICY = '''
import json, sys
import keras
for path, obs_size, columns, command in json.loads(sys.argv[1]):
    obs = keras.Input(shape=(obs_size,), name="obs")
    inputs = [obs, keras.Input(shape=(), dtype="int32", name="u")] if command else obs
    bias = [0.0, 0.8] + ([0.01, 0.0, 0.0, 0.01] if columns == 6 else [])
    action = keras.layers.Dense(columns, kernel_initializer="zeros",
                                bias_initializer=keras.initializers.Constant(bias))(obs)
    keras.Model(inputs, action).save(path)
'''


@pytest.mark.slow
def test_a_policy_that_ignores_its_observation_scores_zero(workspace, tmp_path):
    """[0, 0.8] whatever the policy observes drives 'straight' often: every policy check,
    visible and hidden, says it ignores its observation, before any episode."""
    import json
    import subprocess
    import sys

    from coursekit.checks.test_policies import BAR, SEEDS
    from coursekit.grader.hidden.grader import EPISODE_SEEDS
    from hri.evaluation import POLICY_OUTPUTS
    from hri.policy_files import policy_name
    from utils import obs_sizes

    tree = make_starter(os.path.join(workspace, "constant-policies"), blank=set())
    os.makedirs(os.path.join(tree, "policies"), exist_ok=True)
    script = tmp_path / "constant_policy.py"
    script.write_text(CONSTANT_POLICY)
    files = {policy_name(scenario, goal, kind): (obs_sizes[scenario], POLICY_OUTPUTS[kind], kind == "CoIL")
             for kind, scenario, goal, _ in policies.POLICIES}
    specs = [(os.path.join(tree, "policies", name + ".keras"), *spec) for name, spec in files.items()]
    done = subprocess.run([sys.executable, str(script), json.dumps(specs)], capture_output=True, text=True,
                          timeout=300)  # one process: TensorFlow loads once
    assert done.returncode == 0, done.stderr[-2000:]
    with Sandbox(tree, base=workspace) as box:
        for kind, scenario, goal, _ in policies.POLICIES:
            for seeds, bar in ((SEEDS, BAR), (EPISODE_SEEDS, 0.9)):
                with pytest.raises(CheckFailed, match="much the same action whatever it observes"):
                    policies.success(box, kind, scenario, goal, seeds, bar, lambda *args: None)
