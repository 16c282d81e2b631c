"""Problem 4(vi), shared_autonomy.py: the goal posterior and the robot's action, with two
goals: shared autonomy runs in lanechange and circularroad, both of two goals."""
from coursekit.checks import problem4
from coursekit.checks.support import graded

SCRIPT = "shared_autonomy.py"


@graded(1, "sa_posterior")
def test_posterior_on_worked_examples(numpy_sandbox):
    """goal_posterior gives Bayes' P(g | o, a) on a worked example with two goals, up to normalization"""
    problem4.posterior_worked(numpy_sandbox, SCRIPT, 2)


@graded(1, "sa_posterior")
def test_posterior_rows_are_distributions(numpy_sandbox):
    """goal_posterior's rows are distributions over the goals, for any batch and where every density underflows, and read the action"""
    problem4.posterior_distributions(numpy_sandbox, SCRIPT, 2)


@graded(3, "sa_robot_action")
def test_robot_action_on_a_worked_example(numpy_sandbox):
    """robot_action gives sum_g P_g (m(g, o) - E[a_H | o, g]), clipped, on a worked example"""
    problem4.robot_worked(numpy_sandbox)


@graded(2, "sa_robot_action")
def test_robot_action_stays_within_its_limits(numpy_sandbox):
    """robot_action never passes the robot's limits (|steering| <= 0.05, no throttle), and within them is the sum"""
    problem4.robot_within_limits(numpy_sandbox)
