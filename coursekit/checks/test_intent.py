"""Problem 4(ii), intent_inference.py: the goal posterior P(g | o, a).

The course runs intent inference in the intersection, whose goals are three: the checks
are three-goal ones, and one check of its own, of one point, asks the same of two goals
(lanechange and circularroad)."""
from coursekit.checks import problem4
from coursekit.checks.support import graded

SCRIPT = "intent_inference.py"


@graded(2, "intent_posterior")
def test_posterior_on_worked_examples(numpy_sandbox):
    """goal_posterior gives Bayes' P(g | o, a) on a worked example with three goals, up to normalization"""
    problem4.posterior_worked(numpy_sandbox, SCRIPT, 3)


@graded(1, "intent_posterior")
def test_posterior_rows_are_distributions(numpy_sandbox):
    """goal_posterior's rows are distributions over the goals, for any batch and where every density underflows, and read the action"""
    problem4.posterior_distributions(numpy_sandbox, SCRIPT, 3)


@graded(1, "intent_posterior")
def test_posterior_with_two_goals(numpy_sandbox):
    """goal_posterior takes any number of goals: Bayes' rule on a worked example with two goals, and it reads the action"""
    problem4.posterior_worked(numpy_sandbox, SCRIPT, 2)
    problem4.posterior_reads_the_action(numpy_sandbox, SCRIPT, 2)
