"""The course's CARLO intersection step, re-created in pure Python as the original did it.

It imports nothing of `carlo/`: it is a test oracle, a second, separately written
implementation of the dynamics that the tests compare ours with (tests/reference_carlo.py),
and the yardstick that `python -m bench.bench_sim` times ("the course's step"). It follows the original code's way of working, not only
its formulas:

- `Point` objects with Python arithmetic; `Entity.tick` with `np.arctan`, `np.clip` and
  friends on floats, rebuilding the shape after every tick (`buildGeometry`);
- rectangle corners from the edge centres, computed in float32 as the original did;
- collisions by testing every edge of one shape against the other (segment crossings and
  end points inside), between every pair of the world's collidable entities: so, like the
  original, it misses a shape that lies wholly inside another;
- a target's distance to the car as 0 inside, else the minimum over the car's edges;
- `step` clips the action, ticks the world, then computes the observation, the reward
  (which tests for a collision) and the episode end (which tests again), in that order.

Numbers are the course simulator's, as carlo/agents.py and carlo/scenarios/intersection.py
state them.
"""
from __future__ import annotations

import copy

import numpy as np
from gymnasium.utils import seeding

# ---- geometry (original geometry.py) ---------------------------------------------------


class Point:
    def __init__(self, x: float, y: float):
        self.x = float(x)
        self.y = float(y)

    def __add__(self, other):
        return Point(self.x + other.x, self.y + other.y)

    def __sub__(self, other):
        return Point(self.x - other.x, self.y - other.y)

    def __mul__(self, other: float):
        return Point(other * self.x, other * self.y)

    def __rmul__(self, other: float):
        return self.__mul__(other)

    def __truediv__(self, other: float):
        return self.__mul__(1. / other)

    def norm(self, p: int = 2) -> float:
        return (self.x ** p + self.y ** p) ** (1. / p)

    def dot(self, other) -> float:
        return self.x * other.x + self.y * other.y

    def isInside(self, other) -> bool:
        if isinstance(other, Rectangle):
            ab = other.c2 - other.c1
            am = self - other.c1
            bc = other.c3 - other.c2
            bm = self - other.c2
            return 0 <= ab.dot(am) <= ab.dot(ab) and 0 <= bc.dot(bm) <= bc.dot(bc)
        if isinstance(other, Circle):
            return (self - other.m).norm(p=2) <= other.r
        raise NotImplementedError

    def distanceTo(self, other) -> float:
        if isinstance(other, Point):
            return (self - other).norm(p=2)
        if isinstance(other, Line):
            s1, s2 = other.p1, other.p2
            s2_minus_s1 = s2 - s1
            that = (self - s1).dot(s2_minus_s1) / s2_minus_s1.dot(s2_minus_s1)
            tstar = np.minimum(1, np.maximum(0, that))
            return (s1 + tstar * s2_minus_s1 - self).norm(p=2)
        if isinstance(other, Rectangle):
            if self.isInside(other):
                return 0
            return np.min([self.distanceTo(e) for e in other.edges])
        if isinstance(other, Circle):
            return np.maximum(0, self.distanceTo(other.m) - other.r)
        raise NotImplementedError


def _on_segment(p, q, r) -> bool:
    """For colinear p, q, r: whether q lies on the segment pr."""
    return min(p.x, r.x) <= q.x <= max(p.x, r.x) and min(p.y, r.y) <= q.y <= max(p.y, r.y)


def _orientation(p, q, r) -> int:
    """0: colinear, 1: clockwise, 2: counter-clockwise."""
    val = (q.y - p.y) * (r.x - q.x) - (q.x - p.x) * (r.y - q.y)
    if val == 0:
        return 0
    return 1 if val > 0 else 2


class Line:
    def __init__(self, p1: Point, p2: Point):
        self.p1 = p1
        self.p2 = p2

    def intersectsWith(self, other) -> bool:
        if isinstance(other, Line):
            p1, q1, p2, q2 = self.p1, self.p2, other.p1, other.p2
            o1 = _orientation(p1, q1, p2)
            o2 = _orientation(p1, q1, q2)
            o3 = _orientation(p2, q2, p1)
            o4 = _orientation(p2, q2, q1)
            if o1 != o2 and o3 != o4:
                return True
            return ((o1 == 0 and _on_segment(p1, p2, q1)) or (o2 == 0 and _on_segment(p1, q2, q1))
                    or (o3 == 0 and _on_segment(p2, p1, q2)) or (o4 == 0 and _on_segment(p2, q1, q2)))
        if isinstance(other, Rectangle):
            if self.p1.isInside(other) or self.p2.isInside(other):
                return True
            for edge in other.edges:
                if self.intersectsWith(edge):
                    return True
            return False
        if isinstance(other, Circle):
            return other.m.distanceTo(self) <= other.r
        raise NotImplementedError


