"""Simulated human drivers for intent inference and shared autonomy (Problem 4).

A driver drives N episodes at once: `driver.act(obs)` takes the (N, obs_size) batch of
one step and returns (N, 2) `[steering, throttle]`. Each episode has its own goal
(`goals`, an (N,) array of goal indices), and all randomness comes from the generator the
driver was given, so a seeded run repeats exactly.

- `ExpertDriver`: the scripted expert of `carlo.experts`, the driver whose
  demonstrations the ILDIST networks imitate.
- `NoisyHumanDriver`: a believable imperfect human at the keyboard, for lanechange and
  circularroad (where a human only steers and the scripted driver gives the throttle).

`CommonRandomNumbers` lets two rows of a batch draw the same random numbers, so that an
episode run twice (alone and assisted) meets the same lapses and the same noise.

These live in `carlo/` because they are pure NumPy on top of the experts: nothing here
imports TensorFlow.
"""
from __future__ import annotations

from collections import deque

import numpy as np

from .experts import BANG_STEERING, get_expert
from .scenarios import SCENARIOS
from .scenarios.base import DT

# Where the heading sits in each scenario's observation; the noisy human drives these.
HEADING_INDEX = {"lanechange": 2, "circularroad": 3}

# The simulated keyboard human. Each value describes people, not the task:
KEY_STEERING = BANG_STEERING  # an arrow key gives the keyboard limit, +-0.15 (spec section 3)
REACTION_DELAY = 0.3  # s: a two-choice visual reaction (left or right?) plus the key press
HEADING_TOLERANCE = 0.05  # rad, about 3 degrees: smaller misalignments go unnoticed
LAPSE_INTERVAL = 5.0  # s: on average one glance away from the screen every 5 s ...
LAPSE_DURATION = (0.5, 1.5)  # s: ... lasting about a second, as glances away from a road do;
# during it the hands stay as they were (a held key stays held), as drivers hold the
# steering wheel still while they look away.


class CommonRandomNumbers:
    """A generator for a batch whose rows come in groups that share their random numbers.

    Row i draws from stream `streams[i]`: `random`, `standard_normal` and `integers` with a
    size whose first entry is the number of rows draw one value (or row) per stream and
    give it to every row of that stream. Two runs of one episode, the human alone and the
    human with help, then see the same lapses and the same noise, so the difference
    between them is the help, not luck (common random numbers, a variance reduction).
    """

    def __init__(self, rng: np.random.Generator, streams):
        self.rng = rng
        self.streams = np.asarray(streams, dtype=np.int64)
        self.num_streams = int(self.streams.max()) + 1

    def _per_stream(self, size):
        size = (size,) if np.ndim(size) == 0 else tuple(size)
        if size[0] != len(self.streams):
            raise ValueError(f"draws of size {size} for a batch of {len(self.streams)} rows: the "
                             "first size must be the number of rows")
        return (self.num_streams,) + size[1:]

    def random(self, size):
        return self.rng.random(self._per_stream(size))[self.streams]

    def standard_normal(self, size):
        return self.rng.standard_normal(self._per_stream(size))[self.streams]

    def integers(self, low, high, size):
        return self.rng.integers(low, high, size=self._per_stream(size))[self.streams]


class ExpertDriver:
    """The scenario's scripted expert for each episode's goal, noise included."""

    def __init__(self, scenario: str, goals, rng, noise: bool = True):
        self.scenario = scenario
        self.goals = np.asarray(goals, dtype=np.int64)
        self.expert = get_expert(scenario)
        self.rng = rng
        self.noise = noise

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self.expert(obs, self.goals, self.rng, noise=self.noise)


