"""Entities and the kinematic bicycle model, as the course's simulator has them.

`bicycle_step` is the one implementation of the dynamics: `Entity.tick` calls it on
floats, the scenario environments call it on arrays of a thousand cars.
"""
from __future__ import annotations

import copy

import numpy as np

from .geometry import Circle, Point, Rectangle, Ring, rectangle_corners

TWO_PI = 2.0 * np.pi


def bicycle_step(x, y, heading, speed, steering, acceleration, *, lr, friction, min_speed,
                 max_speed, dt):
    """One tick of the kinematic bicycle model, in the course's order of operations.

    Works on floats or on arrays of any shape. Returns (x, y, heading, vx, vy) with the
    heading wrapped into [0, 2*pi).
    """
    lf = lr  # the centre of mass is the geometric centre
    half_dt = dt / 2.0  # x * dt / 2 == x * (dt / 2) exactly: halving is exact in floats
    beta = np.arctan(lr / (lf + lr) * np.tan(steering))
    # np.minimum/np.maximum rather than np.clip: the same numbers, a third of the overhead.
    new_speed = np.minimum(np.maximum(speed + (acceleration - friction) * dt, min_speed), max_speed)
    travelled = speed + new_speed
    new_heading = heading + (travelled / lr) * np.sin(beta) * half_dt
    angle = (heading + new_heading) / 2.0 + beta
    new_x = x + travelled * np.cos(angle) * half_dt
    new_y = y + travelled * np.sin(angle) * half_dt
    new_vx = new_speed * np.cos(new_heading)
    new_vy = new_speed * np.sin(new_heading)
    # A tiny negative angle mod 2*pi rounds to 2*pi itself; the second mod maps it to 0,
    # so that headings stay in [0, 2*pi) (the course's copy could return 2*pi there).
    return new_x, new_y, np.mod(np.mod(new_heading, TWO_PI), TWO_PI), new_vx, new_vy


def speed_of(vx, vy):
    """The speed, as the course computed it (the 2-norm of the velocity)."""
    return (vx ** 2 + vy ** 2) ** 0.5


class Entity:
    """Something in the world. Movable ones follow the bicycle model.

    `center`, `heading` and `velocity` can be assigned at any time and take effect at
    once: the shape is derived from them when asked for.
    """

    def __init__(self, center: Point, heading: float, movable: bool = True, friction: float = 0.0):
        self.center = center
        self.heading = heading
        self.movable = movable
        self.color = "ghost white"
        self.collidable = True
        self.friction = friction
        self.velocity = Point(0, 0)
        self.acceleration = 0.0
        self.angular_velocity = 0.0
        self.inputSteering = 0.0
        self.inputAcceleration = 0.0
        self.max_speed = np.inf
        self.min_speed = 0.0

    # State is kept as floats so that assignments of Points cannot alias.
    @property
    def center(self) -> Point:
        return Point(self._x, self._y)

    @center.setter
    def center(self, value: Point):
        self._x, self._y = float(value.x), float(value.y)

    @property
    def velocity(self) -> Point:
        return Point(self._vx, self._vy)

    @velocity.setter
    def velocity(self, value: Point):
        self._vx, self._vy = float(value.x), float(value.y)

    @property
    def heading(self) -> float:
        return self._heading

    @heading.setter
    def heading(self, value: float):
        self._heading = float(value)

    @property
    def speed(self) -> float:
        return speed_of(self._vx, self._vy) if self.movable else 0.0

    @property
    def rear_dist(self) -> float:
        """Distance from the rear axle to the centre of mass (lr = lf)."""
        raise NotImplementedError

    def set_control(self, inputSteering: float, inputAcceleration: float):
        self.inputSteering = float(inputSteering)
        self.inputAcceleration = float(inputAcceleration)

    def tick(self, dt: float):
        if not self.movable:
            return
        speed = self.speed
        x, y, heading, vx, vy = bicycle_step(
            self._x, self._y, self._heading, speed, self.inputSteering, self.inputAcceleration,
            lr=self.rear_dist, friction=self.friction, min_speed=self.min_speed,
            max_speed=self.max_speed, dt=dt)
        self.acceleration = self.inputAcceleration - self.friction
        self.angular_velocity = speed * self.inputSteering
        self._x, self._y, self._heading = float(x), float(y), float(heading)
        self._vx, self._vy = float(vx), float(vy)

    @property
    def obj(self):
        """The entity's shape, built from its current state."""
        raise NotImplementedError

    def collidesWith(self, other) -> bool:
        if isinstance(other, Point):
            return self.obj.intersectsWith(other)
        return self.obj.intersectsWith(other.obj)

    def distanceTo(self, other) -> float:
        """Distance to a Point, or to a circular entity (0 when they overlap)."""
        if isinstance(other, Point):
            return self.obj.distanceTo(other)
        if isinstance(other, CircleEntity):
            return max(0.0, self.obj.distanceTo(other.center) - other.radius)
        if isinstance(self, CircleEntity):
            return other.distanceTo(self)
        raise NotImplementedError(
            f"distance from a {type(self).__name__} to a {type(other).__name__}; "
            "measure to a Point instead")

    def copy(self):
        return copy.deepcopy(self)


class RectangleEntity(Entity):
    def __init__(self, center: Point, heading: float, size: Point, movable: bool = True,
                 friction: float = 0.0):
        super().__init__(center, heading, movable, friction)
        self.size = size

    @property
    def rear_dist(self) -> float:
        return max(self.size.x, self.size.y) / 2.0

    @property
    def corners(self) -> list[Point]:
        c = rectangle_corners(self._x, self._y, self._heading, self.size.x, self.size.y)
        return [Point(px, py) for px, py in c]

    @property
    def obj(self) -> Rectangle:
        return Rectangle(*self.corners)


class CircleEntity(Entity):
    def __init__(self, center: Point, heading: float, radius: float, movable: bool = True,
                 friction: float = 0.0):
        super().__init__(center, heading, movable, friction)
        self.radius = float(radius)

    @property
    def rear_dist(self) -> float:
        return self.radius

    @property
    def obj(self) -> Circle:
        return Circle(self.center, self.radius)


class RingEntity(Entity):
    def __init__(self, center: Point, heading: float, inner_radius: float, outer_radius: float,
                 movable: bool = True, friction: float = 0.0):
        super().__init__(center, heading, movable, friction)
        self.inner_radius, self.outer_radius = float(inner_radius), float(outer_radius)

    @property
    def rear_dist(self) -> float:
        return (self.inner_radius + self.outer_radius) / 2.0

    @property
    def obj(self) -> Ring:
        return Ring(self.center, self.inner_radius, self.outer_radius)
