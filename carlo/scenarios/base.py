"""What the three scenarios share: the common rules (action limits, episode ends, targets,
keyboard limits) and the batched step.

Every scenario is written once, batched: its state is a set of arrays over N cars, and a
scenario class supplies a few array functions (`draw_start`, `layout_geometry`,
`observe`, and where its rules differ `collides`, `goal_progress`, `success`) plus the
CARLO world it draws. `advance` applies the rules to N cars; the Gymnasium env is its
N = 1 case and `carlo.vector.CarloVectorEnv` its N > 1 case, so the two cannot drift
apart.

Speed: a step transforms the layout's points (obstacle centres, targets) into each car's
frame once (`CarFrame`); every overlap and distance test of the step is arithmetic on
those arrays. At N = 1 the cost is the number of NumPy calls, so the step makes few.
"""
from __future__ import annotations

import math

import numpy as np
import gymnasium as gym
from gymnasium import spaces

from ..agents import CAR_FRICTION, CAR_SIZE, Car
from ..entities import TWO_PI, bicycle_step, speed_of  # noqa: F401  (TWO_PI: shared with the scenarios)
from ..geometry import (Point, local_rectangle_box_overlap, local_rectangle_distance,
                        local_rectangle_farthest, points_in_frame, rectangle_corners)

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
CAR_HALF_LENGTH, CAR_HALF_WIDTH = CAR_SIZE.x / 2.0, CAR_SIZE.y / 2.0
CAR_REAR_DIST = max(CAR_SIZE.x, CAR_SIZE.y) / 2.0  # lr = lf of the bicycle model
ACTION_LOW = np.array([-STEERING_LIMIT, THROTTLE_MIN])
ACTION_HIGH = np.array([STEERING_LIMIT, THROTTLE_MAX])
# The speed is the norm of the velocity, which rounding can put a hair above the clip.
SPEED_BOUND = EGO_MAX_SPEED * (1 + 1e-12)

# Shared by intersection and lanechange.
MAP_WIDTH, MAP_HEIGHT = 80.0, 120.0
LANE_WIDTH = 4.4
SIDEWALK_WIDTH = 2.0
LANE_MARKER_HEIGHT = 3.8
LANE_MARKER_WIDTH = 0.5
BUILDING_WIDTH = (MAP_WIDTH - 2 * SIDEWALK_WIDTH - 2 * LANE_WIDTH - LANE_MARKER_WIDTH) / 2.0
LANE_MARKER_SPACING = 2 * LANE_MARKER_HEIGHT

# The layout's shapes, in the order their reference points are laid out (see EgoBatch).
POINT_GROUPS = ("boxes", "circles", "rings", "targets")


class EgoBatch:
    """The state of N ego cars: arrays x, y, heading, vx, vy, the clock t, and `layout`,
    the one number that draws a scenario's map (the intersection's height; 0 otherwise).

    `shapes` holds what the layout fixes for the episode (obstacles, targets), from the
    scenario's `layout_geometry`, turned so that N is the last axis: group -> (C, K, N),
    C the numbers of one shape (a box's [centre x, centre y, half width, half height]),
    K the shapes. `points_x`, `points_y` (M, N) line up every shape's reference point (a
    box's or a circle's centre, a target), group after group as `point_rows` says, so that
    a step moves them all into the cars' frames at once. N last: NumPy's loops then run
    along the thousand cars, not along a handful of shapes.
    """

    FIELDS = ("x", "y", "heading", "vx", "vy", "layout")

    def __init__(self, num_envs: int, scenario):
        for name in self.FIELDS:
            setattr(self, name, np.zeros(num_envs))
        self.t = np.zeros(num_envs)
        self.scenario = scenario
        self.shapes = {name: np.ascontiguousarray(np.transpose(value, (2, 1, 0)))
                       for name, value in scenario.layout_geometry(self.layout).items()}
        self.point_rows, start = {}, 0
        for name in POINT_GROUPS:
            if name in self.shapes:
                count = self.shapes[name].shape[1]
                self.point_rows[name] = slice(start, start + count)
                start += count
        self.points_x, self.points_y = np.zeros((start, num_envs)), np.zeros((start, num_envs))
        self._update_points(slice(None))

    def _update_points(self, envs):
        for name, rows in self.point_rows.items():
            self.points_x[rows, envs] = self.shapes[name][0][:, envs]
            self.points_y[rows, envs] = self.shapes[name][1][:, envs]

    def set_rows(self, envs, starts):
        """Start the cars `envs` (indices) from `starts`, one (x, y, heading, vx, vy,
        layout) each."""
        starts = np.asarray(starts, dtype=float).reshape(len(envs), len(self.FIELDS))
        for k, name in enumerate(self.FIELDS):
            getattr(self, name)[envs] = starts[:, k]
        self.t[envs] = 0.0
        for name, value in self.scenario.layout_geometry(starts[:, 5]).items():
            self.shapes[name][:, :, envs] = np.transpose(value, (2, 1, 0))
        self._update_points(envs)

    @property
    def speed(self) -> np.ndarray:
        return speed_of(self.vx, self.vy)