class NoisyHumanDriver:
    """A human at the keyboard steering towards each episode's goal.

    Steering, per episode and step:
    - the human sees the road `reaction_delay` seconds late (the observation of that many
      steps ago; the start until then);
    - they hold the arrow towards the expert's aim point, +-`key_steering`, only when the
      heading is off by more than `heading_tolerance`, i.e. when the expert would steer
      the same way with the heading `heading_tolerance` to either side; otherwise they
      release the keys (steering 0);
    - a lapse (looking away) starts with probability dt / `lapse_interval` per step and
      lasts a uniform `lapse_duration` seconds; during it the keys stay as they were.
    Throttle: the scripted driver's (noisy) throttle at the current observation, which the
    course gives a human who only steers.
    """

    def __init__(self, scenario: str, goals, rng,
                 reaction_delay: float = REACTION_DELAY, heading_tolerance: float = HEADING_TOLERANCE,
                 lapse_interval: float = LAPSE_INTERVAL, lapse_duration=LAPSE_DURATION,
                 key_steering: float = KEY_STEERING):
        if scenario not in HEADING_INDEX:
            raise ValueError(f"the noisy human driver steers in {' and '.join(HEADING_INDEX)} "
                             f"(where a human only steers), not in {scenario!r}")
        if not (reaction_delay >= 0 and heading_tolerance >= 0 and lapse_interval > 0
                and 0 <= lapse_duration[0] <= lapse_duration[1]):
            raise ValueError(f"reaction_delay={reaction_delay}, heading_tolerance={heading_tolerance} "
                             f"and lapse_duration={lapse_duration} must be >= 0 (the duration a "
                             f"(shortest, longest) pair) and lapse_interval={lapse_interval} > 0")
        self.scenario = scenario
        self.goals = np.asarray(goals, dtype=np.int64)
        self.rng = rng
        self.expert = get_expert(scenario)
        self.heading_index = HEADING_INDEX[scenario]
        self.delay_steps = int(round(reaction_delay / DT))
        self.heading_tolerance = heading_tolerance
        self.lapse_probability = DT / lapse_interval
        self.lapse_steps = (int(round(lapse_duration[0] / DT)), int(round(lapse_duration[1] / DT)))
        self.key_steering = key_steering
        n = len(self.goals)
        self._seen = deque(maxlen=self.delay_steps + 1)
        self.keys = np.zeros(n)  # the steering the keys held give
        self.lapse_left = np.zeros(n, dtype=np.int64)
        self.lapsing = np.zeros(n, dtype=bool)  # whether the last act() was in a lapse

    def key_press(self, obs: np.ndarray) -> np.ndarray:
        """-1, 0 or +1 per episode: the arrow a human who sees `obs` holds."""
        turns = []
        for offset in (self.heading_tolerance, -self.heading_tolerance):
            seen = np.array(obs, dtype=np.float64)
            seen[:, self.heading_index] += offset
            turns.append(np.sign(self.expert(seen, self.goals, noise=False)[:, 0]))
        return np.where(turns[0] == turns[1], turns[0], 0.0)

    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64)
        if not self._seen:
            self._seen.extend([obs] * (self.delay_steps + 1))
        else:
            self._seen.append(obs)
        n = len(obs)
        # Draw for every row each step, so that rows sharing a stream stay in step.
        starts = self.rng.random(n) < self.lapse_probability
        durations = self.rng.integers(self.lapse_steps[0], self.lapse_steps[1] + 1, size=n)
        starting = (self.lapse_left == 0) & starts
        self.lapse_left = np.where(starting, durations, self.lapse_left)
        self.lapsing = self.lapse_left > 0
        attending = self.key_steering * self.key_press(self._seen[0])
        self.keys = np.where(self.lapsing, self.keys, attending)
        self.lapse_left = np.maximum(self.lapse_left - 1, 0)
        throttle = self.expert(obs, self.goals, self.rng, noise=True)[:, 1]
        return np.stack([self.keys, throttle], axis=1)


DRIVERS = {"expert": ExpertDriver, "noisy": NoisyHumanDriver}


def make_driver(name: str, scenario: str, goals, rng, **options):
    """A simulated driver by name, 'expert' or 'noisy', for N episodes of `scenario`."""
    if name not in DRIVERS:
        raise ValueError(f"unknown driver {name!r}: choose one of {', '.join(DRIVERS)}")
    if scenario not in SCENARIOS:
        raise ValueError(f"unknown scenario {scenario!r}: choose one of {', '.join(SCENARIOS)}")
    return DRIVERS[name](scenario, goals, rng, **options)


def draw_episode_goals(scenario: str, episodes: int, seed: int, goal: str | None = None) -> np.ndarray:
    """The simulated driver's goal index in each episode: `goal` in every one, or drawn
    per episode from a generator seeded by `seed` (the scripts' and the report's rule)."""
    names = SCENARIOS[scenario].goals
    if goal is not None:
        return np.full(episodes, names.index(goal))
    return np.random.default_rng(seed).integers(len(names), size=episodes)
