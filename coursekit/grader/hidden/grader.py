"""The hidden checks' own inputs and references: seeds the starter never uses, the
solution's functions, the grader's negative log-likelihood and the grader's networks, all
from the grader's tree."""
from __future__ import annotations

import os

import numpy as np

from coursekit.checks.support import ROOT
from hri.parts import assignment_part

# The starter's scripts draw seeds from 0 up (the test scripts' episodes, the report's
# 1000, collect_data's drives) and from 1,000,000 (shared_autonomy --record); the grader's
# episodes start far above both.
EPISODE_SEEDS = range(40_000_000, 40_000_100)
INTENT_SEED = 40_100_000  # the first of the intent and assistance runs' episodes
INPUT_SEED = 7_531  # the hidden checks' arrays
# The grader's networks: the solution's shipped ILDIST policies, the intersection's (models
# of the simulated person) for intent and the lanechange models of the simulated human
# for the robot (shared_autonomy.py's default).
INTENT_NETWORKS = os.path.join(ROOT, "policies")
HUMAN_MODELS = os.path.join(ROOT, "policies", "human")


def reference(name: str, script: str):
    """The solution's own `name` of `script`, from the grader's tree (never the submission's)."""
    return assignment_part(name, script, root=ROOT)


def nll_reference(y_true, y_pred) -> float:
    """-1/N sum_i log N(a_i | mu_i, Sigma_i) in float64, the grader's own (np.linalg's
    determinant and solve, apart from the solution's closed form): y_true (N, 2) the
    actions, y_pred (N, 6) the mean and the covariance row-major, as the ILDIST networks
    give them."""
    y_true, y_pred = np.asarray(y_true, np.float64), np.asarray(y_pred, np.float64)
    d = y_true - y_pred[:, :2]
    covariances = y_pred[:, 2:6].reshape(-1, 2, 2)
    sign, log_det = np.linalg.slogdet(covariances)
    if not np.all(sign > 0):
        raise ValueError("a reference covariance is not positive definite")
    quadratic = np.einsum("ni,ni->n", d, np.linalg.solve(covariances, d[..., None])[..., 0])
    return float(np.mean(0.5 * (quadratic + log_det) + np.log(2.0 * np.pi)))
