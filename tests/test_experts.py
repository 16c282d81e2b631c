"""The scripted experts (carlo/experts.py): success, lanes, and where their noise comes from."""
import numpy as np
import pytest

import carlo
from carlo.experts import (BANG_STEERING, HOLD_THROTTLE, INTERSECTION_PATHS, LANECHANGE_THROTTLE,
                           CIRCULARROAD_THROTTLE, circularroad_expert, get_expert,
                           intersection_expert, lanechange_expert)
from carlo.scenarios.base import BUILDING_WIDTH, MAP_WIDTH
from carlo.scenarios.intersection import BOTTOM_BUILDING_HEIGHT, LANE_OFFSET, RIGHT_LANE_X

GOALS = {"intersection": 3, "lanechange": 2, "circularroad": 2}
LANE_HALF_WIDTH = 2.2  # of a 4.4 m lane


def roll(scenario, goal, num_episodes=100, seed=0, rng_seed=1, noise=True):
    """Each env's first episode under the expert: (success, trajectory (T, N, obs), alive)."""
    env = carlo.CarloVectorEnv(scenario, num_envs=num_episodes, goal=goal)
    obs, _ = env.reset(seed=seed)
    expert, rng = get_expert(scenario), np.random.default_rng(rng_seed)
    alive = np.ones(num_episodes, dtype=bool)
    success = np.zeros(num_episodes, dtype=bool)
    trajectory, alive_mask = [], []
    while alive.any():
        trajectory.append(obs)
        alive_mask.append(alive.copy())
        obs, _, terminated, truncated, info = env.step(expert(obs, goal, rng, noise=noise))
        ended = alive & (terminated | truncated)
        success[ended] = info["is_success"][ended]
        alive &= ~ended
    return success, np.stack(trajectory), np.stack(alive_mask)


@pytest.mark.parametrize("scenario,goal", [(s, g) for s, n in GOALS.items() for g in range(n)])
def test_expert_succeeds_on_a_seeded_batch(scenario, goal):
    success, _, _ = roll(scenario, goal, seed=500)
    assert success.mean() >= 0.97, f"{scenario} goal {goal}: success {success.mean():.2f}"


@pytest.mark.parametrize("goal", [0, 1, 2])
def test_intersection_expert_keeps_right_and_ends_in_the_exit_lane(goal):
    success, traj, alive = roll("intersection", goal, seed=2000)
    assert success.all()
    x, y, intersection_y = traj[..., 0], traj[..., 1], traj[..., 4]
    rel = y - intersection_y
    approaching = alive & (rel < BOTTOM_BUILDING_HEIGHT)  # below the crossing
    assert np.all(np.abs(x[approaching] - RIGHT_LANE_X) < LANE_HALF_WIDTH)
    last = alive.sum(axis=0) - 1
    n = np.arange(traj.shape[1])
    end_x, end_rel = x[last, n], rel[last, n]
    if goal == 0:  # west in the north lane of the cross road
        on_exit_road = alive & (x < BUILDING_WIDTH)
        assert np.all(np.abs(rel[on_exit_road] - LANE_OFFSET) < LANE_HALF_WIDTH)
        assert np.all(end_x < 5) and np.all(np.abs(end_rel - LANE_OFFSET) < LANE_HALF_WIDTH)
    elif goal == 2:  # east in its south lane
        on_exit_road = alive & (x > MAP_WIDTH - BUILDING_WIDTH)
        assert np.all(np.abs(rel[on_exit_road] + LANE_OFFSET) < LANE_HALF_WIDTH)
        assert np.all(end_x > MAP_WIDTH - 5) and np.all(np.abs(end_rel + LANE_OFFSET) < LANE_HALF_WIDTH)
    else:  # north all the way, in the east lane
        assert np.all(np.abs(x[alive] - RIGHT_LANE_X) < LANE_HALF_WIDTH)
        assert np.all(y[last, n] > 110)


def test_intersection_right_turn_from_the_hardest_starts():
    """The nearest starts (12 m below the crossing, at 5 m/s, 0.5 m right of the lane
    centre) leave the least room to the corner pedestrian."""
    starts = [(RIGHT_LANE_X + dx, iy - 12.0, np.pi / 2, 0.0, 5.0, iy)
              for dx in (-0.5, 0.0, 0.5) for iy in (30.0, 60.0, 90.0)] * 5
    env = carlo.CarloVectorEnv("intersection", num_envs=len(starts), goal=2)
    env.reset(seed=0)
    env.state.set_rows(np.arange(len(starts)), starts)
    obs = env.scenario.observe(env.state)
    rng = np.random.default_rng(0)
    alive = np.ones(len(starts), dtype=bool)
    success = np.zeros(len(starts), dtype=bool)
    while alive.any():
        obs, _, terminated, truncated, info = env.step(intersection_expert(obs, 2, rng))
        ended = alive & (terminated | truncated)
        success[ended] = info["is_success"][ended]
        alive &= ~ended
    assert success.all()


@pytest.mark.parametrize("expert,size,goals", [(intersection_expert, 5, 3),
                                               (lanechange_expert, 3, 2),
                                               (circularroad_expert, 4, 2)])
