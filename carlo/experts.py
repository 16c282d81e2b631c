"""Scripted expert drivers, batched over observations (no TensorFlow).

Every expert has the signature

    expert(obs, goal, rng=None, noise=True) -> actions

with `obs` an (N, obs_size) array (or one observation), `goal` a goal index or an (N,)
array of them, and `rng` the `np.random.Generator` that all the noise is drawn from.
The actions are an (N, 2) array of `[steering, throttle]`, positive steering to the left.
With `noise=False` an expert returns its noise-free action, which is also the mean of
its noisy actions (for the intersection expert, up to the clipping at the action
limits): the `m(g, o)` and `E[a | o, g]` that shared autonomy uses.

- `lanechange_expert`, `circularroad_expert`: the course's scripted drivers of
  those scenarios, bang-bang steering of +-0.15 towards an aim point.
- `intersection_expert`: one path tracker per goal (left, straight, right) on a
  lane-centre path of straight lines and circular arcs, with a speed profile.

`get_expert(scenario)` returns the expert of a scenario by name.
"""
from __future__ import annotations

import numpy as np

from .agents import CAR_FRICTION, CAR_SIZE
from .scenarios.base import DT, MAP_HEIGHT, MAP_WIDTH, STEERING_LIMIT, THROTTLE_MAX, THROTTLE_MIN
from .scenarios.circularroad import LANE_RADII, CircularroadScenario
from .scenarios.intersection import LANE_OFFSET, RIGHT_LANE_X, IntersectionScenario
from .scenarios.lanechange import LEFT_LANE_X as LANECHANGE_LEFT_X
from .scenarios.lanechange import RIGHT_LANE_X as LANECHANGE_RIGHT_X
from .scenarios.lanechange import LanechangeScenario

TWO_PI = 2.0 * np.pi
HALF_WHEELBASE = max(CAR_SIZE.x, CAR_SIZE.y) / 2.0  # lr = lf of the bicycle model

# ---- the course's drivers (lanechange, circularroad) -------------------------------------
BANG_STEERING = 0.15  # the course's steering magnitude
STEERING_NOISE = 0.05
CRUISE_SPEED = 10.0  # above it the course's drivers only hold the speed
HOLD_THROTTLE, HOLD_THROTTLE_NOISE = 0.06, 0.02  # 0.06 = the car's friction
LANECHANGE_THROTTLE = 0.8
CIRCULARROAD_THROTTLE = 0.6
THROTTLE_NOISE = 0.1
LANECHANGE_LANE_X = (LANECHANGE_LEFT_X, LANECHANGE_RIGHT_X)
AIM_AHEAD_PER_SPEED = 3.0  # lanechange: aim 3*speed metres up the road
# Circularroad. The lanes are where r = 32.2 (inner) and 37.1 (outer), r measured to the
# nearest point of the car: circles of the car's centre of radius 33.2 and 38.1. The outer
# one is not safe to aim at: there the car's outer front corner is 0.15 m from the ring
# building (radius 39.3) and its nose yaws outwards by the slip angle, so the driver aims
# at the car-centre circle of radius 37.1 (r = 36.1, 0.5 m inside the lane's outer half).
CIRCULARROAD_AIM_RADII = (LANE_RADII[0] + CAR_SIZE.y / 2, LANE_RADII[1])  # 33.2, 37.1
# 25 m ahead along the lane circle: the lane change from the other lane is then shallow
# enough that the car can straighten out with +-0.15 of steering before it reaches the
# outer wall (the car turns at most at curvature 0.0377, the outer lane needs 0.027).
CIRCULARROAD_LOOK_AHEAD = 25.0


def _as_batch(obs, size: int) -> np.ndarray:
    obs = np.asarray(obs, dtype=np.float64)
    if obs.ndim == 1:
        obs = obs[None, :]
    if obs.ndim != 2 or obs.shape[1] != size:
        raise ValueError(f"observations have shape {obs.shape}: expected (N, {size})")
    return obs


