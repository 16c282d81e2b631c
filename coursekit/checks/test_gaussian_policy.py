"""Problem 2(viii), train_ildist.py: the Gaussian policy's network, its negative
log-likelihood and its training step."""
from coursekit.checks import training
from coursekit.checks.support import graded

# Worked batches: seeds of training.gaussian_batches (3 batches of 4 rows) and the negative
# log-likelihood of each, -mean log N(a | mu, Sigma). tests/test_coursekit_grade.py holds
# these numbers to the reference.
WORKED_SEED = 7
WORKED_NLL = (-0.956897985, -1.4093146799, -3.1048856301)


@graded(2, "ildist_model")
def test_network_gives_a_mean_and_a_covariance(sandbox):
    """build_model's network gives (N, 6): a mean that depends on the observation, then a symmetric positive definite covariance"""
    training.network_shapes(sandbox, "ILDIST")


@graded(3, "ildist_loss")
def test_loss_is_the_likelihood_up_to_a_constant(sandbox):
    """loss_fn is the negative log-likelihood on worked batches, up to a constant"""
    values = training.nll_values(sandbox, training.gaussian_batches(WORKED_SEED, 3, 4))
    training.nll_matches(values, WORKED_NLL, exactly=False, where="worked batches")


@graded(1, "ildist_loss")
def test_loss_is_the_likelihood_exactly(sandbox):
    """loss_fn is the negative log-likelihood on worked batches, its constant included"""
    values = training.nll_values(sandbox, training.gaussian_batches(WORKED_SEED, 3, 4))
    training.nll_matches(values, WORKED_NLL, exactly=True, where="worked batches")


@graded(2, "ildist_step")
def test_step_returns_and_lowers_the_loss(sandbox):
    """train_step returns the batch's loss, and 25 steps on the grader's network lower it"""
    training.step_lowers_loss(sandbox, "ILDIST")
