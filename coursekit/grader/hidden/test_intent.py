"""Problem 4(ii), hidden: the goal posterior exactly on the grader's draws, where densities
underflow, and reading a driver's intent with the grader's networks."""
import numpy as np

from coursekit.checks import problem4, support
from coursekit.checks.support import graded, require
from coursekit.grader.hidden import grader
from coursekit.grader.hidden.problem4 import intent_accuracy, posterior_exactly

SCRIPT = "intent_inference.py"


@graded(4, "intent_posterior")
def test_posterior_exactly_on_grader_draws(numpy_sandbox):
    """goal_posterior equals Bayes' P(g | o, a) on 600 grader draws (2 and 3 goals), up to normalization"""
    posterior_exactly(numpy_sandbox, SCRIPT, grader.INPUT_SEED)


@graded(1, "intent_posterior")
def test_posterior_where_every_density_underflows(numpy_sandbox):
    """goal_posterior still picks the nearest goal where every density underflows (far actions), and is Bayes' near them"""
    reference = grader.reference("goal_posterior", SCRIPT)
    actions, means, covariances = problem4.gaussian_draws(grader.INPUT_SEED + 2, 40, 3)
    actions = actions + np.array([30.0, -60.0])  # hundreds of standard deviations from every mean
    got = support.normalized(problem4.posterior(numpy_sandbox, SCRIPT, actions, means, covariances),
                             (40, 3), "actions far from every goal's mean")
    require(np.array_equal(got.argmax(axis=1), reference(actions, means, covariances).argmax(axis=1)),
            "actions far from every goal's mean: the most likely goal is not the one whose mean is "
            "nearest in Mahalanobis terms (compute in log space: log-sum-exp)")
    # the same Gaussians where the densities do not underflow: Bayes' rule, not only its argmax
    near = actions - np.array([30.0, -60.0])
    support.require_close(support.normalized(problem4.posterior(numpy_sandbox, SCRIPT, near, means, covariances),
                                             (40, 3), "the same goals, actions near them"),
                          reference(near, means, covariances), "the same goals, actions near them")


@graded(2, "intent_posterior")
def test_posterior_reads_intent_with_the_grader_networks(numpy_sandbox, record_property):
    """with the grader's networks, the posterior reads the simulated person's intersection goal"""
    record_property("note", intent_accuracy(numpy_sandbox, SCRIPT))
