"""Shapes and the overlap and distance tests between them.

Two layers: CARLO's object API (`Point`, `Line`, `Rectangle`, `Circle`, `Ring` with
`intersectsWith` and `distanceTo`), and the array functions under it, which take batches
of shapes so that the scenario environments test a thousand cars at once. The object API
calls the array functions, so there is one implementation of each test.

Touching counts as overlap everywhere. Unlike the course's copy, a shape lying wholly
inside another overlaps it (rectangles use a separating-axis test).
"""
from __future__ import annotations

import numpy as np


# ----------------------------------------------------------------------------------------
# Array functions. Shapes are given by arrays broadcast against each other.
# ----------------------------------------------------------------------------------------

def rectangle_corners(cx, cy, heading, length, width):
    """Corners (..., 4, 2) of rectangles of `length` along `heading` and `width` across.

    Order as in CARLO: front-left, rear-left, rear-right, front-right.
    """
    cos, sin = np.cos(heading), np.sin(heading)
    half_l, half_w = np.asarray(length) / 2.0, np.asarray(width) / 2.0
    along = np.stack([half_l * cos, half_l * sin], axis=-1)
    across = np.stack([-half_w * sin, half_w * cos], axis=-1)
    center = np.stack(np.broadcast_arrays(cx, cy), axis=-1)
    return np.stack([center + along + across, center - along + across,
                     center - along - across, center + along - across], axis=-2)


def points_in_frame(px, py, cx, cy, cos, sin):
    """Points seen from rectangles centred at (cx, cy) with axis (cos, sin).

    Returns (dx, dy, along, across): the offset from the centre in world axes, and the
    same offset along and across the rectangle's axis. The distance and overlap tests
    below are arithmetic on these, so a step computes them once for all its tests.
    """
    dx, dy = px - cx, py - cy
    return dx, dy, dx * cos + dy * sin, dy * cos - dx * sin


def local_rectangle_distance(along, across, half_length, half_width):
    """Distance from points (given in a rectangle's frame) to the rectangle: 0 inside."""
    beyond_along = np.maximum(np.abs(along) - half_length, 0.0)
    beyond_across = np.maximum(np.abs(across) - half_width, 0.0)
    # sqrt(a*a + b*b), as CARLO's norm, runs faster over many points than np.hypot.
    return np.sqrt(beyond_along * beyond_along + beyond_across * beyond_across)


def local_rectangle_farthest(along, across, half_length, half_width):
    """Distance from points (given in a rectangle's frame) to the rectangle's farthest corner."""
    return np.hypot(np.abs(along) + half_length, np.abs(across) + half_width)


def local_rectangle_box_overlap(dx, dy, along, across, cos, sin, half_length, half_width,
                                box_half_width, box_half_height):
    """Whether rectangles overlap axis-aligned boxes, by the separating-axis theorem.

    (dx, dy, along, across) locate the boxes' centres as `points_in_frame` gives them;
    the rectangles have axis (cos, sin) and the given half sizes. Touching and
    containment count.
    """
    abs_cos, abs_sin = np.abs(cos), np.abs(sin)
    # The four candidate separating axes: x, y, and the rectangle's own two.
    return ((np.abs(dx) <= box_half_width + (half_length * abs_cos + half_width * abs_sin))
            & (np.abs(dy) <= box_half_height + (half_length * abs_sin + half_width * abs_cos))
            & (np.abs(along) <= half_length + (box_half_width * abs_cos + box_half_height * abs_sin))
            & (np.abs(across) <= half_width + (box_half_width * abs_sin + box_half_height * abs_cos)))


def point_rectangle_distance(px, py, cx, cy, heading, length, width):
    """Distance from points to rectangles: 0 inside or on the boundary."""
    _, _, along, across = points_in_frame(px, py, cx, cy, np.cos(heading), np.sin(heading))
    return local_rectangle_distance(along, across, np.asarray(length) / 2.0,
                                    np.asarray(width) / 2.0)


def rectangle_box_overlap(cx, cy, cos, sin, length, width, box):
    """Whether rectangles overlap axis-aligned boxes, by the separating-axis theorem.

    The rectangles have centres (cx, cy) and axis (cos, sin); box: (..., 4) as
    [centre_x, centre_y, half_width, half_height]. Touching and containment count.
    """
    box = np.asarray(box, dtype=float)
    located = points_in_frame(box[..., 0], box[..., 1], cx, cy, cos, sin)
    return local_rectangle_box_overlap(*located, cos, sin, np.asarray(length) / 2.0,
                                       np.asarray(width) / 2.0, box[..., 2], box[..., 3])