def _goal_array(goal, n: int, num_goals: int, scenario: str) -> np.ndarray:
    """The goal index of each of n rows, from one index or an (n,) array of them."""
    array = np.asarray(goal)
    if array.ndim == 0:
        array = np.full(n, array)
    if array.shape != (n,) or not np.issubdtype(array.dtype, np.integer) \
            or np.any((array < 0) | (array >= num_goals)):
        raise ValueError(f"goal {goal!r} for the {scenario} expert: give an index 0-{num_goals - 1} "
                         f"or an ({n},) array of them")
    return array


def _normal(rng, n: int, noise: bool) -> np.ndarray:
    """(n, 2) standard normals for [steering, throttle], or zeros without noise."""
    if not noise:
        return np.zeros((n, 2))
    if rng is None:
        raise ValueError("a noisy expert needs rng, an np.random.Generator (or pass noise=False)")
    return rng.standard_normal((n, 2))


def _bang_steering(heading_to_aim: np.ndarray, heading: np.ndarray, z: np.ndarray) -> np.ndarray:
    """The course's steering: +-0.15 (+ noise) towards the aim direction.

    `heading_to_aim` in [0, 2 pi); of h and h - 2 pi the one nearer to it is compared.
    """
    heading = np.mod(heading, TWO_PI)
    nearer = np.where(np.abs(heading_to_aim - heading) <= np.abs(heading_to_aim - (heading - TWO_PI)),
                      heading, heading - TWO_PI)
    sign = np.where(heading_to_aim >= nearer, 1.0, -1.0)
    return sign * BANG_STEERING + STEERING_NOISE * z


def _course_throttle(speed: np.ndarray, low_speed_throttle: float, z: np.ndarray) -> np.ndarray:
    return np.where(speed > CRUISE_SPEED, HOLD_THROTTLE + HOLD_THROTTLE_NOISE * z,
                    low_speed_throttle + THROTTLE_NOISE * z)


def lanechange_expert(obs, goal, rng=None, noise: bool = True) -> np.ndarray:
    """The course's lanechange driver. obs = [x, speed, heading].

    Aims at `(lane_x, y + 3 speed)`, lane_x 37.55 (left, goal 0) or 42.45 (right, goal 1);
    the observation has no y, and none is needed: the aim point lies 3*speed ahead.
    """
    obs = _as_batch(obs, 3)
    goal = _goal_array(goal, len(obs), 2, "lanechange")
    x, speed, heading = LanechangeScenario.entries(obs, "x", "speed", "heading")
    z = _normal(rng, len(obs), noise)
    lane_x = np.asarray(LANECHANGE_LANE_X)[goal]
    heading_to_aim = np.mod(np.arctan2(AIM_AHEAD_PER_SPEED * speed, lane_x - x), TWO_PI)
    return np.stack([_bang_steering(heading_to_aim, heading, z[:, 0]),
                     _course_throttle(speed, LANECHANGE_THROTTLE, z[:, 1])], axis=1)