def test_noise_comes_only_from_the_generator(expert, size, goals):
    obs = carlo.CarloVectorEnv({5: "intersection", 3: "lanechange", 4: "circularroad"}[size],
                               num_envs=50).reset(seed=3)[0]
    goal = np.arange(50) % goals
    np.random.seed(0)
    first = expert(obs, goal, np.random.default_rng(7))
    again = expert(obs, goal, np.random.default_rng(7))
    other = expert(obs, goal, np.random.default_rng(8))
    np.testing.assert_array_equal(first, again)
    assert not np.allclose(first, other)
    assert np.random.random() == np.random.RandomState(0).random_sample()  # global state untouched
    clean = expert(obs, goal, None, noise=False)
    np.testing.assert_array_equal(clean, expert(obs, goal, np.random.default_rng(9), noise=False))
    # Per-row goals give the same actions as one goal at a time (noise-free).
    for g in range(goals):
        rows = goal == g
        np.testing.assert_array_equal(clean[rows], expert(obs[rows], g, noise=False))


@pytest.mark.parametrize("expert,size", [(lanechange_expert, 3), (circularroad_expert, 4)])
def test_noise_free_action_is_the_mean_action(expert, size):
    """Shared autonomy uses noise=False as both m(g, o) and E[a | o, g]."""
    scenario = {3: "lanechange", 4: "circularroad"}[size]
    obs = carlo.CarloVectorEnv(scenario, num_envs=4).reset(seed=11)[0]
    many = np.repeat(obs, 20000, axis=0)
    rng = np.random.default_rng(0)
    mean = expert(many, 0, rng).reshape(4, 20000, 2).mean(axis=1)
    np.testing.assert_allclose(mean, expert(obs, 0, noise=False), atol=0.003)


def test_lanechange_expert_is_the_course_driver():
    # [x, speed, heading]: heading north, left of the right lane: steer right (towards +x).
    obs = np.array([[40.0, 5.0, np.pi / 2], [45.0, 5.0, np.pi / 2], [40.0, 12.0, np.pi / 2]])
    actions = lanechange_expert(obs, 1, noise=False)
    np.testing.assert_allclose(actions[:, 0], [-BANG_STEERING, BANG_STEERING, -BANG_STEERING])
    np.testing.assert_allclose(actions[:, 1], [LANECHANGE_THROTTLE, LANECHANGE_THROTTLE, HOLD_THROTTLE])
    # A heading just below 2 pi is compared as h - 2 pi: the car points slightly right of
    # east, the aim point is up and to the right, so it steers left.
    actions = lanechange_expert(np.array([[40.0, 5.0, 2 * np.pi - 0.1]]), 1, noise=False)
    assert actions[0, 0] == BANG_STEERING
    # Noisy steering is the course's +-0.15 + 0.05 N.
    noisy = lanechange_expert(np.repeat(obs[:1], 20000, axis=0), 1, np.random.default_rng(0))
    assert abs(noisy[:, 0].std() - 0.05) < 0.002 and abs(noisy[:, 1].std() - 0.1) < 0.004


def test_circularroad_expert_throttle_and_steering_direction():
    # [r, angle, speed, heading]: at angle 0 the counter-clockwise tangent is pi/2.
    inside = np.array([[30.6, 0.0, 5.0, np.pi / 2]])  # inside the inner lane: steer right
    outside = np.array([[38.0, 0.0, 11.0, np.pi / 2]])  # outside the outer lane: steer left
    a_in = circularroad_expert(inside, 0, noise=False)[0]
    a_out = circularroad_expert(outside, 1, noise=False)[0]
    assert a_in[0] == -BANG_STEERING and a_in[1] == CIRCULARROAD_THROTTLE
    assert a_out[0] == BANG_STEERING and a_out[1] == HOLD_THROTTLE


def test_intersection_paths_stay_in_their_lanes():
    left, straight, right = INTERSECTION_PATHS
    assert np.all(np.abs(straight.points[:, 0] - RIGHT_LANE_X) < 1e-9)
    on_left_exit = left.points[:, 0] < BUILDING_WIDTH - 1  # past the arc
    assert np.allclose(left.points[on_left_exit, 1], LANE_OFFSET)
    on_right_exit = right.points[:, 0] > MAP_WIDTH - BUILDING_WIDTH + 15
    assert np.allclose(right.points[on_right_exit, 1], -LANE_OFFSET)
    for path in INTERSECTION_PATHS:  # speeds like the course's human drivers
        assert path.speed.max() <= 12.0


def test_bad_inputs_are_clear_errors():
    with pytest.raises(ValueError, match="lanechange.*intersection|intersection.*lanechange"):
        get_expert("highway")
    with pytest.raises(ValueError, match="goal 5.*0-1"):
        lanechange_expert(np.zeros((2, 3)), 5, noise=False)
    with pytest.raises(ValueError, match=r"\(N, 5\)"):
        intersection_expert(np.zeros((2, 4)), 0, noise=False)
    with pytest.raises(ValueError, match="rng"):
        circularroad_expert(np.zeros((1, 4)), 0)
    single = lanechange_expert(np.array([40.0, 5.0, np.pi / 2]), 0, noise=False)
    assert single.shape == (1, 2)