def polygons_overlap(a, b):
    """Whether convex polygons overlap (separating-axis test). a, b: (..., K, 2) corners."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    separated = np.zeros(np.broadcast_shapes(a.shape[:-2], b.shape[:-2]), dtype=bool)
    for poly in (a, b):
        edges = np.roll(poly, -1, axis=-2) - poly
        normals = np.stack([-edges[..., 1], edges[..., 0]], axis=-1)  # (..., K, 2)
        proj_a = np.einsum("...kd,...jd->...kj", normals, a)
        proj_b = np.einsum("...kd,...jd->...kj", normals, b)
        gap = (proj_a.max(-1) < proj_b.min(-1)) | (proj_b.max(-1) < proj_a.min(-1))
        separated |= gap.any(-1)
    return ~separated


def point_segment_distance(px, py, x1, y1, x2, y2):
    """Distance from points to segments."""
    ex, ey = x2 - x1, y2 - y1
    length2 = ex * ex + ey * ey
    t = np.where(length2 > 0, ((px - x1) * ex + (py - y1) * ey) / np.where(length2 > 0, length2, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    return np.hypot(px - (x1 + t * ex), py - (y1 + t * ey))


def point_polygon_distance(point, corners):
    """Distance from a point (2,) to a convex polygon (K, 2): 0 inside."""
    corners = np.asarray(corners, dtype=float)
    nxt = np.roll(corners, -1, axis=0)
    edges = nxt - corners
    cross = edges[:, 0] * (point[1] - corners[:, 1]) - edges[:, 1] * (point[0] - corners[:, 0])
    if np.all(cross >= 0) or np.all(cross <= 0):
        return 0.0
    return float(np.min(point_segment_distance(point[0], point[1], corners[:, 0], corners[:, 1],
                                               nxt[:, 0], nxt[:, 1])))


# ----------------------------------------------------------------------------------------
# CARLO's object API.
# ----------------------------------------------------------------------------------------

class Point:
    """A 2D point or vector."""

    __slots__ = ("x", "y")

    def __init__(self, x: float, y: float):
        self.x = float(x)
        self.y = float(y)

    def __str__(self):
        return f"Point({self.x}, {self.y})"

    __repr__ = __str__

    def __add__(self, other: "Point") -> "Point":
        return Point(self.x + other.x, self.y + other.y)

    def __sub__(self, other: "Point") -> "Point":
        return Point(self.x - other.x, self.y - other.y)

    def __neg__(self) -> "Point":
        return Point(-self.x, -self.y)

    def __mul__(self, other: float) -> "Point":
        return Point(self.x * other, self.y * other)

    def __rmul__(self, other: float) -> "Point":
        return Point(other * self.x, other * self.y)

    def __truediv__(self, other: float) -> "Point":
        return Point(self.x / other, self.y / other)

    def __eq__(self, other) -> bool:
        return isinstance(other, Point) and self.x == other.x and self.y == other.y

    def __iter__(self):
        yield self.x
        yield self.y

    def norm(self, p: int = 2) -> float:
        return (abs(self.x) ** p + abs(self.y) ** p) ** (1.0 / p)

    def dot(self, other: "Point") -> float:
        return self.x * other.x + self.y * other.y

    def isInside(self, other) -> bool:
        return other.distanceTo(self) == 0 if not isinstance(other, Point) else self == other

    def distanceTo(self, other) -> float:
        if isinstance(other, Point):
            return (self - other).norm()
        return other.distanceTo(self)

    def intersectsWith(self, other) -> bool:
        return self.distanceTo(other) == 0

    def copy(self) -> "Point":
        return Point(self.x, self.y)


class Line:
    """A segment from p1 to p2."""

    def __init__(self, p1: Point, p2: Point):
        self.p1, self.p2 = p1, p2

    def __str__(self):
        return f"Line({self.p1}, {self.p2})"

    def distanceTo(self, other) -> float:
        if isinstance(other, Point):
            return float(point_segment_distance(other.x, other.y, self.p1.x, self.p1.y,
                                                self.p2.x, self.p2.y))
        raise NotImplementedError(f"distance from a Line to a {type(other).__name__}")

    def intersectsWith(self, other) -> bool:
        if isinstance(other, Point):
            return self.distanceTo(other) == 0
        if isinstance(other, Line):
            return _segments_intersect(self, other)
        return other.intersectsWith(self)


def _segments_intersect(a: Line, b: Line) -> bool:
    def orient(p, q, r):
        return np.sign((q.x - p.x) * (r.y - p.y) - (q.y - p.y) * (r.x - p.x))

    o1, o2 = orient(a.p1, a.p2, b.p1), orient(a.p1, a.p2, b.p2)
    o3, o4 = orient(b.p1, b.p2, a.p1), orient(b.p1, b.p2, a.p2)
    if o1 != o2 and o3 != o4:
        return True
    return (a.distanceTo(b.p1) == 0 or a.distanceTo(b.p2) == 0
            or b.distanceTo(a.p1) == 0 or b.distanceTo(a.p2) == 0)


class Rectangle:
    """A rectangle given by its corners in order (c4 completes the parallelogram if omitted)."""

    def __init__(self, c1: Point, c2: Point, c3: Point, c4: Point | None = None):
        self.c1, self.c2, self.c3 = c1, c2, c3
        self.c4 = c4 if c4 is not None else c1 + c3 - c2

    def __str__(self):
        return f"Rectangle({self.c1}, {self.c2}, {self.c3}, {self.c4})"

    @property
    def corners(self) -> np.ndarray:
        return np.array([[c.x, c.y] for c in (self.c1, self.c2, self.c3, self.c4)])

    @property
    def edges(self) -> list[Line]:
        return [Line(self.c1, self.c2), Line(self.c2, self.c3), Line(self.c3, self.c4),
                Line(self.c4, self.c1)]

    def distanceTo(self, other) -> float:
        if isinstance(other, Point):
            return point_polygon_distance(np.array([other.x, other.y]), self.corners)
        raise NotImplementedError(f"distance from a Rectangle to a {type(other).__name__}")

    def intersectsWith(self, other) -> bool:
        if isinstance(other, Point):
            return self.distanceTo(other) == 0
        if isinstance(other, Line):
            return (self.distanceTo(other.p1) == 0 or self.distanceTo(other.p2) == 0
                    or any(edge.intersectsWith(other) for edge in self.edges))
        if isinstance(other, Rectangle):
            return bool(polygons_overlap(self.corners, other.corners))
        if isinstance(other, Circle):
            return self.distanceTo(other.m) <= other.r
        if isinstance(other, Ring):
            return other.intersectsWith(self)
        raise NotImplementedError(f"overlap of a Rectangle and a {type(other).__name__}")


class Circle:
    """A disc of centre m and radius r."""

    def __init__(self, m: Point, r: float):
        self.m, self.r = m, float(r)

    def __str__(self):
        return f"Circle(m: {self.m}, r: {self.r})"

    def distanceTo(self, other) -> float:
        if isinstance(other, Point):
            return max(0.0, self.m.distanceTo(other) - self.r)
        raise NotImplementedError(f"distance from a Circle to a {type(other).__name__}")

    def intersectsWith(self, other) -> bool:
        if isinstance(other, Point):
            return self.m.distanceTo(other) <= self.r
        if isinstance(other, Line):
            return other.distanceTo(self.m) <= self.r
        if isinstance(other, Rectangle):
            return other.intersectsWith(self)
        if isinstance(other, Circle):
            return self.m.distanceTo(other.m) <= self.r + other.r
        if isinstance(other, Ring):
            return other.intersectsWith(self)
        raise NotImplementedError(f"overlap of a Circle and a {type(other).__name__}")


class Ring:
    """An annulus of centre m between radii r_inner and r_outer."""

    def __init__(self, m: Point, r_inner: float, r_outer: float):
        if r_inner > r_outer:
            raise ValueError(f"Ring: inner radius {r_inner} exceeds outer radius {r_outer}")
        self.m, self.r_inner, self.r_outer = m, float(r_inner), float(r_outer)

    def __str__(self):
        return f"Ring(m: {self.m}, r_inner: {self.r_inner}, r_outer: {self.r_outer})"

    def distanceTo(self, other) -> float:
        if isinstance(other, Point):
            d = self.m.distanceTo(other)
            return max(0.0, self.r_inner - d, d - self.r_outer)
        raise NotImplementedError(f"distance from a Ring to a {type(other).__name__}")

    def _radial_range(self, other) -> tuple[float, float]:
        """Nearest and farthest distance from the ring's centre to the points of `other`."""
        if isinstance(other, Point):
            d = self.m.distanceTo(other)
            return d, d
        if isinstance(other, Line):
            far = max(self.m.distanceTo(other.p1), self.m.distanceTo(other.p2))
            return other.distanceTo(self.m), far
        if isinstance(other, Rectangle):
            corners = other.corners
            far = float(np.max(np.hypot(corners[:, 0] - self.m.x, corners[:, 1] - self.m.y)))
            return other.distanceTo(self.m), far
        if isinstance(other, Circle):
            d = self.m.distanceTo(other.m)
            return max(0.0, d - other.r), d + other.r
        raise NotImplementedError(f"overlap of a Ring and a {type(other).__name__}")

    def intersectsWith(self, other) -> bool:
        # A connected shape covers every radius between its nearest and farthest point.
        near, far = self._radial_range(other)
        return far >= self.r_inner and near <= self.r_outer