def circularroad_expert(obs, goal, rng=None, noise: bool = True) -> np.ndarray:
    """The course's circularroad driver. obs = [r, angle, speed, heading].

    Throttle as in lanechange but 0.6 + 0.1 N below 10 m/s; steering +-0.15 + 0.05 N
    towards the point CIRCULARROAD_LOOK_AHEAD metres ahead (counter-clockwise) on the goal
    lane's circle of car centres (CIRCULARROAD_AIM_RADII, inner = goal 0, outer = goal 1).
    The car's centre is taken to lie 1 m (half its width) beyond r.

    The direction to that point is corrected by what a car driving exactly on the circle
    would see, so that the circle itself is where the driver settles:
    - the chord to a point an angle A ahead leans A/2 inwards of the tangent;
    - the car's heading trails its direction of travel by the slip angle asin(lr / R);
    - bang-bang steering leaves the heading behind its target by half of one step's
      turn, on average.
    Without these the driver settles up to 2 m inside the lane it aims at.
    """
    obs = _as_batch(obs, 4)
    goal = _goal_array(goal, len(obs), 2, "circularroad")
    r, angle, speed, heading = CircularroadScenario.entries(obs, "r", "angle", "speed", "heading")
    z = _normal(rng, len(obs), noise)
    centre_radius = r + CAR_SIZE.y / 2
    x, y = centre_radius * np.cos(angle), centre_radius * np.sin(angle)  # about the ring centre
    lane_radius = np.asarray(CIRCULARROAD_AIM_RADII)[goal]
    look_ahead_angle = CIRCULARROAD_LOOK_AHEAD / lane_radius
    aim_angle = angle + look_ahead_angle
    heading_to_aim = np.arctan2(lane_radius * np.sin(aim_angle) - y,
                                lane_radius * np.cos(aim_angle) - x)
    chord_lean = look_ahead_angle / 2
    slip = np.arcsin(HALF_WHEELBASE / lane_radius)
    bang_curvature = np.sin(np.arctan(0.5 * np.tan(BANG_STEERING))) / HALF_WHEELBASE
    # One step turns the car by speed*DT*curvature; a right step also loses the lane's turn.
    bang_lag = speed * DT * (bang_curvature + 1.0 / lane_radius) / 2
    heading_to_aim = np.mod(heading_to_aim - chord_lean - slip + bang_lag, TWO_PI)
    return np.stack([_bang_steering(heading_to_aim, heading, z[:, 0]),
                     _course_throttle(speed, CIRCULARROAD_THROTTLE, z[:, 1])], axis=1)


# ---- intersection: path tracking -----------------------------------------------------
# Each goal has a fixed path relative to the intersection (x, y - intersection_y): up the
# east lane, a circular arc, out along the exit lane. The car tracks it with a curvature
# feedforward, a heading term and Stanley's cross-track term, and holds a speed profile
# (slower on the arcs) with a P controller on the throttle. The tracker is stateless, a
# function of the observation alone, as the policies that imitate it are.
PATH_SPACING = 0.1  # metres between path samples
APPROACH_FROM = -100.0  # paths start this far below the intersection (y - iy)
TURN_RADIUS = {"left": 9.9, "right": 8.3}  # of the car's centre
# The right turn is tight (the corner pedestrian stands 3.2 m right of the lane centre):
# it enters the crossing near the left edge of its lane and leaves it near the top of the
# exit lane, then eases into the exit lane's centre.
RIGHT_TURN_ENTRY_X = RIGHT_LANE_X - 1.0
RIGHT_TURN_EXIT_OFFSET = 0.8  # above the exit lane's centre
EASE_RADIUS = 30.0  # of the two arcs that move the car back to the lane centre
TURN_SPEED = {"left": 6.5, "right": 5.5}  # m/s on the arcs
STRAIGHT_SPEED = 9.0  # m/s on the lines
BRAKING = 1.5  # m/s^2 the speed profile plans to slow down at
SPEED_GAIN = 1.0  # throttle per m/s of speed error
HEADING_GAIN = 1.0  # steering per rad of heading error
LATERAL_GAIN = 3.0  # Stanley's gain on the cross-track error
SOFT_SPEED = 1.0  # m/s, keeps the Stanley term finite at standstill
CURVATURE_PREVIEW = 0.1  # seconds: the curvature this far ahead sets the feedforward
SPEED_PREVIEW = 0.5  # seconds
# Noise, as the course's drivers had: 0.04 of steering (8% of the +-0.5 range; the course's
# drivers used 0.05 on +-0.15) and 0.1 of throttle (the course's). The Gaussian policy then
# has a real spread to learn and the demonstrations show small recoveries, while the
# tightest case (a right turn from the nearest start) keeps 0.4 m from the pedestrian.
INTERSECTION_STEERING_NOISE = 0.04
INTERSECTION_THROTTLE_NOISE = 0.1


