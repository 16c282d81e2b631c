"""Problem 2(viii), hidden: the Gaussian policy's parts on more of the grader's inputs."""
from coursekit.checks import training
from coursekit.checks.support import graded
from coursekit.grader.hidden import grader
from coursekit.grader.hidden.grader import INPUT_SEED


@graded(2, "ildist_model")
def test_covariance_stays_positive_definite(sandbox):
    """the covariance stays positive definite off the demonstrations' paths and in lanechange, with another seed"""
    training.network_behaviour(sandbox, "ILDIST", "intersection", INPUT_SEED)
    training.network_shapes(sandbox, "ILDIST", "lanechange", INPUT_SEED + 1)


@graded(2, "ildist_model")
def test_network_reads_each_observation(sandbox):
    """the mean depends on the observation, each row on its own, at any batch size"""
    training.network_behaviour(sandbox, "ILDIST", "lanechange", INPUT_SEED + 2)


@graded(3, "ildist_loss")
def test_loss_is_the_likelihood_on_grader_batches(sandbox):
    """loss_fn is the negative log-likelihood on 400 grader rows (correlated, narrow and wide)"""
    pairs = training.gaussian_batches(INPUT_SEED, 8, 50)
    expected = [grader.nll_reference(y, p) for y, p in pairs]
    training.nll_matches(training.nll_values(sandbox, pairs), expected, exactly=True,
                         where="the grader's batches")


@graded(1, "ildist_loss")
def test_loss_is_a_mean_with_gradients(sandbox):
    """loss_fn is a mean over the rows, and its gradient reaches the mean and the covariance"""
    training.nll_mean(sandbox, INPUT_SEED)


@graded(2, "ildist_step")
def test_step_is_one_optimizer_update(sandbox):
    """one train_step is one update by the optimizer it is given, of every weight"""
    training.step_is_one_update(sandbox, "ILDIST", INPUT_SEED)
