"""Problem 4(vi), hidden: the posterior and the robot's action exactly on the grader's
draws, the limits it is given, and the help it gives with the grader's networks; with two
goals, as in lanechange and circularroad, where shared autonomy runs."""
from coursekit.checks import problem4, support
from coursekit.checks.support import graded
from coursekit.grader.hidden import grader
from coursekit.grader.hidden.problem4 import (assistance_lift, posterior_exactly,
                                              posterior_where_densities_underflow)

SCRIPT = "shared_autonomy.py"


@graded(1, "sa_posterior")
def test_posterior_exactly_on_grader_draws(numpy_sandbox):
    """goal_posterior equals Bayes' P(g | o, a) on 300 grader draws with two goals, up to normalization"""
    posterior_exactly(numpy_sandbox, SCRIPT, grader.INPUT_SEED + 10, 2)


@graded(1, "sa_posterior")
def test_posterior_where_every_density_underflows(numpy_sandbox):
    """goal_posterior still picks the nearest goal where every density underflows (far actions), and is Bayes' near them"""
    posterior_where_densities_underflow(numpy_sandbox, SCRIPT, grader.INPUT_SEED + 12, 2)


@graded(3, "sa_robot_action")
def test_robot_action_exactly_on_grader_draws(numpy_sandbox):
    """robot_action equals the clipped sum_g P_g (m(g, o) - E[a_H | o, g]) on 400 grader draws with two goals"""
    reference = grader.reference("robot_action", SCRIPT)
    draws = problem4.robot_draws(grader.INPUT_SEED + 20, 400, 2, size=0.5)
    support.require_close(problem4.robot(numpy_sandbox, *draws), reference(*draws), "400 draws, two goals")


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
    """with the grader's models of the human, the robot lifts the simulated person's lanechange success within its limits"""
    record_property("note", assistance_lift(numpy_sandbox))
