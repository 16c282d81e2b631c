"""The lanechange scenario; its rules are LanechangeScenario's docstring."""
from __future__ import annotations

import numpy as np

from ..agents import Painting, RectangleBuilding
from ..geometry import Point
from ..world import World
from .base import (BUILDING_WIDTH, DT, LANE_MARKER_HEIGHT, LANE_MARKER_SPACING,
                   LANE_MARKER_WIDTH, MAP_HEIGHT, MAP_WIDTH, PPM, SIDEWALK_WIDTH,
                   SPEED_BOUND, TWO_PI, CarloScenario, EgoBatch, bounds_to_boxes,
                   position_reach)

LEFT_LANE_X, RIGHT_LANE_X = 37.55, 42.45
START_X_MIN, START_X_RANGE = 37.35, 5.3
START_Y_MAX = 12.0
START_HEADING_NOISE = 0.1
START_SPEED_MAX = 10.0
# The two buildings as [x_min, x_max, y_min, y_max].
BUILDING_BOUNDS = np.array([[MAP_WIDTH - BUILDING_WIDTH, MAP_WIDTH, 0.0, MAP_HEIGHT],
                           [0.0, BUILDING_WIDTH, 0.0, MAP_HEIGHT]])
TARGETS = np.array([[LEFT_LANE_X, MAP_HEIGHT], [RIGHT_LANE_X, MAP_HEIGHT]])


class LanechangeScenario(CarloScenario):
    """
    ## Description
    A straight two-lane road runs north between two buildings. The ego car must end in
    the left or the right lane at the top of the map without touching a building.

    ## Action Space
    `Box([-0.5, -2.0], [0.5, 1.5])`: `[steering, throttle]`, clipped; NaN, infinite or
    misshapen actions raise `ValueError`.

    ## Observation Space
    `Box((3,), float64)`: `[x, speed, heading]`. Speed lies in [0, 30], heading in
    [0, 2 pi]; past the buildings' ends nothing holds the car sideways, so x is bounded by
    how far it can drive from the start region at 30 m/s within `T`.

    ## Rewards
    -200 on collision, else -0.01 x the distance to the active target.

    ## Starting State
    Drawn in this order from `self.np_random`: `x = 37.35 + 5.3 U`, `y = 12 U`, heading
    `pi/2 + 0.1 N`, velocity `(0, 10 U)`. (The course drew x and the heading noise from
    numpy's global generator; here every draw is seeded.)

    ## Episode End
    Terminated on a collision or when the target, left `(37.55, 120)` or right
    `(42.45, 120)` (the nearest for goal "all"), is within 1 m of the car. Truncated when
    `t >= T` (default: after 200 steps).

    ## Arguments
    `goal`: 0/'left', 1/'right' or 2/'all'. `render_mode`: None, 'human' or 'rgb_array'.
    `T`: the time limit in seconds.

    ## Version History
    v0: the course's CS237B HW3 scenario, with seeded starts.
    """

    name = "lanechange"
    goals = ("left", "right")
    observation_names = ("x", "speed", "heading")
    angle_observations = ("heading",)
    keyboard_steering_limit = 0.15

    @staticmethod
    def draw_start(rng):
        x = START_X_MIN + START_X_RANGE * rng.random()
        y = START_Y_MAX * rng.random()
        # mod 2*pi keeps the heading in [0, 2*pi) (it changes nothing unless |N| > 15).
        heading = np.mod(np.pi / 2 + START_HEADING_NOISE * rng.standard_normal(), 2 * np.pi)
        vy = START_SPEED_MAX * rng.random()
        return x, y, heading, 0.0, vy, 0.0

    @classmethod
    def observation_bounds(cls, T: float):
        # Beyond the buildings' ends (y < 0 or y > 120) nothing holds the car sideways:
        # x is bounded by how far it can drive from its start within T.
        reach = position_reach(T)
        return ([START_X_MIN - reach, 0.0, 0.0],
                [START_X_MIN + START_X_RANGE + reach, SPEED_BOUND, TWO_PI])

    @classmethod
    def observe(cls, state: EgoBatch, frame=None) -> np.ndarray:
        return np.stack([state.x, state.speed, state.heading], axis=1)

    @classmethod
    def layout_geometry(cls, layout: np.ndarray) -> dict:
        n = layout.shape[0]
        return {"boxes": np.broadcast_to(bounds_to_boxes(BUILDING_BOUNDS), (n, 2, 4)).copy(),
                "targets": np.broadcast_to(TARGETS, (n, 2, 2)).copy()}

    def build_world(self, layout: float) -> World:
        world = World(DT, width=MAP_WIDTH, height=MAP_HEIGHT, ppm=PPM)
        for x0, x1, y0, y1 in BUILDING_BOUNDS:
            center = Point((x0 + x1) / 2, (y0 + y1) / 2)
            world.add(Painting(center, Point(x1 - x0 + 2 * SIDEWALK_WIDTH, y1 - y0), "gray64"))
            world.add(RectangleBuilding(center, Point(x1 - x0, y1 - y0)))
        marker = Point(LANE_MARKER_WIDTH, LANE_MARKER_HEIGHT)
        for y in np.arange(LANE_MARKER_HEIGHT / 2, MAP_HEIGHT, LANE_MARKER_SPACING):
            world.add(Painting(Point(MAP_WIDTH / 2, y), marker, "white"))
        for lane_x in (LEFT_LANE_X, RIGHT_LANE_X):  # a painted arrow pointing north
            world.add(Painting(Point(lane_x, MAP_HEIGHT / 2 - 1.0), Point(0.4, 3.0), "white"))
            for side in (-1, 1):
                world.add(Painting(Point(lane_x + side * 0.45, MAP_HEIGHT / 2 + 0.2),
                                   Point(0.4, 1.4), "white", heading=side * 0.7))
        return world