class LanePath:
    """A path in intersection-relative coordinates (x, y - intersection_y), sampled every
    PATH_SPACING metres, with its heading, curvature and planned speed at each sample.

    Built like turtle graphics: from a start pose, a sequence of ("line", length) and
    ("arc", signed radius, angle) pieces (positive radius turns left).
    """

    def __init__(self, start, heading: float, pieces, cruise_speed: float, turn_speed: float):
        xs, ys, hs, ks = [], [], [], []
        x, y, h = float(start[0]), float(start[1]), float(heading)
        for piece in pieces:
            if piece[0] == "line":
                s = np.arange(0.0, piece[1], PATH_SPACING)
                xs.append(x + s * np.cos(h)), ys.append(y + s * np.sin(h))
                hs.append(np.full_like(s, h)), ks.append(np.zeros_like(s))
                x, y = x + piece[1] * np.cos(h), y + piece[1] * np.sin(h)
            else:
                _, radius, angle = piece
                turn = np.sign(radius)
                cx, cy = x - radius * np.sin(h), y + radius * np.cos(h)
                s = np.arange(0.0, abs(radius) * angle, PATH_SPACING)
                phi = h + turn * s / abs(radius)
                xs.append(cx + radius * np.sin(phi)), ys.append(cy - radius * np.cos(phi))
                hs.append(phi), ks.append(np.full_like(s, 1.0 / radius))
                h = h + turn * angle
                x, y = cx + radius * np.sin(h), cy - radius * np.cos(h)
        self.points = np.stack([np.concatenate(xs), np.concatenate(ys)], axis=1)
        self.heading = np.concatenate(hs)
        self.curvature = np.concatenate(ks)
        self.speed = self._speed_profile(cruise_speed, turn_speed)

    def _speed_profile(self, cruise_speed: float, turn_speed: float) -> np.ndarray:
        """Cruise on lines, turn speed on arcs, braking at BRAKING before each arc."""
        speed = np.where(np.abs(self.curvature) > 1.0 / 100.0, turn_speed, cruise_speed)
        for i in range(len(speed) - 2, -1, -1):  # backward pass: brake in time
            speed[i] = min(speed[i], np.sqrt(speed[i + 1] ** 2 + 2 * BRAKING * PATH_SPACING))
        return speed


def _turn_pieces(goal: str):
    if goal == "straight":
        return (RIGHT_LANE_X, APPROACH_FROM), [("line", MAP_HEIGHT - APPROACH_FROM + 40.0)]
    if goal == "left":
        radius = TURN_RADIUS["left"]
        approach = LANE_OFFSET - radius - APPROACH_FROM
        return (RIGHT_LANE_X, APPROACH_FROM), [("line", approach), ("arc", radius, np.pi / 2),
                                              ("line", RIGHT_LANE_X - radius + 20.0)]
    radius = TURN_RADIUS["right"]
    exit_y = -LANE_OFFSET + RIGHT_TURN_EXIT_OFFSET
    approach = exit_y - radius - APPROACH_FROM
    # Two opposite arcs of EASE_RADIUS shift the car down by RIGHT_TURN_EXIT_OFFSET.
    ease = np.arccos(1.0 - RIGHT_TURN_EXIT_OFFSET / (2 * EASE_RADIUS))
    exit_length = MAP_WIDTH - RIGHT_TURN_ENTRY_X - radius + 20.0
    return (RIGHT_TURN_ENTRY_X, APPROACH_FROM), [
        ("line", approach), ("arc", -radius, np.pi / 2), ("line", 2.0),
        ("arc", -EASE_RADIUS, ease), ("arc", EASE_RADIUS, ease), ("line", exit_length)]


def _build_paths() -> list[LanePath]:
    paths = []
    for goal in ("left", "straight", "right"):
        start, pieces = _turn_pieces(goal)
        paths.append(LanePath(start, np.pi / 2, pieces, STRAIGHT_SPEED,
                              TURN_SPEED.get(goal, STRAIGHT_SPEED)))
    return paths


INTERSECTION_PATHS = _build_paths()


