"""What the checks share: the `graded` mark, failures without tracebacks, the grader's
inputs, and the calls that run a submission's function in the sandbox.

Everything here runs in the grader's process; only what goes through `Sandbox.call` runs
the submission. The grader's inputs come from the grader's own tree (its data/), never
from the submission.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass

import numpy as np
import pytest

from hri.parts import part_named
from utils import goals, load_data, obs_sizes

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TRAIN_FILES = {"IL": "train_il.py", "ILDIST": "train_ildist.py", "CoIL": "train_coil.py"}
FLOAT32_TOLERANCE = dict(rtol=1e-4, atol=1e-5)  # a float32 computation against float64
POSTERIOR_TOLERANCE = dict(rtol=1e-6, atol=1e-9)  # NumPy in float64 on both sides


def graded(points: float, part: str | None = None, number: str | None = None):
    """Mark a check worth `points`, of the part `part` (an id of hri.parts.PARTS) or, for a
    check of no part (the policies), of the handout's problem `number`. The check's
    docstring's first line is its name in the results."""
    if part is not None:
        number = number or part_named(part).number
    return pytest.mark.graded(points=points, part=part, number=number)


class CheckFailed(AssertionError):
    """A check's verdict: its message is what the student reads."""


def require(condition, message: str):
    if not condition:
        raise CheckFailed(message)


@dataclass
class Outcome:
    """What a shared computation gave (several checks judge one sandbox call): its value,
    or the error that each of those checks then reports."""
    value: object = None
    error: BaseException | None = None

    def get(self):
        if self.error is not None:
            raise self.error
        return self.value


def attempt(compute) -> Outcome:
    try:
        return Outcome(compute())
    except AssertionError as err:
        return Outcome(error=err)
    except Exception as err:  # a SandboxError, mostly: the same message for every check
        return Outcome(error=err)


# ---- the grader's inputs --------------------------------------------------------------------
def demonstrations(scenario: str, rows: int, seed: int, goal: str = "all"):
    """`rows` rows drawn (seeded) from the grader's demonstrations: observations (rows,
    obs_size) float32, actions (rows, 2) float32 and, for goal 'all', each row's goal."""
    data = load_data(scenario, goal, os.path.join(ROOT, "data"))
    pick = np.random.default_rng(seed).choice(len(data["x_train"]), size=rows, replace=False)
    commands = data["u_train"][pick] if goal == "all" else None
    return data["x_train"][pick], data["y_train"][pick], commands


def off_path_observations(scenario: str, rows: int, seed: int) -> np.ndarray:
    """`rows` observations whose columns are each drawn on their own, uniformly between the
    least and the largest value of the scenario's demonstrations: places no demonstration
    went (a position off every path, a heading or a speed no driver had there), within the
    range where an observation means something. Beyond it a raw input grows without bound,
    and with it what any unnormalized network gives."""
    data = load_data(scenario, "all", os.path.join(ROOT, "data"))["x_train"]
    low, high = data.min(axis=0), data.max(axis=0)
    return np.random.default_rng(seed).uniform(low, high, size=(rows, len(low))).astype(np.float32)


def action_errors(rows: int, seed: int) -> np.ndarray:
    """(rows, 2) prediction errors of a typical size for each action: steering ~0.1, throttle ~0.3."""
    rng = np.random.default_rng(seed)
    return (rng.normal(size=(rows, 2)) * [0.1, 0.3]).astype(np.float32)


def random_gaussians(rng, rows: int, num_goals: int):
    """Means (rows, G, 2) and positive definite covariances (rows, G, 2, 2) of the sizes
    the ILDIST networks give: standard deviations 0.01-0.5, correlations up to +-0.9."""
    means = rng.normal(size=(rows, num_goals, 2)) * [0.2, 0.6]
    std = np.exp(rng.uniform(np.log(0.01), np.log(0.5), size=(rows, num_goals, 2)))
    rho = rng.uniform(-0.9, 0.9, size=(rows, num_goals))
    covariances = np.empty((rows, num_goals, 2, 2))
    covariances[..., 0, 0] = std[..., 0] ** 2
    covariances[..., 1, 1] = std[..., 1] ** 2
    covariances[..., 0, 1] = covariances[..., 1, 0] = rho * std[..., 0] * std[..., 1]
    return means, covariances


