"""The simulated keyboard human of the intersection (carlo.drivers.IntersectionKeyboardHuman):
seeded, batched, pressing keys as the course's demonstrators did, and fallible; its traits
a value handed to it."""
import dataclasses

import numpy as np
import pytest

import carlo
from carlo.drivers import (DRIVERS, Hesitation, IntersectionHumanTraits, IntersectionKeyboardHuman,
                           SteeringHumanTraits, SteeringKeyboardHuman, make_driver)

GOALS = ("left", "straight", "right")


def drive(goal: int, episodes: int, seed: int, **options):
    """Roll the human through `episodes` seeded episodes; (recorded actions, success)."""
    env = carlo.CarloVectorEnv("intersection", num_envs=episodes, goal=goal)
    obs, _ = env.reset(seed=seed)
    human = make_driver("human", "intersection", np.full(episodes, goal),
                        np.random.default_rng(seed), **options)
    running = np.ones(episodes, dtype=bool)
    success = np.zeros(episodes, dtype=bool)
    recorded = []
    while running.any():
        actions = human.act(obs)
        recorded.append(actions[running])
        obs, _, terminated, truncated, info = env.step(actions)
        ended = running & (terminated | truncated)
        success[ended] = info["is_success"][ended]
        running &= ~ended
    return np.concatenate(recorded), success


def test_human_is_the_keyboard_human_of_each_scenario():
    rng = np.random.default_rng(0)
    assert isinstance(make_driver("human", "intersection", [0, 1], rng), IntersectionKeyboardHuman)
    assert isinstance(make_driver("human", "lanechange", [0, 1], rng), SteeringKeyboardHuman)
    assert isinstance(make_driver("human", "circularroad", [0, 1], rng), SteeringKeyboardHuman)
    assert list(DRIVERS) == ["expert", "human"]
    with pytest.raises(ValueError, match="unknown driver 'noisy': choose one of expert, human"):
        make_driver("noisy", "intersection", [0, 1], rng)


def test_traits_are_a_value_handed_to_the_driver():
    rng = np.random.default_rng(0)
    assert make_driver("human", "intersection", [0], rng).traits == IntersectionHumanTraits()
    slow = dataclasses.replace(SteeringHumanTraits(), reaction_delay=0.5)
    assert make_driver("human", "lanechange", [0], rng, traits=slow).delay_steps == 5
    with pytest.raises(dataclasses.FrozenInstanceError):
        IntersectionHumanTraits().hesitation_chance = 1.0
    with pytest.raises(TypeError, match="takes IntersectionHumanTraits, not SteeringHumanTraits"):
        make_driver("human", "intersection", [0], rng, traits=slow)


def test_the_default_traits_drive_as_no_traits_do_and_other_traits_differently():
    first, _ = drive(0, 20, seed=3)
    default, _ = drive(0, 20, seed=3, traits=IntersectionHumanTraits())
    late, _ = drive(0, 20, seed=3, traits=IntersectionHumanTraits(turn_look=(0.2, 0.4)))
    assert np.array_equal(first, default)
    assert first.shape != late.shape or not np.array_equal(first, late)


def test_the_same_seed_drives_the_same():
    first, _ = drive(2, 20, seed=3)
    again, _ = drive(2, 20, seed=3)
    other, _ = drive(2, 20, seed=4)
    assert np.array_equal(first, again)
    assert first.shape != other.shape or not np.array_equal(first, other)


@pytest.mark.parametrize("goal", range(3))
def test_keys_with_noise_and_a_person_s_success(goal):
    """Steering is 0 or +-0.5 and throttle 0 or +-1.5, each with bounded noise; steps in
    between are the ones where a key went down or up part-way through; noise past the
    course's recorded range (steering +-0.6, throttle +-1.8) is folded back. People mostly
    make it and fail sometimes (measured, 400 kept drives a goal: 400 of 421 left, 403
    straight, 419 right)."""
    actions, success = drive(goal, 150, seed=100 + goal)
    steering, throttle = actions[:, 0], actions[:, 1]
    near_key = lambda values, level, width: np.min(  # noqa: E731
        np.abs(values[:, None] - np.array([-level, 0.0, level])), axis=1) < width
    assert np.mean(near_key(steering, 0.5, 0.15)) > 0.9
    assert np.mean(near_key(throttle, 1.5, 0.4)) > 0.9
    assert np.all(np.abs(steering) <= 0.6) and np.all(np.abs(throttle) <= 1.8)
    assert np.mean(np.abs(throttle) > 1.7) > 0.01  # the noise reaches the bound, unclipped
    assert np.mean(throttle > 1.0) > 0.3  # Up is held for much of a drive
    turning = np.mean(steering >= 0.3) if goal == 0 else np.mean(steering <= -0.3)
    assert (turning > 0.1) if goal != 1 else (np.mean(np.abs(steering) >= 0.3) < 0.02)
    assert 0.75 <= success.mean() < 1.0, success.mean()


def test_a_hesitant_driver_who_misses_the_stop_drives_on():
    """A hesitant person brakes to stop before the crossing, waits and goes on. One still
    rolling when the crossing begins drives on instead of coasting through it aiming to
    stop: no drive times out creeping past the crossing."""
    episodes, goal = 100, 1
    env = carlo.CarloVectorEnv("intersection", num_envs=episodes, goal=goal)
    obs, _ = env.reset(seed=7)
    human = make_driver("human", "intersection", np.full(episodes, goal), np.random.default_rng(7))
    human.hesitates[:] = True
    running, success = np.ones(episodes, dtype=bool), np.zeros(episodes, dtype=bool)
    missed_stop = np.zeros(episodes, dtype=bool)
    final = np.zeros_like(obs)
    while running.any():
        actions = human.act(obs)
        y_rel = obs[:, 1] - obs[:, 4]
        missed_stop |= running & (human.hesitation == Hesitation.DONE) & ~(human.waited > 0) & (y_rel < 0)
        obs, _, terminated, truncated, info = env.step(actions)
        ended = running & (terminated | truncated)
        success[ended] = info["is_success"][ended]
        final[ended] = obs[ended]
        running &= ~ended
    creeping = ~success & (final[:, 1] > final[:, 4]) & (final[:, 2] < 3.0)
    assert not creeping.any(), np.flatnonzero(creeping)
    assert success.mean() >= 0.8, success.mean()
    assert missed_stop.sum() >= 10  # stopping in time is not a given


@pytest.mark.parametrize("script", ["collect_data", "intent_inference", "shared_autonomy"])
def test_the_scripts_offer_the_drivers_by_name(script, capsys):
    """`--driver` takes 'expert' or 'human'; any other name gets argparse's usual error."""
    module = __import__(script)
    scenario = "intersection" if script != "shared_autonomy" else "lanechange"
    with pytest.raises(SystemExit) as stopped:
        module.parse_args(["--scenario", scenario, "--driver", "noisy"])
    assert stopped.value.code == 2
    assert "argument --driver: invalid choice: 'noisy' (choose from" in capsys.readouterr().err
