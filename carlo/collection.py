"""Demonstrations by the simulated drivers: seeded episodes in lockstep, the successful
ones kept, as `collect_data.py` writes them into data/ (the course's format: a row per
step, the observation, then [steering, throttle] as the driver gave it).

How episodes are run: the driver drives `CarloVectorEnv` with one sub-env per episode,
seeded `seed, seed + 1, ...`, in lockstep until every sub-env has ended; only each
sub-env's first episode is kept. Failed episodes are replaced by the next seeds until
enough successful ones are in hand; the driver's noise comes from a generator seeded by
(seed, round), so the same seed gives the same demonstrations.
"""
from __future__ import annotations

import numpy as np

from .drivers import make_driver
from .scenarios import SCENARIOS
from .scenarios.base import STEERING_LIMIT, THROTTLE_MAX, THROTTLE_MIN
from .vector import CarloVectorEnv

MAX_ATTEMPTS_FACTOR = 5  # give up when this many times the episodes asked for have been tried

# Who drives by default: the course's demonstrators, a person at the keyboard in the
# intersection and the scripted drivers of carlo/experts.py elsewhere.
DEFAULT_DRIVERS = {"intersection": "human", "lanechange": "expert", "circularroad": "expert"}


def run_first_episodes(scenario: str, goal: int, first_seed: int, num_episodes: int,
                       rng: np.random.Generator, progress=None, driver_name: str = "expert",
                       traits=None):
    """Let the driver drive `num_episodes` envs seeded first_seed, first_seed + 1, ...
    (`traits`: the keyboard human's, where it drives; None for the project's person).

    Returns (episodes, successes): a list of (length, obs_size + 2) float64 arrays, one per
    seed in order, and a bool array of whether each succeeded. The rows hold the action as
    the driver gave it (a keyboard human's noisy keys may pass the limits; the env clips).
    """
    options = {} if traits is None else {"traits": traits}
    driver = make_driver(driver_name, scenario, np.full(num_episodes, goal), rng, **options)
    env = CarloVectorEnv(scenario, num_envs=num_episodes, goal=goal)
    obs, _ = env.reset(seed=first_seed)
    active = np.ones(num_episodes, dtype=bool)
    success = np.zeros(num_episodes, dtype=bool)
    lengths = np.zeros(num_episodes, dtype=int)
    steps = []
    while active.any():
        actions = driver.act(obs)
        applied = np.stack([np.clip(actions[:, 0], -STEERING_LIMIT, STEERING_LIMIT),
                            np.clip(actions[:, 1], THROTTLE_MIN, THROTTLE_MAX)], axis=1)
        steps.append(np.concatenate([obs, actions], axis=1))
        lengths[active] += 1
        obs, _, terminated, truncated, info = env.step(applied)
        ended = active & (terminated | truncated)
        success[ended] = info["is_success"][ended]
        active &= ~ended
        if progress is not None:
            progress(int(np.sum(~active)))
    rows = np.stack(steps, axis=1)  # (episodes, steps, columns)
    return [rows[i, :lengths[i]] for i in range(num_episodes)], success


def collect(scenario: str, goal: str, episodes: int = 400, seed: int = 0, verbose: bool = True,
            driver: str | None = None, progress=None, traits=None):
    """`episodes` successful demonstrations as one (rows, obs_size + 2) float64 matrix, by
    `driver` (default: the course's demonstrator of the scenario, DEFAULT_DRIVERS; `traits`:
    the keyboard human's, where it drives).

    Returns (data, info) with info = {"dropped", "seeds_tried", "lengths"}. `progress(n)`,
    if given, hears how many demonstrations are in hand.
    """
    goal_index = SCENARIOS[scenario].goals.index(goal)
    driver = driver or DEFAULT_DRIVERS[scenario]
    kept, lengths, dropped, tried, round_index = [], [], 0, 0, 0
    while len(kept) < episodes:
        if tried >= MAX_ATTEMPTS_FACTOR * episodes:
            raise RuntimeError(f"{scenario} {goal}: only {len(kept)} of {tried} {driver} episodes "
                               f"succeeded; the driver is broken")
        missing = episodes - len(kept)
        rng = np.random.default_rng([seed, round_index])  # not the envs' streams
        done_before = len(kept)
        episode_rows, success = run_first_episodes(
            scenario, goal_index, seed + tried, missing, rng,
            progress=None if progress is None else lambda n: progress(done_before + n),
            driver_name=driver, traits=traits)
        for rows, ok in zip(episode_rows, success):
            if ok:
                kept.append(rows)
                lengths.append(len(rows))
        dropped += int(np.sum(~success))
        tried += missing
        round_index += 1
    data = np.concatenate(kept, axis=0).astype(np.float64)
    if verbose:
        print(f"{scenario} {goal}: {episodes} {driver} demonstrations, {len(data)} rows "
              f"(episodes of {min(lengths)}-{max(lengths)} steps); dropped {dropped} failed "
              f"episode{'s' if dropped != 1 else ''} (a collision, or no success in time) of "
              f"the {tried} seeds tried")
    return data, {"dropped": dropped, "seeds_tried": tried, "lengths": np.array(lengths)}


def evaluate(scenario: str, goal: str, episodes: int, seed: int = 0, driver: str | None = None,
             progress=None) -> float:
    """The driver's success rate over episodes seeded seed .. seed + episodes - 1;
    `progress(n)` hears how many have ended."""
    goal_index = SCENARIOS[scenario].goals.index(goal)
    _, success = run_first_episodes(scenario, goal_index, seed, episodes,
                                    np.random.default_rng([seed, 0]), progress=progress,
                                    driver_name=driver or DEFAULT_DRIVERS[scenario])
    return float(np.mean(success))
