"""Batched twins of the scenarios: N episodes stepped in lockstep with NumPy.

`CarloVectorEnv` runs the same `advance` as the scalar envs, on arrays of N cars. Each
sub-env has its own generator, seeded as the scalar env would be, so sub-env i seeded
with `seed + i` retraces a scalar env seeded with `seed + i` under the same actions.

Autoreset is Gymnasium's "next step" mode, as in `CartPoleVectorEnv`: the step after an
episode ends resets that sub-env (its action is ignored) and returns the new start with
reward 0 and no episode end.
"""
from __future__ import annotations

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .scenarios.base import (DEFAULT_T, DT, EgoBatch, advance, clip_actions, parse_goal,
                             parse_time_limit, validate_actions)
from .scenarios import SCENARIOS


class CarloVectorEnv(VectorEnv):
    """N episodes of one scenario. `scenario` is a name or a scenario class; `goal` is one
    goal (a name or an index) for every episode, or a sequence of num_envs goals, one per
    row: row i then ends and is scored as a scalar env of goal[i] would be."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, scenario, num_envs: int = 1, goal=0, T: float = DEFAULT_T, **kwargs):
        if kwargs.pop("render_mode", None) is not None:
            raise ValueError("the batched env does not render: use the scalar env for pictures")
        if kwargs:
            raise TypeError(f"unexpected arguments {sorted(kwargs)}")
        if isinstance(scenario, str):
            if scenario not in SCENARIOS:
                raise ValueError(f"unknown scenario {scenario!r}: choose one of {', '.join(SCENARIOS)}")
            scenario = SCENARIOS[scenario]
        if int(num_envs) < 1:
            raise ValueError(f"num_envs must be at least 1, got {num_envs}")
        self.scenario = scenario
        self.num_envs = int(num_envs)
        self.goal = self._parse_goals(goal, scenario)
        self.goals = scenario.goals
        self.dt = DT
        self.single_action_space = scenario().action_space
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.T = T  # also sets the observation spaces, whose bounds depend on T
        self.render_mode = None
        self.state = EgoBatch(self.num_envs, scenario)
        self._rngs: list[np.random.Generator] = [seeding.np_random(None)[0] for _ in range(self.num_envs)]
        self._needs_reset = np.zeros(self.num_envs, dtype=bool)
        self._started = False

    @property
    def T(self) -> float:
        """The time limit in seconds of every sub-env's episodes."""
        return self._T

    @T.setter
    def T(self, value):
        self._T = parse_time_limit(value)
        self.single_observation_space = self.scenario.observation_space_for(self._T)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)

    def _parse_goals(self, goal, scenario):
        """One goal index for every row, or (a sequence of num_envs goals) an index array."""
        if isinstance(goal, (str, int, np.integer)):
            return parse_goal(goal, scenario.goals, scenario.name)
        per_row = np.array([parse_goal(g.item() if isinstance(g, np.generic) else g,
                                       scenario.goals, scenario.name) for g in goal], dtype=np.int64)
        if len(per_row) != self.num_envs:
            raise ValueError(f"got {len(per_row)} goals for {self.num_envs} envs: give one goal, "
                             "or one per env")
        return per_row

    def _seeds(self, seed) -> list:
        if seed is None:
            return [None] * self.num_envs
        if isinstance(seed, (int, np.integer)):
            return [int(seed) + i for i in range(self.num_envs)]
        seeds = list(seed)
        if len(seeds) != self.num_envs:
            raise ValueError(f"got {len(seeds)} seeds for {self.num_envs} envs")
        return seeds

    def _reset_rows(self, rows):
        if len(rows):
            self.state.set_rows(rows, [self.scenario.draw_start(self._rngs[i]) for i in rows])

    def reset(self, *, seed=None, options: dict | None = None):
        """Reset every sub-env (or those in `options["reset_mask"]`)."""
        mask = np.ones(self.num_envs, dtype=bool)
        if options and "reset_mask" in options:
            mask = np.asarray(options["reset_mask"], dtype=bool)
        for i, s in enumerate(self._seeds(seed)):
            if mask[i] and (s is not None or not self._started):
                self._rngs[i] = seeding.np_random(s)[0]
        self._reset_rows(np.flatnonzero(mask))
        self._needs_reset[mask] = False
        self._started = True
        return self.scenario.observe(self.state), {}

    def step(self, actions):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        controls = clip_actions(validate_actions(actions, self.num_envs))
        restarting = self._needs_reset
        obs, reward, terminated, truncated, info = advance(self.scenario, self.state, controls,
                                                           self.goal, self.T)
        if restarting.any():  # next-step autoreset: these rows start over instead
            rows = np.flatnonzero(restarting)
            self._reset_rows(rows)
            obs[rows] = self.scenario.observe(self.state)[rows]
            reward[rows] = 0.0
            terminated[rows] = truncated[rows] = False
            for key, value in info.items():
                value[rows] = -1 if key == "reached_goal" else False
        self._needs_reset = terminated | truncated
        return obs, reward, terminated, truncated, info

    @property
    def t(self) -> np.ndarray:
        """Each sub-env's clock."""
        return self.state.t

    @property
    def poses(self) -> np.ndarray:
        """(N, 3): each car's x, y and heading now."""
        return np.stack([self.state.x, self.state.y, self.state.heading], axis=1)


def _fixed(scenario_class):
    """A CarloVectorEnv subclass for one scenario: the vector entry point of its id."""
    class Fixed(CarloVectorEnv):
        def __init__(self, num_envs: int = 1, goal=0, T: float = DEFAULT_T, **kwargs):
            super().__init__(scenario_class, num_envs=num_envs, goal=goal, T=T, **kwargs)

    Fixed.__name__ = Fixed.__qualname__ = scenario_class.__name__.replace("Scenario", "VectorEnv")
    Fixed.__doc__ = f"N {scenario_class.name} episodes in lockstep; see CarloVectorEnv."
    return Fixed


IntersectionVectorEnv = _fixed(SCENARIOS["intersection"])
LanechangeVectorEnv = _fixed(SCENARIOS["lanechange"])
CircularroadVectorEnv = _fixed(SCENARIOS["circularroad"])
