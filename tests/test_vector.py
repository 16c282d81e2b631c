"""The batched twins: gymnasium.make_vec gives our VectorEnv, and its trajectories,
episode ends and autoresets equal N scalar envs on the same seeds and actions."""
import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import carlo

SCENARIOS = {"intersection": (carlo.IntersectionScenario, "all"),
             "lanechange": (carlo.LanechangeScenario, "all"),
             "circularroad": (carlo.CircularroadScenario, "inner")}


def make_vec(scenario, num_envs, goal, **kwargs):
    return gym.make_vec(carlo.ENV_IDS[scenario], num_envs=num_envs,
                        vectorization_mode="vector_entry_point", goal=goal, **kwargs)


def test_make_vec_returns_our_vector_env():
    env = make_vec("intersection", 6, "left")
    assert isinstance(env, carlo.CarloVectorEnv) and isinstance(env, gym.vector.VectorEnv)
    assert type(env) is carlo.IntersectionVectorEnv
    assert env.num_envs == 6 and env.goal == 0 and env.T == pytest.approx(19.95)
    assert env.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert env.observation_space.shape == (6, 5) and env.action_space.shape == (6, 2)
    assert env.single_observation_space == carlo.IntersectionScenario().observation_space
    obs, info = env.reset(seed=0)
    assert obs.shape == (6, 5) and obs in env.observation_space
    assert make_vec("lanechange", 3, "all", T=4.95).T == pytest.approx(4.95)
    assert make_vec("circularroad", 2, 1).goal == 1
    with pytest.raises(ValueError, match="'up'"):
        make_vec("lanechange", 2, "up")


def scripted_actions(rng, num_envs):
    """Actions in three styles so that every kind of episode end happens: drive on with
    little steering (targets, collisions), brake (time-outs), swerve (collisions); some
    beyond the clip."""
    style = np.arange(num_envs) % 3
    steering = rng.normal(0.0, np.where(style == 2, 0.4, 0.03))
    throttle = np.choose(style, [1.2, -1.0, 0.4]) + rng.normal(0.0, 0.4, num_envs)
    return np.stack([steering, throttle], axis=1)


@pytest.mark.parametrize("scenario", list(SCENARIOS))
def test_batched_equals_scalar_envs(scenario):
    cls, goal = SCENARIOS[scenario]
    num_envs, seed, steps = 9, 40, 450
    vec = make_vec(scenario, num_envs, goal)
    singles = [cls(goal) for _ in range(num_envs)]
    obs, _ = vec.reset(seed=seed)
    for i, env in enumerate(singles):
        np.testing.assert_array_equal(obs[i], env.reset(seed=seed + i)[0])
    rng = np.random.default_rng(seed)
    ended = np.zeros(num_envs, dtype=bool)
    counts = {"collision": 0, "target_reached": 0, "truncated": 0, "autoreset": 0}
    for _ in range(steps):
        actions = scripted_actions(rng, num_envs)
        obs, reward, terminated, truncated, info = vec.step(actions)
        for i, env in enumerate(singles):
            if ended[i]:  # next-step autoreset: the action is ignored, the env starts over
                expected_obs, _ = env.reset()
                expected = (0.0, False, False, {"collision": False, "target_reached": False,
                                                "reached_goal": -1, "is_success": False})
                counts["autoreset"] += 1
            else:
                expected_obs, *rest = env.step(actions[i])
                expected = (rest[0], rest[1], rest[2], rest[3])
            np.testing.assert_allclose(obs[i], expected_obs, rtol=0, atol=1e-9)
            assert reward[i] == pytest.approx(expected[0], abs=1e-9)
            assert (terminated[i], truncated[i]) == (expected[1], expected[2])
            assert {key: value[i].item() for key, value in info.items()} == expected[3]
            counts["collision"] += expected[3]["collision"]
            counts["target_reached"] += expected[3]["target_reached"]
            counts["truncated"] += expected[2]
        ended = terminated | truncated
    # Every kind of episode end happened, and the autoresets after them.
    assert counts["collision"] > 0 and counts["truncated"] > 0 and counts["autoreset"] > 10
    if scenario != "circularroad":  # it has no target points
        assert counts["target_reached"] > 0
    assert vec.t.shape == (num_envs,)


