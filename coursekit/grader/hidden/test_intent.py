"""Problem 4(ii), hidden: the goal posterior exactly on the grader's draws, where densities
underflow, and reading a driver's intent with the grader's networks: three goals, as in the
intersection, and one check of its own with two."""
from coursekit.checks.support import graded
from coursekit.grader.hidden import grader
from coursekit.grader.hidden.problem4 import (intent_accuracy, posterior_exactly,
                                              posterior_where_densities_underflow)

SCRIPT = "intent_inference.py"


@graded(3, "intent_posterior")
def test_posterior_exactly_on_grader_draws(numpy_sandbox):
    """goal_posterior equals Bayes' P(g | o, a) on 300 grader draws with three goals, up to normalization"""
    posterior_exactly(numpy_sandbox, SCRIPT, grader.INPUT_SEED, 3)


@graded(1, "intent_posterior")
def test_posterior_where_every_density_underflows(numpy_sandbox):
    """goal_posterior still picks the nearest goal where every density underflows (far actions), and is Bayes' near them"""
    posterior_where_densities_underflow(numpy_sandbox, SCRIPT, grader.INPUT_SEED + 2, 3)


@graded(2, "intent_posterior")
def test_posterior_reads_intent_with_the_grader_networks(numpy_sandbox, record_property):
    """with the grader's networks, the posterior reads the simulated person's intersection goal"""
    record_property("note", intent_accuracy(numpy_sandbox, SCRIPT))


@graded(1, "intent_posterior")
def test_posterior_with_two_goals_on_grader_draws(numpy_sandbox):
    """goal_posterior takes any number of goals: Bayes' P(g | o, a) on 300 grader draws with two goals"""
    posterior_exactly(numpy_sandbox, SCRIPT, grader.INPUT_SEED + 1, 2)
