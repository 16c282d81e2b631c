"""What the three scenarios share: the rules of spec section 3 and the batched step.

Every scenario is written once, batched: its state is a set of arrays over N cars, and a
scenario class supplies four array functions (`draw_start`, `observe`, `collides`,
`target_distances`) plus the drawing of its world. `advance` applies the rules to N cars;
the Gymnasium env is its N = 1 case and `carlo.vector.CarloVectorEnv` its N > 1 case, so
the two cannot drift apart.
"""
from __future__ import annotations

import numpy as np
import gymnasium as gym
from gymnasium import spaces

from ..agents import CAR_FRICTION, CAR_SIZE, Car
from ..entities import bicycle_step, speed_of
from ..geometry import Point, point_rectangle_distance, rectangle_box_overlap, rectangle_corners

DT = 0.1
DEFAULT_T = 200 * DT - DT / 2  # the course's test scripts: at most 200 steps
STEERING_LIMIT = 0.5
THROTTLE_MIN, THROTTLE_MAX = -2.0, 1.5
EGO_MAX_SPEED = 30.0
EGO_MIN_SPEED = 0.0
TARGET_RADIUS = 1.0
COLLISION_REWARD = -200.0
DISTANCE_REWARD_SCALE = 0.01
KEYBOARD_THROTTLE_LIMIT = 1.5
PPM = 5  # pixels per metre when drawn

# Shared by intersection and lanechange.
MAP_WIDTH, MAP_HEIGHT = 80.0, 120.0
LANE_WIDTH = 4.4
SIDEWALK_WIDTH = 2.0
LANE_MARKER_HEIGHT = 3.8
LANE_MARKER_WIDTH = 0.5
BUILDING_WIDTH = (MAP_WIDTH - 2 * SIDEWALK_WIDTH - 2 * LANE_WIDTH - LANE_MARKER_WIDTH) / 2.0
LANE_MARKER_SPACING = 2 * LANE_MARKER_HEIGHT


class EgoBatch:
    """The state of N ego cars: arrays x, y, heading, vx, vy, the clock t, and `layout`,
    the one number that draws a scenario's map (the intersection's height; 0 otherwise).

    `geometry` holds the arrays that the layout fixes for the episode (obstacles,
    targets), computed once at reset by the scenario's `layout_geometry`.
    """

    FIELDS = ("x", "y", "heading", "vx", "vy", "layout")

    def __init__(self, num_envs: int, scenario):
        for name in self.FIELDS:
            setattr(self, name, np.zeros(num_envs))
        self.t = np.zeros(num_envs)
        self.scenario = scenario
        self.geometry = scenario.layout_geometry(self.layout)

    def set_rows(self, rows, starts):
        """Start rows `rows` from `starts`, one (x, y, heading, vx, vy, layout) each."""
        starts = np.asarray(starts, dtype=float).reshape(len(rows), len(self.FIELDS))
        for k, name in enumerate(self.FIELDS):
            getattr(self, name)[rows] = starts[:, k]
        self.t[rows] = 0.0
        for name, value in self.scenario.layout_geometry(starts[:, 5]).items():
            self.geometry[name][rows] = value

    @property
    def speed(self) -> np.ndarray:
        return speed_of(self.vx, self.vy)


def parse_goal(goal, goals: tuple[str, ...], scenario: str) -> int:
    """A goal given by index (len(goals) = any goal) or name ('all' = any goal)."""
    names = list(goals) + ["all"]
    if isinstance(goal, str):
        if goal in names:
            return names.index(goal)
    elif isinstance(goal, (int, np.integer)) and not isinstance(goal, bool) and 0 <= goal <= len(goals):
        return int(goal)
    raise ValueError(f"unknown goal {goal!r} for scenario {scenario!r}: choose one of "
                     f"{', '.join(names)} or an index 0-{len(goals)}")


def validate_actions(actions, num_envs: int) -> np.ndarray:
    """Actions as an (N, 2) float array; NaN, infinity or a wrong shape is a ValueError."""
    try:
        arr = np.asarray(actions, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ValueError(f"action {actions!r} is not numeric: give [steering, throttle]") from err
    if arr.size != 2 * num_envs or (num_envs == 1 and arr.ndim > 2) or (num_envs > 1 and arr.shape != (num_envs, 2)):
        expected = "(2,)" if num_envs == 1 else f"({num_envs}, 2)"
        raise ValueError(f"action {actions!r} has shape {arr.shape}, expected {expected}: "
                         "[steering, throttle] per car")
    arr = arr.reshape(num_envs, 2)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"action {actions!r} is not finite: steering and throttle must be numbers")
    return arr


