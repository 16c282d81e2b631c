"""hri.parts: the assignment's parts read from their files, for the benches."""
import numpy as np
import pytest

from hri.parts import PART_FILES, assignment_part


def test_the_goal_posterior_is_the_one_intent_inference_py_defines():
    import intent_inference

    posterior = assignment_part("goal_posterior")
    assert posterior.__code__.co_filename == intent_inference.goal_posterior.__code__.co_filename
    means = np.zeros((1, 2, 2))
    covariances = np.tile(np.eye(2), (1, 2, 1, 1))
    means[0, 1] = [1.0, 0.0]
    np.testing.assert_allclose(posterior(np.zeros((1, 2)), means, covariances),
                               intent_inference.goal_posterior(np.zeros((1, 2)), means, covariances))


def test_each_part_names_a_function_of_its_files():
    for name, scripts in PART_FILES.items():
        for script in scripts:
            assert callable(assignment_part(name, script)), (name, script)


def test_unknown_parts_and_files_are_clear_errors():
    with pytest.raises(ValueError, match="unknown part 'posterior': choose one of build_model"):
        assignment_part("posterior")
    with pytest.raises(ValueError, match="train_il.py holds no robot_action"):
        assignment_part("robot_action", "train_il.py")