# ---- build_model ----------------------------------------------------------------------------
# A network's behaviour that its initial weights cannot show (branches that start
# identical: layers sharing one unseeded initializer instance) is judged after this much
# training on the grader's demonstrations, with the grader's loss and Adam.
FIT_STEPS, FIT_LR, FIT_ROWS = 30, 3e-3, 512


@dataclass
class Network:
    inputs: list  # the model's input shapes
    output_shapes: list
    outputs: list  # its output on each batch (after the fit, where there is one)
    untrained: list | None = None  # before the fit
    saturated: list | None = None  # per batch, the share of its tanh and sigmoid units at a bound


def network_outputs(sandbox, kind: str, scenario: str, x_train, batches, seed: int = 0,
                    fit: bool = False) -> Network:
    """Build `kind`'s network in the sandbox (build_model(x_train, scenario, name), Keras
    seeded by `seed`) and run it on each batch: a batch is (obs,) or, for CoIL, (obs, u).
    With `fit`, run it again after FIT_STEPS steps of training (coursekit.worker.fit_briefly)
    on FIT_ROWS of the scenario's demonstrations of every goal (CoIL: commanded by their goal)."""
    arrays = [np.asarray(x_train, np.float32)]
    if fit:
        obs, actions, u = demonstrations(scenario, FIT_ROWS, seed + 1000, "all")
        arrays += [obs] + ([u.astype(np.int32)] if kind == "CoIL" else []) + [actions]
    for batch in batches:
        arrays.append(np.asarray(batch[0], np.float32))
        if kind == "CoIL":
            arrays.append(np.asarray(batch[1], np.int32))
    goal = "all" if kind == "CoIL" else goals[scenario][0]
    replies = len(batches) * (2 if fit else 1)
    info, outputs = sandbox.call("network", arrays, script=TRAIN_FILES[kind], function="build_model",
                                 replies=replies, scenario=scenario, seed=seed,
                                 name=f"{scenario}_{goal}_{kind}",
                                 fit_steps=FIT_STEPS if fit else 0, lr=FIT_LR)
    require(len(outputs) == replies, "build_model's network gave no output for some batches")
    inputs, shapes = (reported_shapes(info, key, "build_model's network") for key in ("inputs", "outputs"))
    saturated = reported_shares(info, "saturated", len(batches))
    if fit:
        return Network(inputs, shapes, outputs[len(batches):], outputs[:len(batches)], saturated)
    return Network(inputs, shapes, outputs, saturated=saturated)



MOST_TENSORS = 8  # a model's inputs or outputs, and the dimensions of each, at most


def reported_shapes(info: dict, key: str, what: str) -> list[list[int | None]]:
    """info[key] of a sandbox reply, the shapes of a model's inputs or outputs: a list of
    lists of sizes (int, or None for the batch). The reply comes from the submission's
    process, so anything else in its place is the submission's failure, said as such."""
    value = info.get(key, [])

    def is_size(size):
        return size is None or (type(size) is int and 0 <= size < 2 ** 31)

    if not (isinstance(value, list) and len(value) <= MOST_TENSORS
            and all(isinstance(shape, list) and len(shape) <= MOST_TENSORS
                    and all(is_size(size) for size in shape) for shape in value)):
        raise CheckFailed(f"{what}: the submission's process reported the model's {key} as "
                          f"{json.dumps(value)[:120]}, not a list of shapes")
    return value


def reported_shares(info: dict, key: str, count: int) -> list | None:
    """info[key] of a sandbox reply, `count` shares between 0 and 1, or None where the reply
    holds anything else: a diagnosis of the submission's process, which only words a message."""
    value = info.get(key)
    if (isinstance(value, list) and len(value) == count
            and all(type(share) in (int, float) and 0 <= share <= 1 for share in value)):
        return value
    return None


def require_inputs(kind: str, scenario: str, inputs):
    obs_size = obs_sizes[scenario]
    if kind == "CoIL":
        require(len(inputs) == 2 and inputs[0][-1:] == [obs_size],
                f"the network takes inputs {inputs}; CoIL's takes [obs (N, {obs_size}), u (N,)]: "
                "the observation and the command")
    else:
        require(len(inputs) == 1 and inputs[0][-1:] == [obs_size],
                f"the network takes inputs {inputs}; it should take observations (N, {obs_size})")


def require_actions(outputs, rows: int, columns: int, what: str):
    require(outputs.shape == (rows, columns),
            f"{what}: the network gave an array of shape {outputs.shape} for {rows} "
            f"observations; expected ({rows}, {columns})")
    require(np.all(np.isfinite(outputs)), f"{what}: the network gave values that are not finite")