def advance(scenario, state: EgoBatch, actions: np.ndarray, goal: int, T: float):
    """Step N cars by one tick of dt under the scenario's rules.

    actions: validated (N, 2). Returns (reward, terminated, truncated, info) arrays.
    """
    steering = np.clip(actions[:, 0], -STEERING_LIMIT, STEERING_LIMIT)
    throttle = np.clip(actions[:, 1], THROTTLE_MIN, THROTTLE_MAX)
    state.x, state.y, state.heading, state.vx, state.vy = bicycle_step(
        state.x, state.y, state.heading, state.speed, steering, throttle,
        lr=max(CAR_SIZE.x, CAR_SIZE.y) / 2.0, friction=CAR_FRICTION,
        min_speed=EGO_MIN_SPEED, max_speed=EGO_MAX_SPEED, dt=DT)
    state.t = state.t + DT
    collision = scenario.collides(state)
    distance, reached = scenario.goal_progress(state, goal)
    target_reached = reached >= 0
    truncated = state.t >= T
    success = scenario.success(state, goal, collision, target_reached, truncated, reached)
    reward = np.where(collision, COLLISION_REWARD, -DISTANCE_REWARD_SCALE * distance)
    info = {"collision": collision, "target_reached": target_reached,
            "reached_goal": reached, "is_success": success}
    return reward, collision | target_reached, truncated, info


