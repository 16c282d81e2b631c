"""Problem 3(ii), train_coil.py: the branched network, its loss and its training step."""
from coursekit.checks import training
from coursekit.checks.support import graded


@graded(2, "coil_model")
def test_network_maps_observations_and_commands_to_actions(sandbox):
    """build_model's network maps [observations (N, 5), commands u (N,)] to actions (N, 2) that depend on them"""
    training.network_shapes(sandbox, "CoIL")


@graded(2, "coil_model")
def test_the_command_changes_the_action(sandbox, record_property):
    """after a brief training, the same observations under each command u give different actions"""
    record_property("note", training.command_matters(sandbox))


@graded(1, "coil_loss")
def test_loss_is_zero_only_for_a_perfect_prediction(sandbox):
    """loss_fn is one number: 0 for a perfect prediction, more for an error in either action"""
    training.squared_error_basics(sandbox, "CoIL")


@graded(1, "coil_loss")
def test_loss_is_a_mean_over_the_batch(sandbox):
    """loss_fn is a mean over the rows of a batch of any size, every row counts, and its gradient reaches the prediction"""
    training.squared_error_mean(sandbox, "CoIL")


@graded(2, "coil_step")
def test_step_returns_and_lowers_the_loss(sandbox):
    """train_step returns the batch's loss, and 25 steps on the grader's network lower it"""
    training.step_lowers_loss(sandbox, "CoIL")