def require_covariances(outputs, what: str):
    """Columns 2..5 of ILDIST outputs, the covariance row-major: symmetric, positive definite."""
    s11, s12, s21, s22 = (outputs[:, k] for k in range(2, 6))
    asymmetric = np.abs(s12 - s21) > 1e-5 * (1 + np.abs(s12))
    if asymmetric.any():
        raise CheckFailed(f"{what}: the covariance [[S11, S12], [S21, S22]] (columns 2..5) is not "
                          f"symmetric: S12 = {s12[asymmetric][0]:.6g}, S21 = {s21[asymmetric][0]:.6g}")
    determinant = s11 * s22 - s12 * s21
    bad = (s11 <= 0) | (s22 <= 0) | (determinant <= 0)
    if bad.any():
        raise CheckFailed(f"{what}: {int(bad.sum())} of {len(bad)} covariances are not positive "
                          f"definite (need S11 > 0 and det > 0; for example S = "
                          f"{np.round(outputs[bad][0, 2:6], 6).tolist()}): build it as A A^T, plus "
                          "a small floor on the diagonal")


# A network whose bounded units are mostly saturated is told so: where at least this share
# of its tanh and sigmoid units sits exactly at a bound, saturation is why nothing changes.
SATURATED = 0.5


def saturation_cause(saturated) -> str | None:
    """Why a network's action hardly changes, where its units' saturation (a share, or
    None) is the cause; None where it is not."""
    if saturated is None or saturated < SATURATED:
        return None
    return (f"{saturated:.1%} of its tanh and sigmoid units are saturated on these observations "
            "(exactly at +-1, or at 0 or 1), where their gradient is 0 and nothing of the "
            "observation gets through: raw observations are large (lanechange's x is 37-43, the "
            "intersection's y up to 117); normalize them first (features.observation_features), "
            "or give the first layer kernels that keep its units off their bounds")


def require_depends_on_observation(outputs, what: str, saturated: float | None = None):
    """The action (a Gaussian's mean) changes with the observation, in both its columns;
    `saturated` (the share of the network's bounded units at a bound there) words why not."""
    spread = np.ptp(outputs[:, :2], axis=0)
    cause = saturation_cause(saturated) or "does the network read its input?"
    require(np.all(spread > 1e-6),
            f"{what}: the action is the same for every observation (its spread over {len(outputs)} "
            f"observations is {spread.tolist()}): {cause}")


def require_rows_alone(batch_outputs, single_outputs, what: str):
    require(np.allclose(batch_outputs[:len(single_outputs)], single_outputs, rtol=1e-4, atol=1e-5),
            f"{what}: the first rows' outputs change with the rest of the batch: each "
            "observation's action should depend on that observation only")


# ---- loss_fn --------------------------------------------------------------------------------
def loss_values(sandbox, kind: str, pairs):
    """loss_fn(y_true, y_pred) of each (y_true, y_pred) pair, run as training runs it (in a
    tf.function): [(value, gradient with respect to y_pred)]."""
    arrays = []
    for y_true, y_pred in pairs:
        arrays += [np.asarray(y_true, np.float32), np.asarray(y_pred, np.float32)]
    _, results = sandbox.call("loss", arrays, script=TRAIN_FILES[kind], function="loss_fn",
                              replies=2 * len(pairs))
    require(len(results) == 2 * len(pairs), "loss_fn gave no value for some batches")
    return list(zip(results[0::2], results[1::2]))


def scalar(value, what: str = "loss_fn") -> float:
    require(value.size == 1, f"{what} returned an array of shape {value.shape}; it should return "
                             "one number, the batch's loss (is a mean over the wrong axis?)")
    number = float(value.reshape(-1)[0])
    require(np.isfinite(number), f"{what} returned {number}")
    return number


# ---- train_step -----------------------------------------------------------------------------
HIDDEN_UNITS = 16


def reference_weights(obs_size: int, command: bool, seed: int):
    """The initial weights (W1, b1, W2, b2) of coursekit.worker.reference_network."""
    rng = np.random.default_rng(seed)
    inputs = obs_size + (3 if command else 0)
    limit1, limit2 = np.sqrt(6 / (inputs + HIDDEN_UNITS)), np.sqrt(6 / (HIDDEN_UNITS + 2))
    return [rng.uniform(-limit1, limit1, (inputs, HIDDEN_UNITS)), np.zeros(HIDDEN_UNITS),
            rng.uniform(-limit2, limit2, (HIDDEN_UNITS, 2)), np.zeros(2)]


