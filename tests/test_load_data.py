"""utils.load_data on tiny synthetic files, and the shipped demonstrations."""
import os

import numpy as np
import pytest

from utils import data_path, goals, load_data, obs_sizes

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def write(folder, scenario, goal, rows, value=None):
    columns = obs_sizes[scenario] + 2
    data = np.arange(rows * columns, dtype=np.float64).reshape(rows, columns) / 7.0
    if value is not None:
        data = value
    np.save(data_path(scenario, goal, str(folder)), data)
    return data


def test_one_goal(tmp_path):
    data = write(tmp_path, "lanechange", "right", 6)
    loaded = load_data("lanechange", "right", str(tmp_path))
    assert set(loaded) == {"x_train", "y_train"}
    assert loaded["x_train"].dtype == np.float32 and loaded["y_train"].dtype == np.float32
    np.testing.assert_allclose(loaded["x_train"], data[:, :3], rtol=1e-6)
    np.testing.assert_allclose(loaded["y_train"], data[:, 3:], rtol=1e-6)


def test_all_goals_stack_with_goal_indices(tmp_path):
    left = write(tmp_path, "intersection", "left", 2)
    straight = write(tmp_path, "intersection", "straight", 3)
    right = write(tmp_path, "intersection", "right", 4)
    loaded = load_data("intersection", "all", str(tmp_path))
    np.testing.assert_array_equal(loaded["u_train"], [0, 0, 1, 1, 1, 2, 2, 2, 2])
    assert np.issubdtype(loaded["u_train"].dtype, np.integer)
    expected = np.concatenate([left, straight, right])
    np.testing.assert_allclose(loaded["x_train"], expected[:, :5], rtol=1e-6)
    np.testing.assert_allclose(loaded["y_train"], expected[:, 5:], rtol=1e-6)
    assert loaded["x_train"].dtype == np.float32


def test_missing_file_names_the_file_and_the_command(tmp_path):
    write(tmp_path, "lanechange", "left", 2)
    with pytest.raises(FileNotFoundError) as error:
        load_data("lanechange", "all", str(tmp_path))
    message = str(error.value)
    assert data_path("lanechange", "right", str(tmp_path)) in message
    assert "collect_data.py --scenario lanechange --goal right" in message


def test_wrong_column_count_names_the_file(tmp_path):
    write(tmp_path, "circularroad", "inner", 0, value=np.zeros((5, 7)))
    with pytest.raises(ValueError, match="circularroad_inner.npy.*6 columns"):
        load_data("circularroad", "inner", str(tmp_path))


def test_values_that_are_not_finite_name_the_file(tmp_path):
    bad = np.zeros((5, 6))
    bad[3, 1] = np.nan
    write(tmp_path, "circularroad", "outer", 0, value=bad)
    with pytest.raises(ValueError, match="circularroad_outer.npy.*not finite"):
        load_data("circularroad", "outer", str(tmp_path))


def test_unknown_goal_lists_the_valid_ones(tmp_path):
    with pytest.raises(ValueError, match="'up'.*left, right, all"):
        load_data("lanechange", "up", str(tmp_path))


@pytest.mark.parametrize("scenario", list(goals))
def test_shipped_demonstrations_load(scenario):
    loaded = load_data(scenario, "all", os.path.join(ROOT, "data"))
    assert loaded["x_train"].shape[1] == obs_sizes[scenario]
    counts = np.bincount(loaded["u_train"], minlength=len(goals[scenario]))
    assert len(counts) == len(goals[scenario]) and np.all(counts > 40000)
    steering, throttle = loaded["y_train"][:, 0], loaded["y_train"][:, 1]
    if scenario == "intersection":  # a keyboard human's keys, recorded with bounded noise
        assert np.all(np.abs(steering) <= 0.7) and np.all(np.abs(throttle) <= 1.9)
    else:  # the scripted drivers stay within the action limits
        assert np.all(np.abs(steering) <= 0.5) and np.all((throttle >= -2.0) & (throttle <= 1.5))