def test_vector_reset_with_seed_lists_and_masks():
    vec = carlo.CarloVectorEnv("lanechange", num_envs=4, goal="left")
    obs, _ = vec.reset(seed=[7, 8, 9, 10])
    np.testing.assert_array_equal(obs, vec.reset(seed=7)[0])  # seed s gives s, s+1, ...
    env = carlo.LanechangeScenario("left")
    np.testing.assert_array_equal(obs[2], env.reset(seed=9)[0])
    vec.step(np.zeros((4, 2)))
    before = vec.state.x.copy()
    obs, _ = vec.reset(options={"reset_mask": [False, True, False, False]})
    assert vec.state.x[0] == before[0] and vec.state.x[2] == before[2]
    env.reset(seed=8)  # sub-env 1 continues its generator: its second start
    np.testing.assert_array_equal(obs[1], env.reset()[0])
    with pytest.raises(ValueError, match="3 seeds for 4 envs"):
        vec.reset(seed=[1, 2, 3])


def test_vector_actions_are_validated_and_clipped():
    vec = carlo.CarloVectorEnv("intersection", num_envs=3, goal=1)
    vec.reset(seed=0)
    with pytest.raises(ValueError, match=r"\(2, 2\), expected \(3, 2\)"):
        vec.step(np.zeros((2, 2)))
    bad = np.zeros((3, 2))
    bad[1, 0] = math.nan
    with pytest.raises(ValueError, match="sub-env 1"):
        vec.step(bad)
    clipped = carlo.CarloVectorEnv("intersection", num_envs=3, goal=1)
    clipped.reset(seed=0)
    big = np.array([[5.0, 9.0], [-5.0, -9.0], [0.1, 0.2]])
    np.testing.assert_array_equal(vec.step(big)[0], clipped.step(np.clip(big, [-0.5, -2], [0.5, 1.5]))[0])
    with pytest.raises(RuntimeError, match="reset"):
        carlo.CarloVectorEnv("intersection", num_envs=2).step(np.zeros((2, 2)))


@pytest.mark.parametrize("scenario", list(SCENARIOS))
def test_a_goal_per_row_ends_and_scores_each_episode_as_its_scalar_env(scenario):
    """CarloVectorEnv(goal=[...]) (Problem 4's episodes, each with its own goal): row i
    runs, ends and is scored exactly as a scalar env of goal[i] seeded seeds[i]."""
    scenario_class = carlo.SCENARIOS[scenario]
    any_goal = len(scenario_class.goals)
    episode_goals = np.arange(12) % (any_goal + 1)  # every goal, and "all"
    seeds = np.arange(12) + 40
    env = carlo.CarloVectorEnv(scenario, num_envs=12, goal=episode_goals)
    scalar = [scenario_class(goal=int(g)) for g in episode_goals]
    obs, _ = env.reset(seed=[int(s) for s in seeds])
    scalar_obs = [e.reset(seed=int(s))[0] for e, s in zip(scalar, seeds)]
    running = np.ones(12, dtype=bool)
    ended = []
    rng = np.random.default_rng(0)
    while running.any():
        np.testing.assert_allclose(obs[running], np.array(scalar_obs)[running], atol=1e-9)
        scalar_poses = [(e.ego.center.x, e.ego.center.y, e.ego.heading) for e in scalar]
        np.testing.assert_allclose(env.poses[running], np.array(scalar_poses)[running], atol=1e-9)
        actions = rng.uniform([-0.3, -1.0], [0.3, 1.5], size=(12, 2))
        obs, _, terminated, truncated, info = env.step(actions)
        for i in np.flatnonzero(running):
            scalar_obs[i], _, term, trunc, scalar_info = scalar[i].step(actions[i])
            assert (term, trunc) == (terminated[i], truncated[i])
            assert scalar_info["is_success"] == info["is_success"][i]
            assert scalar_info["reached_goal"] == info["reached_goal"][i]
            if term or trunc:
                ended.append(i)
        running &= ~(terminated | truncated)
    assert sorted(ended) == list(range(12))


def test_a_goal_per_row_is_checked():
    with pytest.raises(ValueError, match="got 2 goals for 3 envs"):
        carlo.CarloVectorEnv("lanechange", num_envs=3, goal=[0, 1])
    with pytest.raises(ValueError, match="unknown goal 'up'"):
        carlo.CarloVectorEnv("lanechange", num_envs=2, goal=["left", "up"])