class CarFrame:
    """The layout's reference points seen from each car, computed once a step.

    `dx, dy` (M, N): each point minus the car's centre; `along, across`: the same offset
    in the car's axes; `cos, sin` (N,): the car's axis. `rows(group)` says which rows
    hold a group's points, `distance(group)` their distance to each car's rectangle
    (0 inside; computed for every group but the boxes, whose separating-axis test needs
    none).
    """

    def __init__(self, state: EgoBatch):
        self.cos, self.sin = np.cos(state.heading), np.sin(state.heading)
        self.dx, self.dy, self.along, self.across = points_in_frame(
            state.points_x, state.points_y, state.x, state.y, self.cos, self.sin)
        self.point_rows = state.point_rows
        self._first = state.point_rows["boxes"].stop if "boxes" in state.point_rows else 0
        self._distance = local_rectangle_distance(self.along[self._first:],
                                                  self.across[self._first:],
                                                  CAR_HALF_LENGTH, CAR_HALF_WIDTH)

    def rows(self, group: str) -> slice:
        return self.point_rows[group]

    def distance(self, group: str) -> np.ndarray:
        rows = self.point_rows[group]
        return self._distance[rows.start - self._first:rows.stop - self._first]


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


def parse_time_limit(T) -> float:
    """The episode time limit in seconds: a positive number (inf for none)."""
    try:
        value = float(T)
    except (TypeError, ValueError):
        value = math.nan
    if not value > 0:  # also catches NaN
        raise ValueError(f"time limit T={T!r} must be a positive number of seconds "
                         f"(the default {DEFAULT_T} gives 200 steps; inf gives no limit)")
    return value


