"""The circularroad scenario; its rules are CircularroadScenario's docstring."""
from __future__ import annotations

import numpy as np

from ..agents import CircleBuilding, Painting, RingBuilding
from ..geometry import Point
from ..world import World
from .base import (DT, LANE_MARKER_HEIGHT, LANE_MARKER_WIDTH, LANE_WIDTH, PPM, SPEED_BOUND,
                   TWO_PI, CarFrame, CarloScenario, EgoBatch)

MAP_SIZE = 120.0
RING_CENTER = np.array([60.0, 60.0])
INNER_RADIUS = 30.0  # the central CircleBuilding
OUTER_RADIUS = INNER_RADIUS + 2 * LANE_WIDTH + LANE_MARKER_WIDTH  # 39.3, where the RingBuilding starts
RING_OUTER_EDGE = 1 + np.sqrt(60.0 ** 2 + 60.0 ** 2)  # past the map corners
MARKER_RADIUS = 34.65
NUM_LANE_MARKERS = 50
LANE_RADII = (32.2, 37.1)  # inner, outer, as r (centre to the nearest point of the car)
IN_LANE_TOLERANCE = 1.5
START_RADIUS_MIN = INNER_RADIUS + 2
START_RADIUS_RANGE = 2 * LANE_WIDTH + LANE_MARKER_WIDTH - 4
START_SPEED_MIN, START_SPEED_RANGE = 2.5, 5.0


def ring_distance(state: EgoBatch, frame: CarFrame | None = None) -> np.ndarray:
    """r: from the ring centre to the nearest point of each car's rectangle."""
    frame = CarFrame(state) if frame is None else frame
    return frame.distance("rings")[0]


def lane_distance(r: np.ndarray, goal) -> np.ndarray:
    """|r - lane radius| to the goal's lane (the nearer lane for goal 'all'); `goal` one
    index, or an (N,) array of them."""
    to_lanes = np.abs(np.asarray(r)[..., None] - np.array(LANE_RADII))  # (N, lanes)
    nearer = to_lanes.min(axis=-1)
    if np.ndim(goal) == 0:
        return nearer if goal == len(LANE_RADII) else to_lanes[..., goal]
    goal = np.asarray(goal)
    own = np.take_along_axis(to_lanes, np.minimum(goal, len(LANE_RADII) - 1)[:, None], axis=1)[:, 0]
    return np.where(goal == len(LANE_RADII), nearer, own)


def in_lane(r: np.ndarray, goal) -> np.ndarray:
    """Whether r lies in the goal's lane (either lane for goal 'all')."""
    return lane_distance(r, goal) < IN_LANE_TOLERANCE


