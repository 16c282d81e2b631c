"""Shared autonomy: shared_autonomy.robot_action, the robot's window of posteriors, the
simulated drivers, and shared_autonomy.py headless."""
import os
import re

import numpy as np
import pytest

from carlo.drivers import CommonRandomNumbers, SteeringHumanTraits, SteeringKeyboardHuman, make_driver
from carlo.experts import lanechange_expert
from conftest import SHIPPED_POLICIES, make_standin_policies, run_main, run_script, shipped
from hri.assistance import POSTERIOR_WINDOW, Assistant
from shared_autonomy import goal_posterior, robot_action
from utils import goals, load_data


# ---- the robot's action ------------------------------------------------------------------
def test_robot_action_worked_by_hand_and_clipped():
    probabilities = np.array([[0.75, 0.25]])
    optimal = np.array([[[0.10, 0.8], [-0.10, 0.8]]])
    expected_human = np.array([[[0.06, 0.5], [-0.06, 1.0]]])
    # steering: 0.75 * 0.04 + 0.25 * (-0.04) = 0.02, inside the limit;
    # throttle: 0.75 * 0.3 + 0.25 * (-0.2) = 0.175, clipped to the limit 0.
    assert robot_action(probabilities, optimal, expected_human) == pytest.approx(np.array([[0.02, 0.0]]))
    # A large gap is clipped to |steering| <= 0.05, both ways.
    big = np.array([[[0.5, 0.0], [0.5, 0.0]]])
    assert robot_action(probabilities, big, np.zeros_like(big)) == pytest.approx(np.array([[0.05, 0.0]]))
    assert robot_action(probabilities, -big, np.zeros_like(big)) == pytest.approx(np.array([[-0.05, 0.0]]))
    assert robot_action(probabilities, big, np.zeros_like(big), steering_limit=0.3,
                        throttle_limit=1.0) == pytest.approx(np.array([[0.3, 0.0]]))
    with pytest.raises(ValueError, match="expected"):
        robot_action(probabilities, optimal[:, :1], expected_human)


class FixedPolicies:
    """Stands in for GoalPolicies: goal 0 predicts steering +0.1, goal 1 -0.1."""

    def gaussians(self, obs):
        n = len(obs)
        means = np.stack([np.tile([0.1, 0.5], (n, 1)), np.tile([-0.1, 0.5], (n, 1))], axis=1)
        return means, np.tile(np.eye(2) * 0.01, (n, 2, 1, 1))


def test_the_robot_averages_the_last_100_posteriors():
    assistant = Assistant("lanechange", FixedPolicies(), num_envs=1,
                          goal_posterior=goal_posterior, robot_action=robot_action)
    obs = np.array([[40.0, 8.0, np.pi / 2]])
    robot, probabilities, means, covariances = assistant.act(obs)
    assert probabilities == pytest.approx(np.array([[0.5, 0.5]]))  # before any step: uniform
    for _ in range(50):  # goal 0 looks likely ...
        assistant.observe(np.array([[0.1, 0.5]]), means, covariances)
    for _ in range(POSTERIOR_WINDOW):  # ... then 100 steps of goal 1 push those out
        posterior = assistant.observe(np.array([[-0.1, 0.5]]), means, covariances)
    assert assistant.goal_probabilities == pytest.approx(posterior)
    assert posterior[0, 1] == pytest.approx(1 / (1 + np.exp(-2)))
    robot, probabilities, _, _ = assistant.act(obs)
    optimal = np.stack([lanechange_expert(obs, g, noise=False) for g in range(2)], axis=1)
    assert robot == pytest.approx(robot_action(probabilities, optimal, means))
    assert abs(robot[0, 0]) <= 0.05 and robot[0, 1] == 0.0


def test_the_assistant_uses_the_parts_it_is_handed():
    calls = []

    def posterior(actions, means, covariances):
        calls.append("goal_posterior")
        return np.full((len(actions), 2), 0.5)

    def action(probabilities, optimal, expected):
        calls.append("robot_action")
        return np.full((len(probabilities), 2), 0.01)

    assistant = Assistant("lanechange", FixedPolicies(), 1, goal_posterior=posterior,
                          robot_action=action)
    robot, _, means, covariances = assistant.act(np.array([[40.0, 8.0, np.pi / 2]]))
    assistant.observe(np.array([[0.1, 0.5]]), means, covariances)
    assert calls == ["robot_action", "goal_posterior"] and robot.tolist() == [[0.01, 0.01]]


# ---- the simulated drivers ---------------------------------------------------------------
def test_steering_human_presses_keys_late_and_holds_them_through_lapses():
    # A car in the right lane heading straight, whose driver wants the left lane: the
    # expert steers left at once; the human presses left 0.3 s (3 steps) later.
    obs = np.array([[42.45, 8.0, np.pi / 2]])
    straight_in_left_lane = np.array([[37.55, 8.0, np.pi / 2]])
    driver = SteeringKeyboardHuman("lanechange", [0], np.random.default_rng(0),
                                   SteeringHumanTraits(lapse_interval=1e9))
    steering = [driver.act(straight_in_left_lane)[0, 0] for _ in range(5)]
    assert steering == [0.0] * 5  # aligned within 3 degrees: no key
    steering = [driver.act(obs)[0, 0] for _ in range(5)]
    assert steering == [0.0, 0.0, 0.0, 0.15, 0.15]

    # Lapses: keys stay as they were. With a lapse every step on average, the key that
    # was down when the driver looked away stays down although the car is now aligned.
    driver = SteeringKeyboardHuman("lanechange", [0] * 200, np.random.default_rng(1),
                                   SteeringHumanTraits(reaction_delay=0, lapse_interval=0.5))
    driver.act(np.tile(obs, (200, 1)))
    held = driver.keys.copy()
    aligned = driver.act(np.tile(straight_in_left_lane, (200, 1)))[:, 0]
    assert np.all(aligned[driver.lapsing] == held[driver.lapsing])
    assert np.all(aligned[~driver.lapsing] == 0.0)
    assert 0.05 < driver.lapsing.mean() < 0.95
    assert set(np.unique(aligned)) <= {0.0, 0.15, -0.15}


