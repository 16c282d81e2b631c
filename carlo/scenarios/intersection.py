"""The intersection scenario; its rules are IntersectionScenario's docstring."""
from __future__ import annotations

import numpy as np

from ..agents import PEDESTRIAN_RADIUS, Painting, Pedestrian, RectangleBuilding
from ..geometry import Point
from ..world import World
from .base import (BUILDING_WIDTH, DT, LANE_MARKER_HEIGHT, LANE_MARKER_SPACING,
                   LANE_MARKER_WIDTH, LANE_WIDTH, MAP_HEIGHT, MAP_WIDTH, PPM,
                   SIDEWALK_WIDTH, SPEED_BOUND, TWO_PI, CarloScenario, EgoBatch,
                   bounds_to_boxes, position_reach)

# Building edges: the top buildings start at y = iy + (MAP_HEIGHT - TOP_BUILDING_HEIGHT),
# the bottom ones end at y = iy + BOTTOM_BUILDING_HEIGHT.
TOP_BUILDING_HEIGHT = MAP_HEIGHT - (LANE_MARKER_WIDTH / 2 + LANE_WIDTH + SIDEWALK_WIDTH)  # 113.35
BOTTOM_BUILDING_HEIGHT = -LANE_MARKER_WIDTH / 2 - LANE_WIDTH - SIDEWALK_WIDTH  # -6.65
RIGHT_LANE_X = MAP_WIDTH / 2 + LANE_MARKER_WIDTH / 2 + LANE_WIDTH / 2  # 42.45
LANE_OFFSET = LANE_MARKER_WIDTH / 2 + LANE_WIDTH / 2  # 2.45, lane centre from the road centre
INTERSECTION_Y_MIN, INTERSECTION_Y_RANGE = 30.0, 60.0
START_Y_MARGIN = 12.0  # the ego starts at most this far below the intersection
START_SPEED_MAX = 5.0
PEDESTRIAN_OFFSET = 1.0


def building_bounds(intersection_y: np.ndarray) -> np.ndarray:
    """The four buildings as [x_min, x_max, y_min, y_max]: (N, 4, 4), in the course's order
    top-right, top-left, bottom-left, bottom-right."""
    iy = np.asarray(intersection_y, dtype=float)
    top_from = MAP_HEIGHT - (TOP_BUILDING_HEIGHT - iy)  # lower edge of the top buildings
    bottom_to = BOTTOM_BUILDING_HEIGHT + iy  # upper edge of the bottom buildings
    bounds = np.empty((iy.shape[0], 4, 4))
    bounds[:, [0, 3], 0], bounds[:, [0, 3], 1] = MAP_WIDTH - BUILDING_WIDTH, MAP_WIDTH
    bounds[:, [1, 2], 0], bounds[:, [1, 2], 1] = 0.0, BUILDING_WIDTH
    bounds[:, [0, 1], 2], bounds[:, [0, 1], 3] = top_from[:, None], MAP_HEIGHT
    bounds[:, [2, 3], 2], bounds[:, [2, 3], 3] = 0.0, bottom_to[:, None]
    return bounds


def pedestrian_centers(intersection_y: np.ndarray) -> np.ndarray:
    """The two corner pedestrians: (N, 2, 2)."""
    iy = np.asarray(intersection_y, dtype=float)
    centers = np.empty((iy.shape[0], 2, 2))
    centers[:, 0, 0] = BUILDING_WIDTH + PEDESTRIAN_OFFSET
    centers[:, 1, 0] = MAP_WIDTH - BUILDING_WIDTH - PEDESTRIAN_OFFSET
    centers[:, :, 1] = (BOTTOM_BUILDING_HEIGHT + iy + PEDESTRIAN_OFFSET)[:, None]
    return centers


