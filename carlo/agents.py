"""The things a CARLO world is made of, with the course simulator's sizes and frictions."""
from __future__ import annotations

from .entities import CircleEntity, RectangleEntity, RingEntity
from .geometry import Point

CAR_SIZE = Point(4.0, 2.0)  # length along the heading, width across
CAR_FRICTION = 0.06
PEDESTRIAN_RADIUS = 0.5
PEDESTRIAN_FRICTION = 0.2


class Car(RectangleEntity):
    def __init__(self, center: Point, heading: float, color: str = "red"):
        super().__init__(center, heading, Point(CAR_SIZE.x, CAR_SIZE.y), movable=True,
                         friction=CAR_FRICTION)
        self.color = color
        self.collidable = True


class Pedestrian(CircleEntity):
    def __init__(self, center: Point, heading: float, color: str = "LightSalmon3"):
        super().__init__(center, heading, PEDESTRIAN_RADIUS, movable=True,
                         friction=PEDESTRIAN_FRICTION)
        self.color = color
        self.collidable = True


class RectangleBuilding(RectangleEntity):
    def __init__(self, center: Point, size: Point, color: str = "gray26"):
        super().__init__(center, 0.0, size, movable=False, friction=0.0)
        self.color = color
        self.collidable = True


class CircleBuilding(CircleEntity):
    def __init__(self, center: Point, radius: float, color: str = "gray26"):
        super().__init__(center, 0.0, radius, movable=False, friction=0.0)
        self.color = color
        self.collidable = True


class RingBuilding(RingEntity):
    def __init__(self, center: Point, inner_radius: float, outer_radius: float,
                 color: str = "gray26"):
        super().__init__(center, 0.0, inner_radius, outer_radius, movable=False, friction=0.0)
        self.color = color
        self.collidable = True


class Painting(RectangleEntity):
    """Decoration (sidewalks, lane markers): drawn, never collides."""

    def __init__(self, center: Point, size: Point, color: str = "gray26", heading: float = 0.0):
        super().__init__(center, heading, size, movable=False, friction=0.0)
        self.color = color
        self.collidable = False