class Rectangle:
    def __init__(self, c1: Point, c2: Point, c3: Point):
        self.c1, self.c2, self.c3 = c1, c2, c3
        self.c4 = c3 + c1 - c2

    @property
    def edges(self):
        return [Line(self.c1, self.c2), Line(self.c2, self.c3), Line(self.c3, self.c4),
                Line(self.c4, self.c1)]

    def distanceTo(self, other) -> float:
        if isinstance(other, Point):
            return other.distanceTo(self)
        raise NotImplementedError

    def intersectsWith(self, other) -> bool:
        if isinstance(other, Line):
            return other.intersectsWith(self)
        if isinstance(other, (Rectangle, Circle)):
            for edge in self.edges:
                if edge.intersectsWith(other):
                    return True
            return False
        raise NotImplementedError


class Circle:
    def __init__(self, m: Point, r: float):
        self.m = m
        self.r = r

    def distanceTo(self, other) -> float:
        if isinstance(other, Point):
            return other.distanceTo(self)
        raise NotImplementedError

    def intersectsWith(self, other) -> bool:
        if isinstance(other, (Line, Rectangle)):
            return other.intersectsWith(self)
        if isinstance(other, Circle):
            return self.m.distanceTo(other.m) <= self.r + other.r
        raise NotImplementedError


# ---- entities (original entities.py, agents.py) ----------------------------------------


class Entity:
    def __init__(self, center: Point, heading: float, movable: bool = True, friction: float = 0):
        self.center = center
        self.heading = heading
        self.movable = movable
        self.collidable = True
        if movable:
            self.friction = friction
            self.velocity = Point(0, 0)
            self.acceleration = 0
            self.angular_velocity = 0
            self.inputSteering = 0
            self.inputAcceleration = 0
            self.max_speed = np.inf
            self.min_speed = 0

    @property
    def speed(self) -> float:
        return self.velocity.norm(p=2) if self.movable else 0

    def set_control(self, inputSteering: float, inputAcceleration: float):
        self.inputSteering = inputSteering
        self.inputAcceleration = inputAcceleration

    @property
    def rear_dist(self) -> float:
        if isinstance(self, RectangleEntity):
            return np.maximum(self.size.x, self.size.y) / 2.
        if isinstance(self, CircleEntity):
            return self.radius
        raise NotImplementedError

    def tick(self, dt: float):
        if self.movable:
            speed = self.speed
            heading = self.heading
            lr = self.rear_dist
            lf = lr
            beta = np.arctan(lr / (lf + lr) * np.tan(self.inputSteering))
            new_angular_velocity = speed * self.inputSteering
            new_acceleration = self.inputAcceleration - self.friction
            new_speed = np.clip(speed + new_acceleration * dt, self.min_speed, self.max_speed)
            new_heading = heading + ((speed + new_speed) / lr) * np.sin(beta) * dt / 2.
            angle = (heading + new_heading) / 2. + beta
            new_center = self.center + (speed + new_speed) * Point(np.cos(angle), np.sin(angle)) * dt / 2.
            new_velocity = Point(new_speed * np.cos(new_heading), new_speed * np.sin(new_heading))
            self.center = new_center
            self.heading = np.mod(new_heading, 2 * np.pi)
            self.velocity = new_velocity
            self.acceleration = new_acceleration
            self.angular_velocity = new_angular_velocity
            self.buildGeometry()

    def buildGeometry(self):
        raise NotImplementedError

    def collidesWith(self, other) -> bool:
        if isinstance(other, Entity):
            return self.obj.intersectsWith(other.obj)
        return self.obj.intersectsWith(other)

    def distanceTo(self, other) -> float:
        if isinstance(other, Entity):
            return self.obj.distanceTo(other.obj)
        return self.obj.distanceTo(other)

    def copy(self):
        return copy.deepcopy(self)