class IntersectionScenario(CarloScenario):
    """
    ## Description
    A two-lane north-south road crosses a two-lane east-west road at a random height
    `intersection_y`. The ego car drives north in the right-hand (east) lane and must turn
    left, go straight or turn right into the right-hand lane of the exit road, missing the
    two pedestrians standing on the near corners and the four buildings.

    ## Action Space
    `Box([-0.5, -2.0], [0.5, 1.5])`: `[steering, throttle]`. Out-of-range actions are
    clipped; NaN, infinite or misshapen ones raise `ValueError`.

    ## Observation Space
    `Box((5,), float64)`: `[x, y, speed, heading, intersection_y]`. Speed lies in
    [0, 30], heading in [0, 2 pi], intersection_y in [30, 90]. No wall holds the car at the
    map's edge, so x and y are bounded by how far it can drive from the start region at
    30 m/s within `T` (about 600 m for the default; infinite bounds for `T = inf`).

    ## Rewards
    -200 on collision, else -0.01 x the distance to the active target (unused by the
    assignment).

    ## Starting State
    Drawn in this order from `self.np_random`: `intersection_y = 30 + 60 U`; the ego at
    `(42.45 + (U - 0.5), U (intersection_y - 12))`, heading pi/2; velocity `(0, 5 U)`.

    ## Episode End
    Terminated on a collision or when the active target is within 1 m of the car (left
    `(0, iy + 2.45)`, straight `(42.45, 120)`, right `(80, iy - 2.45)`; the nearest one for
    goal "all"). Truncated when `t >= T` (default: after 200 steps).

    ## Arguments
    `goal`: 0/'left', 1/'straight', 2/'right' or 3/'all'. `render_mode`: None, 'human' or
    'rgb_array'. `T`: the time limit in seconds.

    ## Version History
    v0: the course's CS237B HW3 scenario; containment now counts as collision.
    """

    name = "intersection"
    goals = ("left", "straight", "right")
    observation_names = ("x", "y", "speed", "heading", "intersection_y")
    angle_observations = ("heading",)
    keyboard_steering_limit = 0.5

    @property
    def intersection_y(self) -> float:
        return float(self._state.layout[0])

    @property
    def ego_approaching_intersection(self) -> bool:
        """Whether the ego is in the stretch where intent inference keeps score."""
        self._sync_from_ego()
        return bool(approaching_intersection(self._state.x, self._state.y, self._state.layout)[0])

    @staticmethod
    def draw_start(rng):
        intersection_y = INTERSECTION_Y_MIN + INTERSECTION_Y_RANGE * rng.random()
        x = RIGHT_LANE_X + (rng.random() - 0.5)
        y = 0.0 + rng.random() * (intersection_y - START_Y_MARGIN)
        vy = START_SPEED_MAX * rng.random()
        return x, y, np.pi / 2, 0.0, vy, intersection_y

    @classmethod
    def observation_bounds(cls, T: float):
        # No wall holds the car at the map's edge: positions are bounded by how far it can
        # drive from its start within T.
        reach = position_reach(T)
        x_min, x_max = RIGHT_LANE_X - 0.5, RIGHT_LANE_X + 0.5
        y_max = INTERSECTION_Y_MIN + INTERSECTION_Y_RANGE - START_Y_MARGIN
        return ([x_min - reach, -reach, 0.0, 0.0, INTERSECTION_Y_MIN],
                [x_max + reach, y_max + reach, SPEED_BOUND, TWO_PI,
                 INTERSECTION_Y_MIN + INTERSECTION_Y_RANGE])

    @classmethod
    def observe(cls, state: EgoBatch, frame=None) -> np.ndarray:
        return np.stack([state.x, state.y, state.speed, state.heading, state.layout], axis=1)

    @classmethod
    def layout_geometry(cls, layout: np.ndarray) -> dict:
        bounds = building_bounds(layout)
        pedestrians = pedestrian_centers(layout)
        targets = np.empty((layout.shape[0], 3, 2))
        targets[:, 0, 0], targets[:, 0, 1] = 0.0, layout + LANE_OFFSET
        targets[:, 1] = [RIGHT_LANE_X, MAP_HEIGHT]
        targets[:, 2, 0], targets[:, 2, 1] = MAP_WIDTH, layout - LANE_OFFSET
        return {"boxes": bounds_to_boxes(bounds),
                "circles": np.concatenate([pedestrians, np.full((layout.shape[0], 2, 1),
                                                                 PEDESTRIAN_RADIUS)], axis=2),
                "targets": targets}

    def build_world(self, intersection_y: float) -> World:
        world = World(DT, width=MAP_WIDTH, height=MAP_HEIGHT, ppm=PPM)
        for x0, x1, y0, y1 in building_bounds(np.array([intersection_y]))[0]:
            center = Point((x0 + x1) / 2, (y0 + y1) / 2)
            world.add(Painting(center, Point(x1 - x0 + 2 * SIDEWALK_WIDTH,
                                             y1 - y0 + 2 * SIDEWALK_WIDTH), "gray64"))
            world.add(RectangleBuilding(center, Point(x1 - x0, y1 - y0)))
        south_end = BOTTOM_BUILDING_HEIGHT + intersection_y
        north_start = MAP_HEIGHT - (TOP_BUILDING_HEIGHT - intersection_y)
        marker = Point(LANE_MARKER_WIDTH, LANE_MARKER_HEIGHT)
        for y in _marker_positions(0.0, south_end) + _marker_positions(north_start, MAP_HEIGHT):
            world.add(Painting(Point(MAP_WIDTH / 2, y), marker, "white"))
        marker = Point(LANE_MARKER_HEIGHT, LANE_MARKER_WIDTH)
        for x in (_marker_positions(0.0, BUILDING_WIDTH)
                  + _marker_positions(MAP_WIDTH - BUILDING_WIDTH, MAP_WIDTH)):
            world.add(Painting(Point(x, intersection_y), marker, "white"))
        for center in pedestrian_centers(np.array([intersection_y]))[0]:
            world.add(Pedestrian(Point(*center), np.pi))
        return world


def approaching_intersection(x, y, intersection_y) -> np.ndarray:
    """The course's "approaching the intersection": the stretch below and inside the
    crossing, between the buildings."""
    y_min = BOTTOM_BUILDING_HEIGHT + intersection_y - 5
    y_max = MAP_HEIGHT - (TOP_BUILDING_HEIGHT - intersection_y) - SIDEWALK_WIDTH - LANE_WIDTH
    return (y_min < y) & (y < y_max) & (BUILDING_WIDTH < x) & (x < MAP_WIDTH - BUILDING_WIDTH)


def _marker_positions(start: float, end: float) -> list[float]:
    """Centres of dashes, one every LANE_MARKER_SPACING, that fit between start and end."""
    first = start + LANE_MARKER_HEIGHT / 2
    return [float(c) for c in np.arange(first, end - LANE_MARKER_HEIGHT / 2, LANE_MARKER_SPACING)]
