"""Problem 3(ii), hidden: the branched network's parts on more of the grader's inputs."""
from coursekit.checks import training
from coursekit.checks.support import graded
from coursekit.grader.hidden.grader import INPUT_SEED


@graded(2, "coil_model")
def test_each_row_follows_its_own_command(sandbox, record_property):
    """each command gives its own action, each row follows its own u, and the observation matters"""
    record_property("note", training.network_behaviour(sandbox, "CoIL", "intersection", INPUT_SEED))


@graded(1, "coil_loss")
def test_loss_is_a_mean_over_the_batch(sandbox):
    """loss_fn is a mean over the rows of the grader's batches, every row counts, and its gradient reaches the prediction"""
    training.squared_error_mean(sandbox, "CoIL", INPUT_SEED)


@graded(1, "coil_step")
def test_step_is_one_optimizer_update(sandbox):
    """one train_step is one update by the optimizer it is given, of every weight"""
    training.step_is_one_update(sandbox, "CoIL", INPUT_SEED)