class RectangleEntity(Entity):
    def __init__(self, center: Point, heading: float, size: Point, movable: bool = True,
                 friction: float = 0):
        super().__init__(center, heading, movable, friction)
        self.size = size
        self.buildGeometry()

    @property
    def edge_centers(self):
        edge_centers = np.zeros((4, 2), dtype=np.float32)  # float32, as the original
        x, y, w, h = self.center.x, self.center.y, self.size.x, self.size.y
        edge_centers[0] = [x + w / 2. * np.cos(self.heading), y + w / 2. * np.sin(self.heading)]
        edge_centers[1] = [x - h / 2. * np.sin(self.heading), y + h / 2. * np.cos(self.heading)]
        edge_centers[2] = [x - w / 2. * np.cos(self.heading), y - w / 2. * np.sin(self.heading)]
        edge_centers[3] = [x + h / 2. * np.sin(self.heading), y - h / 2. * np.cos(self.heading)]
        return edge_centers

    @property
    def corners(self):
        ec = self.edge_centers
        c = np.array([self.center.x, self.center.y])
        return [Point(*(ec[1] + ec[0] - c)), Point(*(ec[2] + ec[1] - c)),
                Point(*(ec[3] + ec[2] - c)), Point(*(ec[0] + ec[3] - c))]

    def buildGeometry(self):
        self.obj = Rectangle(*self.corners[:-1])


class CircleEntity(Entity):
    def __init__(self, center: Point, heading: float, radius: float, movable: bool = True,
                 friction: float = 0):
        super().__init__(center, heading, movable, friction)
        self.radius = radius
        self.buildGeometry()

    def buildGeometry(self):
        self.obj = Circle(self.center, self.radius)


class Car(RectangleEntity):
    def __init__(self, center: Point, heading: float):
        super().__init__(center, heading, Point(4., 2.), True, 0.06)


class Pedestrian(CircleEntity):
    def __init__(self, center: Point, heading: float):
        super().__init__(center, heading, .5, True, 0.2)


class RectangleBuilding(RectangleEntity):
    def __init__(self, center: Point, size: Point):
        super().__init__(center, 0., size, False, 0.)


class Painting(RectangleEntity):
    def __init__(self, center: Point, size: Point, heading: float = 0.):
        super().__init__(center, heading, size, False, 0.)
        self.collidable = False


class World:
    def __init__(self, dt: float):
        self.dynamic_agents = []
        self.static_agents = []
        self.t = 0
        self.dt = dt

    def add(self, entity: Entity):
        (self.dynamic_agents if entity.movable else self.static_agents).append(entity)

    def tick(self):
        for agent in self.dynamic_agents:
            agent.tick(self.dt)
        self.t += self.dt

    def collision_exists(self) -> bool:
        for i in range(len(self.dynamic_agents)):
            for j in range(i + 1, len(self.dynamic_agents)):
                if self.dynamic_agents[i].collidable and self.dynamic_agents[j].collidable:
                    if self.dynamic_agents[i].collidesWith(self.dynamic_agents[j]):
                        return True
            for j in range(len(self.static_agents)):
                if self.dynamic_agents[i].collidable and self.static_agents[j].collidable:
                    if self.dynamic_agents[i].collidesWith(self.static_agents[j]):
                        return True
        return False


# ---- the intersection scenario (original intersection_scenario.py) ---------------------

DT = 0.1
MAP_WIDTH, MAP_HEIGHT = 80., 120.
LANE_WIDTH = 4.4
SIDEWALK_WIDTH = 2.0
LANE_MARKER_HEIGHT = 3.8
LANE_MARKER_WIDTH = 0.5
BUILDING_WIDTH = (MAP_WIDTH - 2 * SIDEWALK_WIDTH - 2 * LANE_WIDTH - LANE_MARKER_WIDTH) / 2.
TOP_BUILDING_HEIGHT = MAP_HEIGHT - (LANE_MARKER_WIDTH / 2. + LANE_WIDTH + SIDEWALK_WIDTH)
BOTTOM_BUILDING_HEIGHT = -LANE_MARKER_WIDTH / 2. - LANE_WIDTH - SIDEWALK_WIDTH
MAX_SPEED = 30.
ACTION_LOW = np.array([-0.5, -2.0], dtype=np.float32)
ACTION_HIGH = np.array([0.5, 1.5], dtype=np.float32)