def reference_actions(weights, obs, u=None) -> np.ndarray:
    """coursekit.worker.reference_network(weights) on a batch, in NumPy."""
    features = obs if u is None else np.concatenate([obs, np.eye(3)[u]], axis=1)
    hidden = np.maximum(features @ weights[0] + weights[1], 0.0)
    return hidden @ weights[2] + weights[3]


def log_cosh(error) -> np.ndarray:
    """log(cosh(error)), elementwise, without overflow."""
    return np.logaddexp(error, -error) - np.log(2.0)


def grader_loss_rows(predictions, targets) -> np.ndarray:
    """Each row's term of coursekit.worker.reference_loss (the log-cosh of each action's
    error, averaged over the two actions; a Gaussian policy's extra columns are ignored)."""
    error = np.asarray(predictions, np.float64)[:, :2] - np.asarray(targets, np.float64)
    return np.mean(log_cosh(error), axis=1)


def grader_loss(predictions, targets) -> float:
    """coursekit.worker.reference_loss in NumPy: grader_loss_rows summed over the rows."""
    return float(np.sum(grader_loss_rows(predictions, targets)))


def reference_loss(weights, obs, u, targets) -> float:
    """coursekit.worker.reference_loss of reference_network(weights) on a batch, in NumPy."""
    return grader_loss(reference_actions(weights, obs, u), targets)


@dataclass
class StepRun:
    initial: list
    final: list
    losses: np.ndarray
    batch: tuple  # (obs, u or None, targets)
    lr: float


def train_steps(sandbox, kind: str, steps: int, lr: float, seed: int) -> StepRun:
    """`steps` calls of the submission's train_step(model, optimizer, loss_fn, inputs,
    targets) on the grader's network (coursekit.worker.reference_network), its loss and
    Adam at `lr`, on one fixed batch of standardized observations, compiled in a
    tf.function as fit compiles its epochs."""
    scenario, command = "intersection", kind == "CoIL"
    obs, targets, u = demonstrations(scenario, 256, seed, "all")
    obs = ((obs - obs.mean(axis=0)) / (obs.std(axis=0) + 1e-6)).astype(np.float32)
    # float32, as the network holds them, so that an unmoved weight compares equal
    weights = [w.astype(np.float32).astype(np.float64) for w in reference_weights(obs.shape[1], command, seed)]
    arrays = [w.astype(np.float32) for w in weights] + [obs] + ([u] if command else []) + [targets]
    _, results = sandbox.call("train", arrays, script=TRAIN_FILES[kind], function="train_step",
                              replies=5, steps=steps, lr=lr, command=command)
    require(len(results) == 5 and [r.shape for r in results[1:]] == [w.shape for w in weights],
            "train_step left the network with weights of other shapes")
    return StepRun(weights, results[1:], results[0],
                   (obs.astype(np.float64), u if command else None, targets.astype(np.float64)), lr)


def loss_at(run: StepRun, weights) -> float:
    obs, u, targets = run.batch
    return reference_loss(weights, obs, u, targets)


# ---- goal_posterior and robot_action ----------------------------------------------------------
def call_function(sandbox, script: str, function: str, arrays, **keywords) -> np.ndarray:
    _, results = sandbox.call("function", [np.asarray(a, np.float64) for a in arrays],
                              script=script, function=function, replies=1, keywords=keywords)
    return results[0]


def normalized(posterior, shape, what: str) -> np.ndarray:
    """The posterior's rows divided by their sums, for the checks that read only what a
    normalization cannot change (the argmax, the ratios between goals): a slip in the
    normalization costs the normalization check's points alone (require_distributions).
    Requires the shape, finite values, none negative and every row's sum positive."""
    posterior = np.asarray(posterior, np.float64)
    require(posterior.shape == shape,
            f"{what}: goal_posterior returned shape {posterior.shape}; expected {shape} "
            "(one probability per observation and goal)")
    require(np.all(np.isfinite(posterior)), f"{what}: goal_posterior returned values that are not finite")
    negative = posterior < -1e-12
    if negative.any():
        raise CheckFailed(f"{what}: goal_posterior returned negative values, e.g. "
                          f"{posterior[negative][0]:.6g}: a probability is never below 0")
    sums = posterior.sum(axis=-1, keepdims=True)
    empty = ~(np.isfinite(sums) & (sums > 0))
    if empty.any():
        raise CheckFailed(f"{what}: {int(empty.sum())} of {empty.size} rows give every goal "
                          f"probability 0 (row {int(np.argmax(empty.reshape(-1)))} sums to "
                          f"{sums[empty][0]:.6g}): have the densities underflowed? Compute in "
                          "log space (log-sum-exp)")
    return np.clip(posterior, 0.0, None) / sums


