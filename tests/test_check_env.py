"""Gymnasium's env checker passes on every scenario, and the observation bounds are honest."""
import os
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import carlo

# Gymnasium advises a symmetric, normalized Box for actions. Ours is the course's
# physical units, steering [-0.5, 0.5] rad and throttle [-2, 1.5] m/s^2, which every
# script, data file and keyboard limit uses; rescaling it would break them all. This one
# warning is expected, and it must be the only one.
ACTION_SPACE_ADVICE = "For Box action spaces, we recommend using a symmetric and normalized space"


@pytest.mark.parametrize("env_id", list(carlo.ENV_IDS.values()))
def test_check_env_passes_with_only_the_action_space_advice(env_id):
    env = gym.make(env_id).unwrapped
    # With a spec, check_env also makes the env in every render mode, "human" included,
    # which needs a display; without one we skip that part (rendering has its own tests).
    headless = not os.environ.get("DISPLAY")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=headless)
    messages = [str(w.message) for w in caught]
    assert len(messages) == 1 and ACTION_SPACE_ADVICE in messages[0], messages
    env.close()


@pytest.mark.parametrize("scenario", list(carlo.SCENARIOS))
def test_observations_stay_inside_the_bounds(scenario):
    """Drive hard in every direction (full throttle, every steering), with the default
    time limit and a longer one: every observation lies inside the space."""
    num_envs = 66
    steering = np.repeat(np.linspace(-0.5, 0.5, 11), 6)
    throttle = np.tile([1.5, 1.5, 1.0, 0.3, 0.0, -2.0], 11)
    actions = np.stack([steering, throttle], axis=1)
    for T in (carlo.scenarios.base.DEFAULT_T, 40 - 0.05):
        vec = carlo.CarloVectorEnv(scenario, num_envs=num_envs, goal=0, T=T)
        space = vec.single_observation_space
        low, high = space.low, space.high
        assert np.all(np.isfinite(low)) and np.all(np.isfinite(high))
        obs, _ = vec.reset(seed=1)
        extremes = [obs.min(axis=0), obs.max(axis=0)]
        rng = np.random.default_rng(0)
        for _ in range(int(round(T / 0.1)) + 5):
            obs, *_ = vec.step(actions + rng.normal(0, 0.02, actions.shape))
            assert np.all((obs >= low) & (obs <= high)), obs[~np.all((obs >= low) & (obs <= high), axis=1)]
            extremes = [np.minimum(extremes[0], obs.min(axis=0)), np.maximum(extremes[1], obs.max(axis=0))]
        # The test drove hard: speeds well above the starts' (at most 10 m/s).
        speed = {"intersection": 2, "lanechange": 1, "circularroad": 2}[scenario]
        assert extremes[1][speed] > 10


def test_straight_at_full_throttle_for_long_episodes():
    """The position bounds grow with T: a car at full throttle for 60 s leaves the map
    far behind, and its positions stay inside the bounds for that T."""
    env = carlo.IntersectionScenario("left", T=60 - 0.05)
    obs, _ = env.reset(seed=0)
    for _ in range(600):
        obs, _, terminated, truncated, _ = env.step([0.0, 1.5])
        assert obs in env.observation_space
        if terminated or truncated:
            break
    assert truncated and obs[1] > 1000  # 20 m/s average over 60 s
    assert obs[2] == pytest.approx(30.0)  # at the speed clip (its norm may round above 30)
    assert obs[1] < env.observation_space.high[1] < obs[1] + 700