def validate_actions(actions, num_envs: int) -> np.ndarray:
    """Actions as an (N, 2) float array; NaN, infinity or a wrong shape is a ValueError."""
    try:
        arr = np.asarray(actions, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ValueError(f"action {actions!r} is not numeric: give [steering, throttle]") from err
    if arr.shape != (num_envs, 2) and not (num_envs == 1 and arr.shape == (2,)):
        expected = "(2,)" if num_envs == 1 else f"({num_envs}, 2)"
        shown = f"{actions!r} " if arr.size <= 8 else ""  # a big batch would flood the message
        raise ValueError(f"action {shown}has shape {arr.shape}, expected {expected}: "
                         "[steering, throttle] per car")
    arr = arr.reshape(num_envs, 2)
    if not np.isfinite(arr).all():
        row = int(np.argmin(np.isfinite(arr).all(axis=1)))
        where = "" if num_envs == 1 else f" of sub-env {row}"
        raise ValueError(f"action {arr[row].tolist()}{where} is not finite: steering and "
                         "throttle must be finite numbers")
    return arr


def clip_actions(actions: np.ndarray) -> np.ndarray:
    """Clip (N, 2) actions to steering [-0.5, 0.5] and throttle [-2, 1.5], as the course did.

    Returns (2, N): the steering row and the throttle row, each contiguous (NumPy is
    slow on a last axis of length 2, so the columns are turned into rows first).
    """
    return np.minimum(np.maximum(np.ascontiguousarray(actions.T), ACTION_LOW[:, None]),
                      ACTION_HIGH[:, None])


def advance(scenario, state: EgoBatch, controls: np.ndarray, goal: int, T: float):
    """Step N cars by one tick of dt under the scenario's rules.

    controls: (2, N) steering and throttle, as `clip_actions` gives them. Returns
    (observation, reward, terminated, truncated, info) arrays.
    """
    state.x, state.y, state.heading, state.vx, state.vy = bicycle_step(
        state.x, state.y, state.heading, state.speed, controls[0], controls[1],
        lr=CAR_REAR_DIST, friction=CAR_FRICTION, min_speed=EGO_MIN_SPEED,
        max_speed=EGO_MAX_SPEED, dt=DT)
    state.t = state.t + DT
    frame = CarFrame(state)
    collision = scenario.collides(state, frame)
    distance, reached = scenario.goal_progress(state, goal, frame)
    target_reached = reached >= 0
    truncated = state.t >= T
    success = scenario.success(state, goal, collision, target_reached, truncated, reached, frame)
    reward = np.where(collision, COLLISION_REWARD, -DISTANCE_REWARD_SCALE * distance)
    info = {"collision": collision, "target_reached": target_reached,
            "reached_goal": reached, "is_success": success}
    return (scenario.observe(state, frame), reward, collision | target_reached, truncated, info)


def bounds_to_boxes(bounds: np.ndarray) -> np.ndarray:
    """[x_min, x_max, y_min, y_max] to the [centre_x, centre_y, half_width, half_height]
    that the overlap test takes."""
    bounds = np.asarray(bounds, dtype=float)
    x0, x1, y0, y1 = (bounds[..., k] for k in range(4))
    return np.stack([(x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 2, (y1 - y0) / 2], axis=-1)


def ego_corners(state: EgoBatch) -> np.ndarray:
    return rectangle_corners(state.x, state.y, state.heading, CAR_SIZE.x, CAR_SIZE.y)


def position_reach(T: float) -> float:
    """How far a car's centre can get from its start within time limit T: at most
    EGO_MAX_SPEED * dt a tick, and an episode has at most T / dt + 1 ticks (a margin of
    one more covers the clock's rounding). Honest bounds for positions that no wall holds."""
    return EGO_MAX_SPEED * (T + 2 * DT)


class CarloScenario(gym.Env):
    """The Gymnasium env shared by the scenarios; see each scenario's docstring."""

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 20}

    name: str = ""
    goals: tuple[str, ...] = ()
    # The observation's entries by name, in order: every column index elsewhere is
    # `column(name)`. The angles among them wrap at 2 pi (the networks see (cos, sin)).
    observation_names: tuple[str, ...] = ()
    angle_observations: tuple[str, ...] = ()
    observation_size: int = 0
    keyboard_steering_limit: float = STEERING_LIMIT

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        cls.observation_size = len(cls.observation_names)

    @classmethod
    def column(cls, name: str) -> int:
        """The index of the observation entry `name` (ValueError naming the valid ones)."""
        if name not in cls.observation_names:
            raise ValueError(f"the {cls.name} observation has no {name!r}: its entries are "
                             f"{', '.join(cls.observation_names)}")
        return cls.observation_names.index(name)

    @classmethod
    def entries(cls, obs: np.ndarray, *names: str) -> tuple:
        """The named columns of a batch of observations (N, d), one (N,) array each."""
        return tuple(obs[:, cls.column(name)] for name in names)

    def __init__(self, goal=0, render_mode: str | None = None, T: float = DEFAULT_T):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unknown render_mode {render_mode!r}: choose one of "
                             f"{', '.join(self.metadata['render_modes'])} or None")
        self.goal = parse_goal(goal, self.goals, self.name)
        self.render_mode = render_mode
        self.dt = DT
        self.T = T  # also sets observation_space, whose position bounds depend on T
        self.action_space = spaces.Box(ACTION_LOW.astype(np.float32), ACTION_HIGH.astype(np.float32))
        self._state = EgoBatch(1, type(self))
        self._renderer = None
        self._text = None
        self.world = None
        self.ego = None

    @property
    def T(self) -> float:
        """The time limit in seconds: an episode is truncated once t >= T."""
        return self._T

    @T.setter
    def T(self, value):
        self._T = parse_time_limit(value)
        self.observation_space = self.observation_space_for(self._T)

    @classmethod
    def observation_space_for(cls, T: float) -> spaces.Box:
        """The observation space: finite bounds that hold for episodes of time limit T."""
        low, high = cls.observation_bounds(T)
        return spaces.Box(np.asarray(low, dtype=np.float64), np.asarray(high, dtype=np.float64),
                          dtype=np.float64)

    # ---- the batched functions each scenario supplies -----------------------------------
    @staticmethod
    def draw_start(rng: np.random.Generator) -> tuple:
        """Draw one start (x, y, heading, vx, vy, layout) from rng, in the course's order."""
        raise NotImplementedError

    @classmethod
    def observation_bounds(cls, T: float) -> tuple[list, list]:
        """(low, high) of each observation entry over episodes of time limit T."""
        raise NotImplementedError

    @classmethod
    def observe(cls, state: EgoBatch, frame: CarFrame | None = None) -> np.ndarray:
        raise NotImplementedError

    @classmethod
    def layout_geometry(cls, layout: np.ndarray) -> dict:
        """Arrays fixed by the layouts (M,): "boxes" (M, K, 4) as [centre_x, centre_y,
        half_width, half_height], "circles" (M, P, 3) as [x, y, radius], "rings" (M, R, 4)
        as [x, y, inner radius, outer radius] and "targets" (M, G, 2), each where the
        scenario has them."""
        raise NotImplementedError

    @classmethod
    def collides(cls, state: EgoBatch, frame: CarFrame | None = None) -> np.ndarray:
        """Whether each ego overlaps one of the layout's boxes, circles or rings."""
        frame = CarFrame(state) if frame is None else frame
        shapes = state.shapes
        hit = np.zeros(state.x.shape, dtype=bool)
        if "boxes" in shapes:
            rows = frame.rows("boxes")
            hit |= local_rectangle_box_overlap(
                frame.dx[rows], frame.dy[rows], frame.along[rows], frame.across[rows],
                frame.cos, frame.sin, CAR_HALF_LENGTH, CAR_HALF_WIDTH,
                shapes["boxes"][2], shapes["boxes"][3]).any(axis=0)
        if "circles" in shapes:
            hit |= (frame.distance("circles") <= shapes["circles"][2]).any(axis=0)
        if "rings" in shapes:
            rows = frame.rows("rings")
            # A connected shape covers every radius between its nearest and farthest point.
            farthest = local_rectangle_farthest(frame.along[rows], frame.across[rows],
                                                CAR_HALF_LENGTH, CAR_HALF_WIDTH)
            hit |= ((farthest >= shapes["rings"][2])
                    & (frame.distance("rings") <= shapes["rings"][3])).any(axis=0)
        return hit

    @classmethod
    def goal_progress(cls, state: EgoBatch, goal: int, frame: CarFrame | None = None):
        """(distance to the active target, index of the target reached or -1) per car.
        `goal`: one index for every car, or an (N,) array of them (a goal per row)."""
        frame = CarFrame(state) if frame is None else frame
        distances = frame.distance("targets")  # (G, N)
        if np.ndim(goal) == 0:
            if goal == len(cls.goals):  # any goal: the nearest target is the active one
                active = np.argmin(distances, axis=0)
                distance = distances.min(axis=0)
            else:
                active, distance = goal, distances[goal]
        else:
            goal = np.asarray(goal)
            active = np.where(goal == len(cls.goals), np.argmin(distances, axis=0), goal)
            distance = distances[active, np.arange(distances.shape[1])]
        return distance, np.where(distance < TARGET_RADIUS, active, -1)

    @classmethod
    def success(cls, state, goal, collision, target_reached, truncated, reached, frame=None):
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
        controls = clip_actions(validate_actions(action, 1))
        state, ego = self._state, self.ego
        self._sync_from_ego()
        obs, reward, terminated, truncated, info = advance(self, state, controls, self.goal, self.T)
        ego._x, ego._y, ego._heading = state.x.item(), state.y.item(), state.heading.item()
        ego._vx, ego._vy = state.vx.item(), state.vy.item()
        ego.set_control(controls[0, 0], controls[1, 0])
        self.world.t = state.t.item()
        info = {key: value.item() for key, value in info.items()}
        if self.render_mode == "human":
            self.render()
        return obs[0], reward.item(), terminated.item(), truncated.item(), info

    # ---- CARLO-style attributes ---------------------------------------------------------
    def _sync_from_ego(self):
        """Copy the ego's state into the arrays: CARLO code may have set it by hand."""
        state, ego = self._state, self.ego
        state.x[0], state.y[0], state.heading[0] = ego._x, ego._y, ego._heading
        state.vx[0], state.vy[0], state.t[0] = ego._vx, ego._vy, self.world.t

    def _current(self) -> dict:
        self._sync_from_ego()
        frame = CarFrame(self._state)
        collision = self.collides(self._state, frame)
        _, reached = self.goal_progress(self._state, self.goal, frame)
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

    @classmethod
    def goal_reached(cls, obs: np.ndarray, info: dict) -> int:
        """The goal a finished episode ended at (what a driver going anywhere chose): the
        index of the target reached, -1 for none or after a collision."""
        return -1 if info["collision"] else int(info["reached_goal"])

    @property
    def t(self) -> float:
        return self.world.t if self.world is not None else 0.0

    # ---- drawing ---------------------------------------------------------------------
    def write(self, text: str | None):
        """Show `text` at the top left of the scene (intent inference uses this); None
        removes it. A new episode starts without text."""
        self._text = text
        if self._renderer is not None:
            self._renderer.write(text)

    def render(self):
        """"rgb_array": the scene as an (H, W, 3) uint8 frame at 5 px per metre.
        "human": draw it in a window (paced to `metadata['render_fps']`, twice real time)
        and process the window's events; raises `carlo.rendering.NoDisplayError` where no
        window can be opened. The window's renderer is `self.world.visualizer`, as in
        CARLO; its `figure` is what keyboard controllers connect to."""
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
        self.world.visualizer = self._renderer
        self._renderer.write(self._text)
        if self.render_mode == "rgb_array":
            return self._renderer.frame()
        self._renderer.draw()
        return None

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