def require_distributions(posterior, shape, what: str):
    """The posterior's rows are distributions over the goals: values in [0, 1] summing to 1."""
    normalized(posterior, shape, what)
    above = posterior > 1 + 1e-9
    if above.any():
        raise CheckFailed(f"{what}: goal_posterior returned values above 1, e.g. "
                          f"{posterior[above][0]:.6g}: a probability (normalize over the goals)")
    sums = posterior.sum(axis=-1)
    require(np.allclose(sums, 1.0, atol=1e-9),
            f"{what}: the rows do not sum to 1 (one sums to {sums[np.argmax(np.abs(sums - 1))]:.6g}): "
            "each row is a distribution over the goals (normalize it)")


def require_close(got, expected, what: str, **tolerance):
    tolerance = tolerance or POSTERIOR_TOLERANCE
    got, expected = np.asarray(got, np.float64), np.asarray(expected, np.float64)
    require(got.shape == expected.shape, f"{what}: shape {got.shape}, expected {expected.shape}")
    close = np.isclose(got, expected, **tolerance)
    if not close.all():
        index = tuple(np.argwhere(~close)[0])
        row = index[0]
        raise CheckFailed(f"{what}: {int((~close).sum())} of {close.size} values differ; row {row} "
                          f"is {np.round(got[row], 6).tolist()}, expected "
                          f"{np.round(expected[row], 6).tolist()}")


# ---- submitted policies ---------------------------------------------------------------------
def policy_act(sandbox, name: str, kind: str, scenario: str, command: int | None = None):
    """The submitted policies/<name>.keras, loaded in the sandbox (Keras' safe mode) and
    checked against the scenario, as an `act` for hri.evaluation.rollout."""
    from hri.evaluation import POLICY_OUTPUTS

    path = os.path.join(sandbox.tree, "policies", name + ".keras")
    require(os.path.isfile(path), f"policies/{name}.keras is not in the submission")
    info, _ = sandbox.call("policy", [], function=name, replies=0, name=name)
    inputs, outputs = (reported_shapes(info, key, f"policies/{name}.keras") for key in ("inputs", "outputs"))
    obs_size, columns = obs_sizes[scenario], POLICY_OUTPUTS[kind]
    expected = f"[obs (N, {obs_size}), u (N,)]" if kind == "CoIL" else f"obs (N, {obs_size})"
    require(len(inputs) == (2 if kind == "CoIL" else 1) and inputs[0][-1:] == [obs_size]
            and len(outputs) == 1 and outputs[0][-1:] == [columns],
            f"policies/{name}.keras takes {inputs} and gives {outputs}; a{'n' * kind.startswith('I')} "
            f"{kind} policy for {scenario} takes {expected} and gives (N, {columns})")

    def act(obs):
        arrays = [np.asarray(obs, np.float32)]
        if command is not None:
            arrays.append(np.full(len(obs), command, dtype=np.int32))
        _, (result,) = sandbox.call("policy", arrays, function=name, replies=1, name=name)
        require(result.shape == (len(obs), columns),
                f"policies/{name}.keras gave shape {result.shape} for {len(obs)} observations")
        action = result[:, :2]  # a Gaussian policy drives with its mean, as test_ildist.py does
        finite = np.isfinite(action).all(axis=1)
        if not finite.all():  # the submission's network, not the simulator, gave it
            row = int(np.argmin(finite))
            raise CheckFailed(f"policies/{name}.keras gave the non-finite action "
                              f"{action[row].tolist()} for the observation "
                              f"{np.round(obs[row], 3).tolist()}")
        return action

    return act


def success_line(result, bar: float) -> str:
    from hri.evaluation import wilson_interval

    low, high = wilson_interval(result.successes, result.episodes)
    return (f"succeeded in {result.successes} of {result.episodes} episodes (95% interval "
            f"[{low:.3f}, {high:.3f}]; the bar: {bar:.2f})")


def meets(result, bar: float) -> bool:
    """Whether a success rate may be at the bar: the 95% Wilson interval reaches it, so that
    a policy fails only where the episodes show it falls short."""
    from hri.evaluation import wilson_interval

    return wilson_interval(result.successes, result.episodes)[1] >= bar


