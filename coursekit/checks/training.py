"""The checks of the three train scripts' parts (network, loss, training step), written once
for IL, ILDIST and CoIL; the check modules (visible and hidden) call them.

Each runs the submission's function in the sandbox on the grader's inputs and judges the
answer here: the network on the grader's observations; the loss by the properties any
right answer has (IL's and CoIL's: a mean over the rows, 0 for a perfect prediction, more
for larger errors) or against the Gaussian likelihood (ILDIST: the visible checks state
the negative log-likelihood of their worked batches as numbers; the hidden checks compute
it on the grader's side); the step on the grader's own network and loss, so that no part
leans on another being right. The loss and the step run as training runs them, traced
with an unknown batch size.
"""
from __future__ import annotations

import numpy as np

from coursekit.checks import support
from coursekit.checks.support import require
from hri.evaluation import POLICY_OUTPUTS
from utils import goals

BATCH = 64


def _observations(kind: str, scenario: str, seed: int):
    x_train, _, _ = support.demonstrations(scenario, 2048, seed)
    obs, _, _ = support.demonstrations(scenario, BATCH, seed + 1)
    return x_train, obs


# ---- build_model ----------------------------------------------------------------------------
def network_shapes(sandbox, kind: str, scenario: str = "intersection", seed: int = 0):
    """The network takes the scenario's observations (CoIL: and a command) and gives, per
    observation, the action (IL, CoIL) or the mean and a positive definite covariance, and
    it learns: after a brief training (support.FIT_STEPS) its loss on rows it did not see
    falls and its action varies with the observation (support.require_learns), so that the
    shapes alone earn nothing."""
    x_train, obs = _observations(kind, scenario, 100 + seed)
    commands = np.arange(BATCH) % len(goals[scenario])
    unseen = support.unseen_demonstrations(scenario, support.UNSEEN_ROWS, 150 + seed, seed)
    batches = [(obs, commands), (obs[:1], commands[:1]), (obs, np.zeros(BATCH)), unseen[0::2]]
    network = support.network_outputs(sandbox, kind, scenario, x_train, batches, seed, fit=True)
    outputs, single, one_command, _ = network.outputs
    support.require_inputs(kind, scenario, network.inputs)
    columns = POLICY_OUTPUTS[kind]
    support.require_actions(outputs, BATCH, columns, f"{BATCH} {scenario} observations")
    support.require_actions(single, 1, columns, f"one {scenario} observation")
    if kind == "ILDIST":
        support.require_covariances(outputs, f"{BATCH} {scenario} observations")
    support.require_depends_on_observation(one_command, f"{BATCH} {scenario} observations",
                                           saturated_on(network, 2))
    support.require_learns(network.untrained[3], network.outputs[3], unseen[1], f"{scenario} demonstrations",
                           unseen[2] if kind == "CoIL" else None, saturated_on(network, 3))


def saturated_on(network, batch: int) -> float | None:
    """The share of the network's tanh and sigmoid units at a bound on batch `batch` (after
    the fit), where the sandbox could tell it."""
    return None if network.saturated is None else network.saturated[batch]