class CourseIntersection:
    """The course's intersection env: `reset(seed)` -> obs, `step(action)` -> (obs, reward,
    done, info), goal 0 left, 1 straight, 2 right, 3 any."""

    def __init__(self, goal: int = 1, T: float = 200 * DT - DT / 2):
        self.active_goal = goal
        self.dt = DT
        self.T = T
        self.np_random = seeding.np_random(0)[0]
        self.init_ego = Car(Point(MAP_WIDTH / 2. + LANE_MARKER_WIDTH / 2. + LANE_WIDTH / 2., 0),
                            heading=np.pi / 2)
        self.init_ego.velocity = Point(0, 10.)
        self.init_ego.min_speed = 0.
        self.init_ego.max_speed = MAX_SPEED

    def reset(self, seed: int | None = None):
        if seed is not None:
            self.np_random = seeding.np_random(seed)[0]
        self.world = World(self.dt)
        iy = self.intersection_y = self.np_random.random() * MAP_HEIGHT / 2. + MAP_HEIGHT / 4.
        self.targets = [Point(0., iy + LANE_WIDTH / 2. + LANE_MARKER_WIDTH / 2.),
                        Point(MAP_WIDTH / 2. + LANE_MARKER_WIDTH / 2. + LANE_WIDTH / 2., MAP_HEIGHT),
                        Point(MAP_WIDTH, iy - LANE_WIDTH / 2. - LANE_MARKER_WIDTH / 2.)]
        top_h, bottom_h = TOP_BUILDING_HEIGHT - iy, BOTTOM_BUILDING_HEIGHT + iy
        for center, size in (
                (Point(MAP_WIDTH - BUILDING_WIDTH / 2., MAP_HEIGHT - top_h / 2.), Point(BUILDING_WIDTH, top_h)),
                (Point(BUILDING_WIDTH / 2., MAP_HEIGHT - top_h / 2.), Point(BUILDING_WIDTH, top_h)),
                (Point(BUILDING_WIDTH / 2., bottom_h / 2.), Point(BUILDING_WIDTH, bottom_h)),
                (Point(MAP_WIDTH - BUILDING_WIDTH / 2., bottom_h / 2.), Point(BUILDING_WIDTH, bottom_h))):
            self.world.add(Painting(center, size + Point(2 * SIDEWALK_WIDTH, 2 * SIDEWALK_WIDTH)))
            self.world.add(RectangleBuilding(center, size))
        # Decorative lane markers (they cost the collision loop a collidable test each).
        for y in np.arange(LANE_MARKER_HEIGHT / 2., bottom_h - LANE_MARKER_HEIGHT / 2., 2 * LANE_MARKER_HEIGHT):
            self.world.add(Painting(Point(MAP_WIDTH / 2., y), Point(LANE_MARKER_WIDTH, LANE_MARKER_HEIGHT)))
        for y in np.arange(MAP_HEIGHT - top_h + LANE_MARKER_HEIGHT / 2., MAP_HEIGHT - LANE_MARKER_HEIGHT / 2.,
                           2 * LANE_MARKER_HEIGHT):
            self.world.add(Painting(Point(MAP_WIDTH / 2., y), Point(LANE_MARKER_WIDTH, LANE_MARKER_HEIGHT)))
        for x in (list(np.arange(LANE_MARKER_HEIGHT / 2., BUILDING_WIDTH - LANE_MARKER_HEIGHT / 2.,
                                 2 * LANE_MARKER_HEIGHT))
                  + list(np.arange(MAP_WIDTH - BUILDING_WIDTH + LANE_MARKER_HEIGHT / 2.,
                                   MAP_WIDTH - LANE_MARKER_HEIGHT / 2., 2 * LANE_MARKER_HEIGHT))):
            self.world.add(Painting(Point(x, iy), Point(LANE_MARKER_HEIGHT, LANE_MARKER_WIDTH)))
        self.world.add(Pedestrian(Point(BUILDING_WIDTH + 1., bottom_h + 1.), np.pi))
        self.world.add(Pedestrian(Point(MAP_WIDTH - BUILDING_WIDTH - 1., bottom_h + 1.), np.pi))
        self.ego = self.init_ego.copy()
        self.ego.center += Point(self.np_random.random() - 0.5, self.np_random.random() * (iy - 12))
        self.ego.velocity = Point(0, self.np_random.random() * 5)
        self.ego.buildGeometry()
        self.world.add(self.ego)
        return self._get_obs()

    def _get_obs(self):
        return np.array([self.ego.center.x, self.ego.center.y, self.ego.speed, self.ego.heading,
                         self.intersection_y])

    def _target_distance(self):
        if self.active_goal < len(self.targets):
            return self.ego.distanceTo(self.targets[self.active_goal])
        return np.min([self.ego.distanceTo(target) for target in self.targets])

    @property
    def target_reached(self) -> bool:
        return self._target_distance() < 1.

    @property
    def collision_exists(self) -> bool:
        return self.world.collision_exists()

    def _get_reward(self):
        if self.collision_exists:
            return -200
        return -0.01 * self._target_distance()

    def step(self, action):
        action = np.clip(action, ACTION_LOW, ACTION_HIGH)
        self.ego.set_control(action[0], action[1])
        self.world.tick()
        return (self._get_obs(), self._get_reward(),
                self.collision_exists or self.target_reached or self.world.t >= self.T, {})
