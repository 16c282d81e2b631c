"""Problem 4(ii), intent_inference.py: the goal posterior P(g | o, a)."""
from coursekit.checks import problem4
from coursekit.checks.support import graded

SCRIPT = "intent_inference.py"


@graded(3, "intent_posterior")
def test_posterior_on_worked_examples(numpy_sandbox):
    """goal_posterior gives Bayes' P(g | o, a) on worked examples (2 and 3 goals), up to normalization"""
    problem4.posterior_worked(numpy_sandbox, SCRIPT)


@graded(1, "intent_posterior")
def test_posterior_rows_are_distributions(numpy_sandbox):
    """goal_posterior's rows are distributions over the goals, for any batch, and read the action"""
    problem4.posterior_distributions(numpy_sandbox, SCRIPT)