# ---- fresh inputs: rows a brief fit did not see, and what a network learns from it ----------
# A network earns its model points by what a trained network does on rows it did not see:
# its loss (the grader's log-cosh) falls to at most LEARN_FALL of its loss before the fit
# (measured: 0.02-0.55 for the handout's networks, raw-input, tanh and wider-deeper ones
# included; 1.0 frozen), and each action varies over the observations by at least
# LEARN_SPREAD of the demonstrations' own spread, before or after the fit (measured: 0.25
# and more with Glorot weights; 0.05 at most with kernels near 0, whose units stay alike).
LEARN_FALL, LEARN_SPREAD, UNSEEN_ROWS = 0.8, 0.1, 256


def unseen_demonstrations(scenario: str, rows: int, seed: int, fit_seed: int):
    """`rows` rows of the scenario's demonstrations of every goal (observations, actions,
    goals) among those that network_outputs(..., seed=fit_seed, fit=True) does not train on
    (its FIT_ROWS, drawn as `demonstrations` draws them with fit_seed + 1000)."""
    data = load_data(scenario, "all", os.path.join(ROOT, "data"))
    count = len(data["x_train"])
    seen = np.random.default_rng(fit_seed + 1000).choice(count, size=FIT_ROWS, replace=False)
    pick = np.random.default_rng(seed).choice(np.setdiff1d(np.arange(count), seen), size=rows,
                                              replace=False)
    return data["x_train"][pick], data["y_train"][pick], data["u_train"][pick]


def require_learns(untrained, trained, actions, what: str, commands=None, saturated=None):
    """A network's outputs on unseen rows before and after the brief fit (network_outputs
    with `fit`) against those rows' actions: the grader's loss falls by LEARN_FALL, and the
    action varies with the observation as a network's does (LEARN_SPREAD; CoIL: among the
    rows of one command, so that the commands' own differences do not count). `saturated`,
    the share of the network's bounded units at a bound on those rows, words why not."""
    def loss(outputs):
        return float(np.mean(grader_loss_rows(outputs, actions)))

    def spread_of(values):
        groups = [values] if commands is None else [values[commands == g] for g in np.unique(commands)]
        return np.mean([group[:, :2].std(axis=0) for group in groups], axis=0)

    before, after = loss(untrained), loss(trained)
    require(after <= LEARN_FALL * before,
            f"{what}: after {FIT_STEPS} training steps (Adam, the grader's log-cosh loss) the "
            f"loss on {len(actions)} rows the training did not see went from {before:.4g} to "
            f"{after:.4g}, not down to {LEARN_FALL:g} of it: a network learns; "
            + (saturation_cause(saturated) or "are its layers trainable, and does it read the observation?"))
    spread = np.maximum(spread_of(untrained), spread_of(trained)) / (spread_of(actions) + 1e-12)
    require(np.all(spread >= LEARN_SPREAD),
            f"{what}: the action (steering, throttle) varies over {len(actions)} observations "
            f"by {np.round(spread, 4).tolist()} of the demonstrations' own spread at most, "
            f"before and after a brief training; a network's varies by {LEARN_SPREAD:g} of it "
            "or more: " + (saturation_cause(saturated) or "are the kernels near 0? Initialize them "
                                                        "with keras.initializers.GlorotUniform() "
                                                        "(Problem 1(ii))"))


def require_policy_reads_observations(act, scenario: str, goal: str, name: str, seed: int):
    """A policy's action (`act`, support.policy_act's) changes with the observation: over
    UNSEEN_ROWS of the goal's demonstrations, its steering or its throttle varies by at
    least LEARN_SPREAD of the demonstrations' own spread (a constant action: by 0)."""
    obs, actions, _ = demonstrations(scenario, UNSEEN_ROWS, seed, goal)
    got = np.asarray(act(obs), np.float64)
    spread = got.std(axis=0) / (actions.std(axis=0) + 1e-12)
    require(np.all(np.isfinite(spread)) and np.max(spread) >= LEARN_SPREAD,
            f"policies/{name}.keras gives much the same action whatever it observes: over "
            f"{len(obs)} observations of {scenario} {goal} its steering and throttle vary by "
            f"{np.round(spread, 4).tolist()} of the demonstrations' spread (at least "
            f"{LEARN_SPREAD:g} of it in one of them, for a policy that reads its observation)")