def network_behaviour(sandbox, kind: str, scenario: str, seed: int) -> str:
    """After a brief training (support.FIT_STEPS): the network learns (support.require_learns,
    on rows it did not see), the action depends on the observation, each row on its own
    observation only, at any batch size; a Gaussian's covariance stays positive definite off
    the demonstrations' paths, within their range (support.off_path_observations); CoIL's
    rows each follow their own command. Returns a note for the results ("" when there is
    none)."""
    x_train, obs = _observations(kind, scenario, 200 + seed)
    off_path = support.off_path_observations(scenario, BATCH, seed)
    num_goals = len(goals[scenario])
    mixed = np.random.default_rng(seed).integers(num_goals, size=BATCH)
    unseen = support.unseen_demonstrations(scenario, support.UNSEEN_ROWS, 250 + seed, seed)
    batches = [(obs, mixed), (obs[:3], mixed[:3]), (off_path, mixed), unseen[0::2]]
    if kind == "CoIL":
        batches += [(obs, np.full(BATCH, g)) for g in range(num_goals)]
    network = support.network_outputs(sandbox, kind, scenario, x_train, batches, seed, fit=True)
    outputs = network.outputs[:3] + network.outputs[4:]  # the unseen rows' are judged apart
    support.require_learns(network.untrained[3], network.outputs[3], unseen[1], f"{scenario} demonstrations",
                           unseen[2] if kind == "CoIL" else None, saturated_on(network, 3))
    support.require_inputs(kind, scenario, network.inputs)
    columns = POLICY_OUTPUTS[kind]
    off_path_rows = "observations off the demonstrations' paths, within their range"
    for result, rows, what in zip(outputs, (BATCH, 3, BATCH),
                                  ("observations", "three observations", off_path_rows)):
        support.require_actions(result, rows, columns, what)
    # one command for every row (CoIL), so that the command's changes are not the observation's
    support.require_depends_on_observation(outputs[3] if kind == "CoIL" else outputs[0],
                                           f"{scenario} observations",
                                           saturated_on(network, 4 if kind == "CoIL" else 0))
    support.require_rows_alone(outputs[0], outputs[1], f"{scenario} observations")
    if kind == "ILDIST":
        support.require_covariances(outputs[2], f"{scenario} {off_path_rows}")
    if kind != "CoIL":
        return ""
    note = commands_judged(network.untrained[4:], outputs[3:], scenario)
    each = np.stack(outputs[3:], axis=1)[np.arange(BATCH), mixed]  # row i under command u_i
    require(np.allclose(outputs[0], each, rtol=1e-4, atol=1e-5),
            "a batch of mixed commands: a row's action is not the one its own command gives "
            "(the same observation with that command for the whole batch); each row must "
            "follow its own u")
    return note


def command_matters(sandbox, scenario: str = "intersection", seed: int = 0) -> str:
    """CoIL: after a brief training (support.FIT_STEPS), the network learns
    (support.require_learns) and the same observations under each command give different
    actions. Returns a note for the results ("" when there is none)."""
    x_train, obs = _observations("CoIL", scenario, 300 + seed)
    num_goals = len(goals[scenario])
    unseen = support.unseen_demonstrations(scenario, support.UNSEEN_ROWS, 350 + seed, seed)
    batches = [(obs, np.full(BATCH, g)) for g in range(num_goals)] + [unseen[0::2]]
    network = support.network_outputs(sandbox, "CoIL", scenario, x_train, batches, seed, fit=True)
    for result in network.untrained[:-1] + network.outputs[:-1]:
        support.require_actions(result, BATCH, 2, "observations")
    support.require_learns(network.untrained[-1], network.outputs[-1], unseen[1], f"{scenario} demonstrations",
                           unseen[2], saturated_on(network, len(batches) - 1))
    return commands_judged(network.untrained[:-1], network.outputs[:-1], scenario)


def commands_judged(untrained, trained, scenario: str) -> str:
    """Whether the commands give different actions after the fit (else CheckFailed); the
    note when they gave the same before it (branches that start identical)."""
    trained_alike = commands_alike(trained, scenario)
    require(trained_alike is None,
            f"after {support.FIT_STEPS} training steps on demonstrations of every goal, "
            f"{trained_alike}: the network must use the command (one branch per goal)")
    untrained_alike = commands_alike(untrained, scenario)
    if untrained_alike is None:
        return ""
    return (f"untrained, {untrained_alike}: the branches start with the same weights (in Keras 3, "
            "layers that share one unseeded initializer instance get identical weights); trained, "
            "they follow their commands. Give each layer its own "
            "keras.initializers.GlorotUniform(), or one with a seed")


def commands_alike(outputs, scenario: str) -> str | None:
    """outputs[g]: the actions of one batch of observations under command g for every row.
    The first pair of commands that give the same action for more than a tenth of them, said
    in words; None when every pair differs."""
    names = goals[scenario]
    for a in range(len(outputs)):
        for b in range(a + 1, len(outputs)):
            differs = np.any(np.abs(outputs[a] - outputs[b]) > 1e-6, axis=1)
            if differs.mean() < 0.9:
                return (f"commands u = {a} ({names[a]}) and u = {b} ({names[b]}) give the same "
                        f"action for {int((~differs).sum())} of {len(differs)} observations")
    return None


