"""Problem 2(ii), hidden: the network, loss and step of train_il.py on more of the grader's inputs."""
from coursekit.checks import training
from coursekit.checks.support import graded
from coursekit.grader.hidden.grader import INPUT_SEED


@graded(2, "il_model")
def test_network_reads_each_observation(sandbox):
    """the action depends on the observation, each row on its own, at any batch size"""
    training.network_behaviour(sandbox, "IL", "intersection", INPUT_SEED)


@graded(1, "il_loss")
def test_loss_is_zero_only_for_a_perfect_prediction(sandbox):
    """loss_fn is one number on the grader's batches: 0 for a perfect prediction, more for an error in either action"""
    training.squared_error_basics(sandbox, "IL", INPUT_SEED)


@graded(1, "il_loss")
def test_loss_is_a_mean_over_the_batch(sandbox):
    """loss_fn is a mean over the rows of the grader's batches, every row counts, and its gradient reaches the prediction"""
    training.squared_error_mean(sandbox, "IL", INPUT_SEED)


@graded(2, "il_step")
def test_step_is_one_optimizer_update(sandbox):
    """one train_step is one update by the optimizer it is given, of every weight"""
    training.step_is_one_update(sandbox, "IL", INPUT_SEED)