class CircularroadScenario(CarloScenario):
    """
    ## Description
    A two-lane ring road around (60, 60): a round building inside (radius 30), a ring
    building outside (from radius 39.3). The ego car circles counter-clockwise and must
    keep to the inner or the outer lane.

    ## Action Space
    `Box([-0.5, -2.0], [0.5, 1.5])`: `[steering, throttle]`, clipped; NaN, infinite or
    misshapen actions raise `ValueError`.

    ## Observation Space
    `Box((4,), float64)`: `[r, angle, speed, heading]`, where r is the distance
    from the ring centre to the nearest point of the car and angle is
    `atan2(y - 60, x - 60)`. (The course measured the angle about the map corner,
    `atan2(y, x)`; ours measures it about the ring centre.) Bounds: r in [0, 85.85] (the
    ring building's outer edge: a collision ends the episode before r can pass it), angle
    in [-pi, pi], speed in [0, 30], heading in [0, 2 pi].

    ## Rewards
    -200 on collision, else -0.01 x the distance |r - lane radius| to the goal lane.

    ## Starting State
    Drawn in this order from `self.np_random`: `theta = 2 pi U`, radius
    `32 + 5.3 U`, speed `2.5 + 5 U`; the car at `(60, 60) + radius (cos theta, sin theta)`
    with heading `theta + pi/2`.

    ## Episode End
    Terminated on a collision. Truncated when `t >= T` (default: after 200 steps). There
    is no target point: an episode succeeds (`info["is_success"]`) when it reaches the time
    limit without a collision with the car in the goal lane, inner `|r - 32.2| < 1.5`,
    outer `|r - 37.1| < 1.5`. (The course set T = inf and had no success test.)

    ## Arguments
    `goal`: 0/'inner', 1/'outer' or 2/'all'. `render_mode`: None, 'human' or 'rgb_array'.
    `T`: the time limit in seconds.

    ## Version History
    v0: the course's CS237B HW3 scenario, with the angle about the ring centre, a
    default time limit, and a success test.
    """

    name = "circularroad"
    goals = ("inner", "outer")
    observation_names = ("r", "angle", "speed", "heading")
    angle_observations = ("angle", "heading")
    keyboard_steering_limit = 0.15

    @staticmethod
    def draw_start(rng):
        theta = 2 * np.pi * rng.random()
        radius = START_RADIUS_MIN + rng.random() * START_RADIUS_RANGE
        speed = START_SPEED_MIN + START_SPEED_RANGE * rng.random()
        heading = np.mod(theta + np.pi / 2, 2 * np.pi)  # headings live in [0, 2 pi)
        x, y = RING_CENTER + radius * np.array([np.cos(theta), np.sin(theta)])
        return x, y, heading, speed * np.cos(heading), speed * np.sin(heading), 0.0

    @classmethod
    def observation_bounds(cls, T: float):
        # The buildings hold the car for any T: r cannot pass the ring's outer edge without
        # a collision ending the episode first.
        return [0.0, -np.pi, 0.0, 0.0], [RING_OUTER_EDGE, np.pi, SPEED_BOUND, TWO_PI]

    @classmethod
    def observe(cls, state: EgoBatch, frame: CarFrame | None = None) -> np.ndarray:
        angle = np.arctan2(state.y - RING_CENTER[1], state.x - RING_CENTER[0])
        return np.stack([ring_distance(state, frame), angle, state.speed, state.heading], axis=1)

    @classmethod
    def layout_geometry(cls, layout: np.ndarray) -> dict:
        n = layout.shape[0]
        return {"circles": np.broadcast_to([*RING_CENTER, INNER_RADIUS], (n, 1, 3)).copy(),
                "rings": np.broadcast_to([*RING_CENTER, OUTER_RADIUS, RING_OUTER_EDGE],
                                         (n, 1, 4)).copy()}

    @classmethod
    def goal_progress(cls, state: EgoBatch, goal: int, frame: CarFrame | None = None):
        r = ring_distance(state, frame)
        return lane_distance(r, goal), np.full(r.shape, -1)

    @classmethod
    def goal_reached(cls, obs: np.ndarray, info: dict) -> int:
        """The ring has no targets: the lane the car ended in (-1: none, or a collision)."""
        if info["collision"]:
            return -1
        r = np.asarray(obs)[..., cls.column("r")]
        lanes = [g for g in range(len(cls.goals)) if in_lane(r, g)]
        return lanes[0] if lanes else -1

    @classmethod
    def success(cls, state, goal, collision, target_reached, truncated, reached, frame=None):
        return truncated & ~collision & in_lane(ring_distance(state, frame), goal)

    def build_world(self, layout: float) -> World:
        world = World(DT, width=MAP_SIZE, height=MAP_SIZE, ppm=PPM)
        center = Point(*RING_CENTER)
        world.add(RingBuilding(center, OUTER_RADIUS, RING_OUTER_EDGE))
        world.add(CircleBuilding(center, INNER_RADIUS))
        for angle in np.linspace(0, 2 * np.pi, NUM_LANE_MARKERS, endpoint=False):
            position = RING_CENTER + MARKER_RADIUS * np.array([np.cos(angle), np.sin(angle)])
            world.add(Painting(Point(*position), Point(LANE_MARKER_WIDTH, LANE_MARKER_HEIGHT),
                               "white", heading=angle))
        return world