def test_common_random_numbers_pair_rows():
    rng = CommonRandomNumbers(np.random.default_rng(0), [0, 1, 2, 0, 1, 2])
    for draw in (rng.random(6), rng.standard_normal((6, 2)), rng.integers(0, 100, size=6)):
        assert np.array_equal(draw[:3], draw[3:])
        assert not np.array_equal(draw[:1], draw[1:2])
    with pytest.raises(ValueError, match="number of rows"):
        rng.random(4)
    driver = make_driver("expert", "lanechange", [0, 1] * 2,
                         CommonRandomNumbers(np.random.default_rng(0), [0, 1, 0, 1]))
    actions = driver.act(np.tile([[40.0, 5.0, np.pi / 2]], (4, 1)))
    assert np.array_equal(actions[:2], actions[2:])


def test_the_steering_human_only_drives_where_humans_only_steer():
    """The human who only steers (the scripted driver gives the throttle) has no
    intersection; there the keyboard human steers and throttles."""
    with pytest.raises(ValueError, match="lanechange and circularroad"):
        SteeringKeyboardHuman("intersection", [0], np.random.default_rng(0))
    actions = make_driver("human", "intersection", [0, 2], np.random.default_rng(0)).act(
        np.array([[42.45, 10.0, 3.0, np.pi / 2, 50.0]] * 2))
    assert actions.shape == (2, 2)


# ---- the script --------------------------------------------------------------------------
@pytest.fixture(scope="session")
def lanechange_human_models(tmp_path_factory):
    """The shipped models of the keyboard human (policies/human), or stand-ins."""
    human = os.path.join(SHIPPED_POLICIES, "human")
    if shipped("lanechange", human):
        return human
    policy_dir = str(tmp_path_factory.mktemp("human_policies"))
    make_standin_policies(policy_dir, "lanechange", driver="human")
    return policy_dir


def test_intersection_is_a_clear_error():
    """A process of its own: the error comes before TensorFlow loads."""
    result = run_script("shared_autonomy.py", "--scenario", "intersection", "--driver", "human", timeout=60)
    assert result.returncode == 2
    assert "shared autonomy is defined for lanechange and circularroad" in result.stderr
    assert "Traceback" not in result.stderr


@pytest.mark.slow  # three runs, one of them drawing a GIF
def test_headless_shared_autonomy_runs_each_episode_twice_and_repeats(lanechange_human_models, tmp_path):
    def run(out_dir, *extra):
        return run_main("shared_autonomy.py", "--scenario", "lanechange", "--driver", "human",
                        "--episodes", "4", "--seed", "2", "--policy-dir", lanechange_human_models,
                        "--out-dir", str(out_dir), *extra)

    first = run(tmp_path, "--plot")
    assert first.returncode == 0, first.stderr
    alone = float(re.search(r"^Success Rate \(human alone\) = ([0-9.]+)$", first.stdout, re.M).group(1))
    assisted = float(re.search(r"^Success Rate \(with assistance\) = ([0-9.]+)$", first.stdout, re.M).group(1))
    saved, lost = map(int, re.search(r"saved: (\d+); episodes it lost: (\d+)", first.stdout).groups())
    assert 0 <= alone <= 1 and 0 <= assisted <= 1
    assert assisted - alone == pytest.approx((saved - lost) / 4)
    png = tmp_path / "shared_autonomy_lanechange_human.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    again = run(tmp_path / "again", "--plot")
    assert again.stdout.replace(str(tmp_path / "again"), str(tmp_path)) == first.stdout

    shown = run(tmp_path, "--episodes", "1", "--visualize")
    assert shown.returncode == 0, shown.stderr
    gif = tmp_path / "shared_autonomy_lanechange_human.gif"
    assert f"Animation written to {gif}" in shown.stdout
    assert gif.read_bytes()[:6] == b"GIF89a"


def test_record_writes_demonstrations_that_train_ildist_reads(tmp_path):
    result = run_main("shared_autonomy.py", "--scenario", "lanechange", "--driver", "human",
                      "--episodes", "3", "--record", str(tmp_path))
    assert result.returncode == 0, result.stderr
    assert "train_ildist.py --scenario lanechange --goal right" in result.stdout
    for goal in goals["lanechange"]:
        data = load_data("lanechange", goal, str(tmp_path))
        assert data["x_train"].shape[1] == 3 and len(data["x_train"]) == len(data["y_train"]) > 30
        keys = np.abs(data["y_train"][:, 0])
        assert np.allclose(keys * (keys - 0.15), 0.0)  # arrow keys: 0 or +-0.15
