"""Problem 4(vi), hidden: the posterior and the robot's action exactly on the grader's
draws, the limits it is given, and the help it gives with the grader's networks."""
from coursekit.checks import problem4, support
from coursekit.checks.support import graded
from coursekit.grader.hidden import grader
from coursekit.grader.hidden.problem4 import assistance_lift, posterior_exactly

SCRIPT = "shared_autonomy.py"


@graded(2, "sa_posterior")
def test_posterior_exactly_on_grader_draws(numpy_sandbox):
    """goal_posterior equals Bayes' P(g | o, a) on 600 grader draws (2 and 3 goals), up to normalization"""
    posterior_exactly(numpy_sandbox, SCRIPT, grader.INPUT_SEED + 10)


@graded(3, "sa_robot_action")
def test_robot_action_exactly_on_grader_draws(numpy_sandbox):
    """robot_action equals the clipped sum_g P_g (m(g, o) - E[a_H | o, g]) on 400 grader draws"""
    reference = grader.reference("robot_action", SCRIPT)
    for offset, num_goals in ((20, 2), (21, 3)):
        draws = problem4.robot_draws(grader.INPUT_SEED + offset, 200, num_goals, size=0.5)
        support.require_close(problem4.robot(numpy_sandbox, *draws), reference(*draws),
                              f"200 draws, {num_goals} goals")


@graded(2, "sa_robot_action")
def test_robot_action_takes_the_limits_it_is_given(numpy_sandbox):
    """robot_action clips to the steering_limit and throttle_limit it is given"""
    reference = grader.reference("robot_action", SCRIPT)
    draws = problem4.robot_draws(grader.INPUT_SEED + 22, 200, 2)
    limits = dict(steering_limit=0.12, throttle_limit=0.3)
    support.require_close(problem4.robot(numpy_sandbox, *draws, **limits), reference(*draws, **limits),
                          "limits 0.12 (steering) and 0.3 (throttle)")


@graded(2, "sa_robot_action")
def test_robot_action_helps_the_simulated_person(numpy_sandbox, record_property):
    """with the grader's models of the human, the robot lifts the simulated person's lanechange success"""
    record_property("note", assistance_lift(numpy_sandbox))