def bounds_to_boxes(bounds: np.ndarray) -> np.ndarray:
    """[x_min, x_max, y_min, y_max] to the [centre_x, centre_y, half_width, half_height]
    that the overlap test takes."""
    bounds = np.asarray(bounds, dtype=float)
    x0, x1, y0, y1 = (bounds[..., k] for k in range(4))
    return np.stack([(x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 2, (y1 - y0) / 2], axis=-1)


def ego_corners(state: EgoBatch) -> np.ndarray:
    return rectangle_corners(state.x, state.y, state.heading, CAR_SIZE.x, CAR_SIZE.y)


def ego_distance_to(state: EgoBatch, px, py) -> np.ndarray:
    """Distance from points (N, K) to each of the N ego rectangles: (N, K)."""
    return point_rectangle_distance(px, py, state.x[:, None], state.y[:, None],
                                    state.heading[:, None], CAR_SIZE.x, CAR_SIZE.y)


class CarloScenario(gym.Env):
    """The Gymnasium env shared by the scenarios; see each scenario's docstring."""

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 20}

    name: str = ""
    goals: tuple[str, ...] = ()
    observation_size: int = 0
    keyboard_steering_limit: float = STEERING_LIMIT

    def __init__(self, goal=0, render_mode: str | None = None, T: float = DEFAULT_T):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unknown render_mode {render_mode!r}: choose one of "
                             f"{', '.join(self.metadata['render_modes'])} or None")
        self.goal = parse_goal(goal, self.goals, self.name)
        self.render_mode = render_mode
        self.dt = DT
        self.T = T
        self.observation_space = spaces.Box(-np.inf, np.inf, (self.observation_size,), np.float64)
        self.action_space = spaces.Box(np.array([-STEERING_LIMIT, THROTTLE_MIN], np.float32),
                                       np.array([STEERING_LIMIT, THROTTLE_MAX], np.float32))
        self._state = EgoBatch(1, type(self))
        self._renderer = None
        self._text = None
        self.world = None
        self.ego = None

    # ---- the batched functions each scenario supplies -----------------------------------
    @staticmethod
    def draw_start(rng: np.random.Generator) -> tuple:
        """Draw one start (x, y, heading, vx, vy, layout) from rng, in the course's order."""
        raise NotImplementedError

    @classmethod
    def observe(cls, state: EgoBatch) -> np.ndarray:
        raise NotImplementedError

    @classmethod
    def layout_geometry(cls, layout: np.ndarray) -> dict:
        """Arrays fixed by the layouts (M,): "boxes" (M, K, 4) as [centre_x, centre_y,
        half_width, half_height], "circles" (M, P, 3) as [x, y, radius] and "targets"
        (M, G, 2), each where the scenario has them."""
        raise NotImplementedError

    @classmethod
    def collides(cls, state: EgoBatch) -> np.ndarray:
        """Whether each ego overlaps one of the layout's boxes or circles."""
        geometry = state.geometry
        hit = np.zeros(state.x.shape, dtype=bool)
        if "boxes" in geometry:
            cos, sin = np.cos(state.heading)[:, None], np.sin(state.heading)[:, None]
            hit |= rectangle_box_overlap(state.x[:, None], state.y[:, None], cos, sin,
                                         CAR_SIZE.x, CAR_SIZE.y, geometry["boxes"]).any(axis=1)
        if "circles" in geometry:
            circles = geometry["circles"]
            distance = ego_distance_to(state, circles[..., 0], circles[..., 1])
            hit |= (distance <= circles[..., 2]).any(axis=1)
        return hit

    @classmethod
    def goal_progress(cls, state: EgoBatch, goal: int):
        """(distance to the active target, index of the target reached or -1) per car."""
        targets = state.geometry["targets"]
        distances = ego_distance_to(state, targets[..., 0], targets[..., 1])  # (N, G)
        if goal == len(cls.goals):  # any goal: the nearest target is the active one
            nearest = np.argmin(distances, axis=1)
            distance = distances[np.arange(len(nearest)), nearest]
            reached = np.where(distance < TARGET_RADIUS, nearest, -1)
        else:
            distance = distances[:, goal]
            reached = np.where(distance < TARGET_RADIUS, goal, -1)
        return distance, reached

    @classmethod
    def success(cls, state, goal, collision, target_reached, truncated, reached):
        return target_reached & ~collision

    def build_world(self, layout: float):
        """The CARLO world of one layout, without the ego car."""
        raise NotImplementedError

    # ---- Gymnasium API ---------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        start = self.draw_start(self.np_random)
        self._state.set_rows([0], start)
        self.world = self.build_world(start[5])
        self.ego = Car(Point(start[0], start[1]), start[2])
        self.ego.velocity = Point(start[3], start[4])
        self.ego.min_speed, self.ego.max_speed = EGO_MIN_SPEED, EGO_MAX_SPEED
        self.world.add(self.ego)
        self._text = None
        if self._renderer is not None:
            self._renderer.set_world(self.world)
        if self.render_mode == "human":
            self.render()
        return self.observe(self._state)[0], {}

    def step(self, action):
        if self.ego is None:
            raise RuntimeError("call reset() before step()")
        actions = validate_actions(action, 1)
        state, ego = self._state, self.ego
        self._sync_from_ego()
        reward, terminated, truncated, info = advance(self, state, actions, self.goal, self.T)
        ego._x, ego._y, ego._heading = float(state.x[0]), float(state.y[0]), float(state.heading[0])
        ego._vx, ego._vy = float(state.vx[0]), float(state.vy[0])
        ego.set_control(*np.clip(actions[0], [-STEERING_LIMIT, THROTTLE_MIN],
                                 [STEERING_LIMIT, THROTTLE_MAX]))
        self.world.t = float(state.t[0])
        info = {key: value[0].item() for key, value in info.items()}
        if self.render_mode == "human":
            self.render()
        return (self.observe(state)[0], float(reward[0]), bool(terminated[0]),
                bool(truncated[0]), info)

    # ---- CARLO-style attributes ---------------------------------------------------------
    def _sync_from_ego(self):
        """Copy the ego's state into the arrays: CARLO code may have set it by hand."""
        state, ego = self._state, self.ego
        state.x[0], state.y[0], state.heading[0] = ego._x, ego._y, ego._heading
        state.vx[0], state.vy[0], state.t[0] = ego._vx, ego._vy, self.world.t

    def _current(self) -> dict:
        self._sync_from_ego()
        collision = self.collides(self._state)
        _, reached = self.goal_progress(self._state, self.goal)
        return {"collision": bool(collision[0]), "target_reached": bool(reached[0] >= 0)}

    @property
    def target_reached(self) -> bool:
        return self._current()["target_reached"]

    @property
    def collision_exists(self) -> bool:
        return self._current()["collision"]

    @property
    def active_goal(self) -> int:
        return self.goal

    @property
    def t(self) -> float:
        return self.world.t if self.world is not None else 0.0

    # ---- drawing ---------------------------------------------------------------------
    def write(self, text: str):
        """Show `text` over the scene (intent inference uses this)."""
        self._text = text
        if self._renderer is not None:
            self._renderer.write(text)

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode: pass render_mode="
                            "'human' or 'rgb_array' when making the env")
            return None
        if self.world is None:
            raise RuntimeError("call reset() before render()")
        from ..rendering import WorldRenderer

        if self._renderer is None:
            self._renderer = WorldRenderer(self.world, mode=self.render_mode,
                                           fps=self.metadata["render_fps"])
        self._renderer.write(self._text)
        if self.render_mode == "rgb_array":
            return self._renderer.frame()
        self._renderer.draw()
        return None

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
