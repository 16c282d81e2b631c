"""Problem 2(ii), train_il.py: the network, the loss and the training step of behavior cloning."""
from coursekit.checks import training
from coursekit.checks.support import graded


@graded(2, "il_model")
def test_network_maps_observations_to_actions(sandbox):
    """build_model's network maps intersection observations (N, 5) to actions (N, 2) that depend on them"""
    training.network_shapes(sandbox, "IL")


@graded(1, "il_loss")
def test_loss_is_zero_only_for_a_perfect_prediction(sandbox):
    """loss_fn is one number: 0 for a perfect prediction, more for an error in either action"""
    training.squared_error_basics(sandbox, "IL")


@graded(1, "il_loss")
def test_loss_is_a_mean_over_the_batch(sandbox):
    """loss_fn is a mean over the rows of a batch of any size, every row counts, and its gradient reaches the prediction"""
    training.squared_error_mean(sandbox, "IL")


@graded(2, "il_step")
def test_step_returns_and_lowers_the_loss(sandbox):
    """train_step returns the batch's loss, and 25 steps on the grader's network lower it"""
    training.step_lowers_loss(sandbox, "IL")