# ---- loss_fn: squared errors (IL, CoIL) -----------------------------------------------------
def squared_error_basics(sandbox, kind: str, seed: int = 0):
    """One number; zero for a perfect prediction; positive for an error in the steering
    alone, in the throttle alone, and in both; more for errors twice as large."""
    _, y, _ = support.demonstrations("intersection", BATCH, 400 + seed)
    error = support.action_errors(BATCH, seed)
    steering, throttle = error * [1, 0], error * [0, 1]
    cases = [(y, y), (y, y + error), (y, y + steering), (y, y + throttle), (y, y + 2 * error)]
    values = [support.scalar(v) for v, _ in support.loss_values(sandbox, kind, cases)]
    require(abs(values[0]) <= 1e-6, f"loss_fn(y, y) = {values[0]:.6g}: a perfect prediction should cost 0")
    for value, what in zip(values[1:4], ("both actions", "the steering alone", "the throttle alone")):
        require(value > 1e-6, f"an error in {what} costs {value:.6g}: it should cost more than 0")
    require(values[4] > values[1], f"errors twice as large cost {values[4]:.6g}, no more than {values[1]:.6g}")


def squared_error_mean(sandbox, kind: str, seed: int = 0):
    """The loss is a mean over the batch's rows: the same for the batch twice over or
    reordered, every row counts, any batch size, and its gradient reaches the prediction;
    all of it traced with an unknown batch size, as training runs it (support.loss_values)."""
    _, y, _ = support.demonstrations("intersection", BATCH, 500 + seed)
    error = support.action_errors(BATCH, seed + 1)
    order = np.random.default_rng(seed).permutation(BATCH)
    rows = (0, BATCH // 3, BATCH - 1)
    cases = [(y, y + error), (np.tile(y, (2, 1)), np.tile(y + error, (2, 1))),
             (y[order], (y + error)[order]), (y[:5], (y + error)[:5])]
    cases += [(y, y + error * (np.arange(BATCH) == k)[:, None]) for k in rows]
    results = support.loss_values(sandbox, kind, cases)
    values = [support.scalar(v) for v, _ in results]
    once, twice, reordered, small = values[:4]
    require(np.isclose(twice, once, rtol=1e-4),
            f"the batch twice over costs {twice:.6g}, the batch once {once:.6g}: the loss should be "
            "the mean over the rows (averaged over axis 0, the batch), not their sum")
    require(np.isclose(reordered, once, rtol=1e-4),
            f"the batch reordered costs {reordered:.6g}, in order {once:.6g}: the rows' order must not matter")
    require(np.isfinite(small), f"a batch of 5 rows costs {small}")
    for k, value in zip(rows, values[4:]):
        require(value > 0, f"an error in row {k} alone costs {value:.6g}: every row should count")
    gradient = results[0][1]
    require(gradient.shape == y.shape and np.all(np.isfinite(gradient)) and np.any(gradient != 0),
            "no gradient reaches y_pred through loss_fn: compute it with TensorFlow operations "
            "on the tensors it is given (training differentiates it)")


# ---- loss_fn: the Gaussian negative log-likelihood (ILDIST) ---------------------------------
def gaussian_batches(seed: int, batches: int, rows: int):
    """(y_true (rows, 2), y_pred (rows, 6)) pairs: actions near Gaussians of the networks' sizes."""
    rng = np.random.default_rng(seed)
    result = []
    for _ in range(batches):
        means, covariances = support.random_gaussians(rng, rows, 1)
        cholesky = np.linalg.cholesky(covariances[:, 0])
        actions = means[:, 0] + np.einsum("nij,nj->ni", cholesky, rng.normal(size=(rows, 2)) * 1.5)
        y_pred = np.concatenate([means[:, 0], covariances[:, 0].reshape(rows, 4)], axis=1)
        result.append((actions.astype(np.float32), y_pred.astype(np.float32)))
    return result


def nll_values(sandbox, pairs):
    return [support.scalar(v) for v, _ in support.loss_values(sandbox, "ILDIST", pairs)]


def nll_matches(values, expected, exactly: bool, where: str):
    """The loss against the NLL, batch by batch: exactly, or up to one constant shared by
    every batch (what the gradients see)."""
    values, expected = np.asarray(values), np.asarray(expected)
    offset = float(np.median(values - expected))
    if exactly:
        require(np.allclose(values, expected, rtol=1e-4, atol=1e-4),
                f"{where}: loss_fn gives {np.round(values, 5).tolist()}, the negative log-likelihood "
                f"is {np.round(expected, 5).tolist()}"
                + (f" (off by the constant {-offset:.5f}; log(2 pi) = 1.83788)"
                   if np.allclose(values - offset, expected, rtol=1e-4, atol=1e-4) else ""))
    else:
        require(np.allclose(values - offset, expected, rtol=1e-4, atol=1e-4),
                f"{where}: loss_fn gives {np.round(values, 5).tolist()}, the negative log-likelihood "
                f"is {np.round(expected, 5).tolist()} (not even a constant apart): -1/N sum_i "
                "log N(a_i | mu_i, Sigma_i), with mu = y_pred[:, :2] and Sigma = y_pred[:, 2:6] "
                "row-major")


def nll_mean(sandbox, seed: int):
    """The NLL is a mean over the batch (the batch twice over costs the same), its gradient
    reaches both the mean and the covariance, and with respect to the mean it is the
    likelihood's (-Sigma^-1 (a - mu) / N, whatever constant the loss adds)."""
    (y, p), = gaussian_batches(seed, 1, 32)
    results = support.loss_values(sandbox, "ILDIST", [(y, p), (np.tile(y, (2, 1)), np.tile(p, (2, 1)))])
    once, twice = (support.scalar(v) for v, _ in results)
    require(np.isclose(twice, once, rtol=1e-4),
            f"the batch twice over costs {twice:.6g}, the batch once {once:.6g}: the loss should be "
            "the mean over the rows, not their sum")
    gradient = results[0][1]
    require(gradient.shape == p.shape and np.all(np.isfinite(gradient)),
            "no gradient reaches y_pred through loss_fn: compute it with TensorFlow operations")
    for columns, what in ((slice(0, 2), "the mean"), (slice(2, 6), "the covariance")):
        require(np.any(np.abs(gradient[:, columns]) > 1e-8),
                f"the loss's gradient with respect to {what} (columns of y_pred) is zero")
    # d NLL / d mu = -Sigma^-1 (a - mu) / N: no constant added to the loss changes it
    d = (y - p[:, :2]).astype(np.float64)
    expected = -np.linalg.solve(p[:, 2:6].reshape(-1, 2, 2).astype(np.float64), d[..., None])[..., 0] / len(y)
    require(np.allclose(gradient[:, :2], expected, rtol=1e-3, atol=1e-3 * np.abs(expected).max()),
            f"the loss's gradient with respect to the mean (columns 0-1 of y_pred) is not the "
            f"negative log-likelihood's, -Sigma^-1 (a - mu) / N: row 0 gives "
            f"{np.round(gradient[0, :2], 5).tolist()}, the likelihood's is {np.round(expected[0], 5).tolist()}")


# ---- train_step ----------------------------------------------------------------------------
def step_lowers_loss(sandbox, kind: str, seed: int = 0, steps: int = 25, lr: float = 0.01):
    """train_step returns the batch's loss before its update, and repeated steps lower it."""
    run = support.train_steps(sandbox, kind, steps, lr, seed)
    before, after = support.loss_at(run, run.initial), support.loss_at(run, run.final)
    require(run.losses.shape == (steps,), f"train_step returned {run.losses.shape} losses for {steps} steps")
    require(np.isclose(run.losses[0], before, rtol=1e-3, atol=1e-6),
            f"the first step returned {run.losses[0]:.6g}; the batch's loss before it is {before:.6g}: "
            "return loss_fn(targets, model(inputs)) of the batch, with the loss_fn it is given")
    require(after < 0.8 * before,
            f"after {steps} steps (Adam, learning rate {lr:g}) the batch's loss went from "
            f"{before:.5g} to {after:.5g}: does train_step apply its gradients with the optimizer?")


def step_is_one_update(sandbox, kind: str, seed: int, lr: float = 0.003):
    """One call is one optimizer update: every weight moves, none by more than Adam's first
    step (the learning rate)."""
    run = support.train_steps(sandbox, kind, 1, lr, seed)
    names = ("the first layer's kernel", "its bias", "the output layer's kernel", "its bias")
    for before, after, name in zip(run.initial, run.final, names):
        moved = np.max(np.abs(after - before))
        require(moved > 0, f"one step left {name} as it was: apply the gradients of every "
                           "trainable variable (model.trainable_variables)")
        require(moved <= lr * 1.001 + 1e-7,
                f"one step moved {name} by {moved:.4g}, more than Adam's first step can "
                f"(the learning rate, {lr:g}): apply the gradients once, with the optimizer given")