def _steering_for_curvature(curvature: np.ndarray) -> np.ndarray:
    """The steering at which the car's centre follows a circle of this curvature."""
    beta = np.arcsin(np.clip(curvature * HALF_WHEELBASE, -0.99, 0.99))
    return np.arctan(2.0 * np.tan(beta))  # tan(beta) = lr / (lf + lr) tan(delta)


def wrap_angle(angle):
    """The angle wrapped into [-pi, pi)."""
    return np.mod(angle + np.pi, TWO_PI) - np.pi


def track_path(path: LanePath, x, y_rel, speed, heading):
    """Noise-free [steering, throttle] that follow `path` (arrays over cars).

    Steering = curvature feedforward + heading error + Stanley's cross-track term;
    throttle = friction + a P controller towards the planned speed a little ahead.
    """
    d2 = (x[:, None] - path.points[None, :, 0]) ** 2 + (y_rel[:, None] - path.points[None, :, 1]) ** 2
    i = np.argmin(d2, axis=1)
    path_heading = path.heading[i]
    tx, ty = np.cos(path_heading), np.sin(path_heading)
    cross_track = tx * (y_rel - path.points[i, 1]) - ty * (x - path.points[i, 0])  # > 0: left of path
    last = len(path.heading) - 1
    preview = np.minimum(i + np.round(speed * CURVATURE_PREVIEW / PATH_SPACING).astype(int), last)
    curvature = path.curvature[preview]
    # On an arc the car's heading trails its direction of travel by the slip angle beta.
    beta = np.arcsin(np.clip(path.curvature[i] * HALF_WHEELBASE, -0.99, 0.99))
    heading_error = wrap_angle(path_heading - beta - heading)
    steering = (_steering_for_curvature(curvature) + HEADING_GAIN * heading_error
                - np.arctan(LATERAL_GAIN * cross_track / (speed + SOFT_SPEED)))
    ahead = np.minimum(i + np.round(speed * SPEED_PREVIEW / PATH_SPACING).astype(int), last)
    throttle = CAR_FRICTION + SPEED_GAIN * (path.speed[ahead] - speed)
    return np.stack([np.clip(steering, -STEERING_LIMIT, STEERING_LIMIT),
                     np.clip(throttle, THROTTLE_MIN, THROTTLE_MAX)], axis=1)


def intersection_expert(obs, goal, rng=None, noise: bool = True) -> np.ndarray:
    """Left (0), straight (1) or right (2) through the intersection, keeping right.

    obs = [x, y, speed, heading, intersection_y]. Tracks the goal's lane-centre path
    (INTERSECTION_PATHS) and adds Gaussian noise of std INTERSECTION_STEERING_NOISE and
    INTERSECTION_THROTTLE_NOISE; the result is clipped to the action limits.
    """
    obs = _as_batch(obs, 5)
    goal = _goal_array(goal, len(obs), 3, "intersection")
    z = _normal(rng, len(obs), noise)
    actions = np.empty((len(obs), 2))
    for g, path in enumerate(INTERSECTION_PATHS):
        rows = np.flatnonzero(goal == g)
        if len(rows):
            x, y, speed, heading, intersection_y = IntersectionScenario.entries(
                obs[rows], "x", "y", "speed", "heading", "intersection_y")
            actions[rows] = track_path(path, x, y - intersection_y, speed, heading)
    actions[:, 0] += INTERSECTION_STEERING_NOISE * z[:, 0]
    actions[:, 1] += INTERSECTION_THROTTLE_NOISE * z[:, 1]
    return np.stack([np.clip(actions[:, 0], -STEERING_LIMIT, STEERING_LIMIT),
                     np.clip(actions[:, 1], THROTTLE_MIN, THROTTLE_MAX)], axis=1)


EXPERTS = {"intersection": intersection_expert, "lanechange": lanechange_expert,
           "circularroad": circularroad_expert}


def get_expert(scenario: str):
    """The expert of a scenario: 'intersection', 'lanechange' or 'circularroad'."""
    if scenario not in EXPERTS:
        raise ValueError(f"unknown scenario {scenario!r}: choose one of {', '.join(EXPERTS)}")
    return EXPERTS[scenario]
