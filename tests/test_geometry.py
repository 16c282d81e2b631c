"""Overlap and distance: symmetric, checked against brute-force sampling,
containment and touching count, distance 0 inside and to the nearest edge outside, and
the array functions agree with the object API."""
import itertools
import math

import numpy as np
import pytest

from carlo import Car, Circle, CircleBuilding, Line, Pedestrian, Point, Rectangle, RectangleBuilding, Ring
from carlo.geometry import (local_rectangle_farthest, point_rectangle_distance,
                            points_in_frame, rectangle_box_overlap, rectangle_corners)


# ---- shapes and an independent brute-force overlap test ---------------------------------

def rect(cx, cy, heading, length, width) -> Rectangle:
    """A rectangle of `length` along `heading`, corners in CARLO's order (written here
    independently of carlo's array functions)."""
    ux, uy = length / 2 * math.cos(heading), length / 2 * math.sin(heading)
    vx, vy = -width / 2 * math.sin(heading), width / 2 * math.cos(heading)
    return Rectangle(Point(cx + ux + vx, cy + uy + vy), Point(cx - ux + vx, cy - uy + vy),
                     Point(cx - ux - vx, cy - uy - vy), Point(cx + ux - vx, cy + uy - vy))


def region_distance(shape, px, py):
    """Distance from points to the region of `shape` (0 inside), written independently:
    a convex polygon by the sides of its edges and segment distances, discs and annuli
    by radius."""
    px, py = np.asarray(px, float), np.asarray(py, float)
    if isinstance(shape, Rectangle):
        corners = shape.corners
        crosses, nearest = [], np.full(px.shape, np.inf)
        for (x1, y1), (x2, y2) in zip(corners, np.roll(corners, -1, axis=0)):
            crosses.append((x2 - x1) * (py - y1) - (y2 - y1) * (px - x1))
            t = np.clip(((px - x1) * (x2 - x1) + (py - y1) * (y2 - y1))
                        / ((x2 - x1) ** 2 + (y2 - y1) ** 2), 0, 1)
            nearest = np.minimum(nearest, np.hypot(px - x1 - t * (x2 - x1), py - y1 - t * (y2 - y1)))
        crosses = np.array(crosses)
        inside = np.all(crosses >= 0, axis=0) | np.all(crosses <= 0, axis=0)
        return np.where(inside, 0.0, nearest)
    d = np.hypot(px - shape.m.x, py - shape.m.y)
    if isinstance(shape, Circle):
        return np.maximum(d - shape.r, 0.0)
    return np.maximum.reduce([shape.r_inner - d, d - shape.r_outer, np.zeros_like(d)])


def boundary_samples(shape, spacing):
    """Points along the boundary of `shape`, at most `spacing` apart."""
    if isinstance(shape, Rectangle):
        corners = shape.corners
        pts = []
        for a, b in zip(corners, np.roll(corners, -1, axis=0)):
            n = int(np.ceil(np.hypot(*(b - a)) / spacing)) + 1
            pts.append(a + np.linspace(0, 1, n)[:, None] * (b - a))
        return np.concatenate(pts)
    radii = [shape.r] if isinstance(shape, Circle) else [shape.r_inner, shape.r_outer]
    pts = []
    for r in radii:
        n = max(int(np.ceil(2 * np.pi * r / spacing)), 8)
        angles = np.linspace(0, 2 * np.pi, n, endpoint=False)
        pts.append(np.stack([shape.m.x + r * np.cos(angles), shape.m.y + r * np.sin(angles)], 1))
    return np.concatenate(pts)


def brute_force_overlap(a, b, spacing=0.02):
    """True/False where sampling decides, None where the shapes are too close to call.

    Two connected closed regions overlap iff a boundary point of one lies in the other
    (containment included). A sample inside proves overlap; all samples farther than the
    spacing prove separation."""
    gap = min(region_distance(b, *boundary_samples(a, spacing).T).min(),
              region_distance(a, *boundary_samples(b, spacing).T).min())
    if gap == 0.0:
        return True
    if gap > spacing:
        return False
    return None


def random_shape(rng, kind):
    cx, cy = rng.uniform(-4, 4, 2)
    if kind == "rect":
        return rect(cx, cy, rng.uniform(0, 2 * np.pi), *rng.uniform(0.3, 5, 2))
    if kind == "box":  # axis-aligned, as buildings are
        return rect(cx, cy, 0.0, *rng.uniform(0.3, 5, 2))
    if kind == "circle":
        return Circle(Point(cx, cy), rng.uniform(0.2, 3))
    inner = rng.uniform(0.5, 3)
    return Ring(Point(cx, cy), inner, inner + rng.uniform(0.3, 3))


PAIRS = [("rect", "rect"), ("rect", "box"), ("rect", "circle"), ("circle", "circle"),
         ("ring", "rect"), ("ring", "circle")]


@pytest.mark.parametrize("kinds", PAIRS, ids=["/".join(k) for k in PAIRS])
def test_overlap_is_symmetric_and_matches_brute_force(kinds):
    rng = np.random.default_rng(PAIRS.index(kinds))
    decided = {True: 0, False: 0}
    for _ in range(150):
        a, b = random_shape(rng, kinds[0]), random_shape(rng, kinds[1])
        forward, backward = a.intersectsWith(b), b.intersectsWith(a)
        assert forward == backward, (str(a), str(b))
        truth = brute_force_overlap(a, b)
        if truth is not None:
            assert forward == truth, (str(a), str(b))
            decided[truth] += 1
    # The random cases exercise both answers, and few are too close to call.
    assert decided[True] > 20 and decided[False] > 20 and sum(decided.values()) > 130


# ---- containment and touching ------------------------------------------------------------

def test_containment_counts():
    big = rect(0, 0, 0.3, 10, 6)
    small = rect(0.5, -0.2, 1.1, 2, 1)  # wholly inside: no edges cross
    assert big.intersectsWith(small) and small.intersectsWith(big)
    circle = Circle(Point(0.2, 0.1), 1.0)  # inside the big rectangle
    assert big.intersectsWith(circle) and circle.intersectsWith(big)
    tiny = rect(0, 0, 0.7, 0.5, 0.3)  # inside the circle
    assert circle.intersectsWith(tiny) and tiny.intersectsWith(circle)
    inner = Circle(Point(0, 0), 0.2)
    assert Circle(Point(0.1, 0), 2).intersectsWith(inner) and inner.intersectsWith(Circle(Point(0.1, 0), 2))
    ring = Ring(Point(0, 0), 5, 9)
    assert ring.intersectsWith(rect(7, 0, 0.4, 1, 1))  # within the band
    assert not ring.intersectsWith(rect(0, 0, 0.4, 2, 2))  # in the hole
    assert not ring.intersectsWith(Circle(Point(1, 0), 3.5))  # in the hole
    assert not Ring(Point(0, 0), 1, 2).intersectsWith(Circle(Point(20, 0), 3))  # outside
    assert ring.intersectsWith(Circle(Point(0, 0), 12))  # the ring lies inside the circle
    # Entities: a car parked wholly inside a building collides (the course's copy missed it).
    assert Car(Point(20, 20), 0.5).collidesWith(RectangleBuilding(Point(20, 20), Point(30, 30)))
    assert Car(Point(0, 0), 0.2).collidesWith(Pedestrian(Point(0.3, 0.1), 0.0))  # pedestrian inside


def test_touching_counts():
    # Shared edge, shared corner, tangent circles, circle tangent to an edge, ring radii.
    a = rect(0, 0, 0.0, 2, 2)
    assert a.intersectsWith(rect(2, 0, 0.0, 2, 2)) and rect(2, 0, 0.0, 2, 2).intersectsWith(a)
    assert a.intersectsWith(rect(2, 2, 0.0, 2, 2))
    assert not a.intersectsWith(rect(2.001, 0, 0.0, 2, 2))
    assert Circle(Point(0, 0), 1).intersectsWith(Circle(Point(3, 0), 2))
    assert not Circle(Point(0, 0), 1).intersectsWith(Circle(Point(3.001, 0), 2))
    assert a.intersectsWith(Circle(Point(3, 0), 2)) and Circle(Point(3, 0), 2).intersectsWith(a)
    assert not a.intersectsWith(Circle(Point(3.001, 0), 2))
    ring = Ring(Point(0, 0), 2, 4)
    assert ring.intersectsWith(Circle(Point(0, 0), 2)) and ring.intersectsWith(Circle(Point(5, 0), 1))
    assert ring.intersectsWith(rect(5, 0, 0.0, 2, 2))  # left edge at x = 4
    assert not ring.intersectsWith(rect(5.001, 0, 0.0, 2, 2))
    # Array SAT test: touching a box edge counts.
    assert rectangle_box_overlap(0.0, 0.0, 1.0, 0.0, 4.0, 2.0, [3.0, 0.0, 1.0, 1.0])
    assert not rectangle_box_overlap(0.0, 0.0, 1.0, 0.0, 4.0, 2.0, [3.001, 0.0, 1.0, 1.0])


def test_segments():
    assert Line(Point(0, 0), Point(2, 2)).intersectsWith(Line(Point(0, 2), Point(2, 0)))  # cross
    assert not Line(Point(0, 0), Point(2, 0)).intersectsWith(Line(Point(0, 1), Point(2, 1)))  # parallel
    assert Line(Point(0, 0), Point(2, 0)).intersectsWith(Line(Point(2, 0), Point(3, 5)))  # end to end
    assert Line(Point(0, 0), Point(2, 0)).intersectsWith(Line(Point(1, 0), Point(3, 0)))  # colinear
    assert not Line(Point(0, 0), Point(1, 0)).intersectsWith(Line(Point(2, 0), Point(3, 0)))
    assert rect(0, 0, 0.0, 2, 2).intersectsWith(Line(Point(-0.5, 0), Point(0.5, 0)))  # inside
    assert Circle(Point(0, 0), 1).intersectsWith(Line(Point(-5, 1), Point(5, 1)))  # tangent


# ---- distances ---------------------------------------------------------------------------

def test_distance_is_zero_inside():
    rng = np.random.default_rng(5)
    shape = rect(1, 2, 0.6, 4, 2)
    for _ in range(50):
        along, across = rng.uniform(-2, 2), rng.uniform(-1, 1)
        p = Point(1 + along * math.cos(0.6) - across * math.sin(0.6),
                  2 + along * math.sin(0.6) + across * math.cos(0.6))
        assert shape.distanceTo(p) == 0
        assert point_rectangle_distance(p.x, p.y, 1, 2, 0.6, 4, 2) == 0
    assert Circle(Point(0, 0), 2).distanceTo(Point(1, 1)) == 0
    assert Ring(Point(0, 0), 1, 3).distanceTo(Point(2, 0)) == 0
    assert Ring(Point(0, 0), 1, 3).distanceTo(Point(0.5, 0)) == pytest.approx(0.5)  # in the hole
    car = Car(Point(5, 5), 1.0)
    assert car.distanceTo(Point(5.5, 5.2)) == 0
    assert car.distanceTo(Pedestrian(Point(5, 5), 0.0)) == 0


def test_distance_to_a_rectangle_is_the_distance_to_its_nearest_edge_outside():
    rng = np.random.default_rng(6)
    checked = 0
    for _ in range(200):
        cx, cy, heading = rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(0, 2 * np.pi)
        length, width = rng.uniform(0.5, 6, 2)
        shape = rect(cx, cy, heading, length, width)
        p = Point(*rng.uniform(-12, 12, 2))
        if region_distance(shape, p.x, p.y) == 0:
            continue
        nearest_edge = min(edge.distanceTo(p) for edge in shape.edges)
        assert shape.distanceTo(p) == pytest.approx(nearest_edge, abs=1e-12)
        assert point_rectangle_distance(p.x, p.y, cx, cy, heading, length, width) == \
            pytest.approx(nearest_edge, abs=1e-12)
        checked += 1
    assert checked > 150
    # A case by hand: 3 m beyond the front edge, 4 m to the side of a corner -> 5.
    assert rect(0, 0, 0.0, 4, 2).distanceTo(Point(5, 5)) == pytest.approx(5.0)


# ---- the array functions agree with the object API ---------------------------------------

def test_array_functions_agree_with_the_object_api():
    rng = np.random.default_rng(7)
    n = 300
    cx, cy = rng.uniform(-5, 5, n), rng.uniform(-5, 5, n)
    heading = rng.uniform(0, 2 * np.pi, n)
    boxes = np.stack([rng.uniform(-5, 5, n), rng.uniform(-5, 5, n),
                      rng.uniform(0.2, 3, n), rng.uniform(0.2, 3, n)], axis=1)
    px, py = rng.uniform(-8, 8, n), rng.uniform(-8, 8, n)
    overlap = rectangle_box_overlap(cx, cy, np.cos(heading), np.sin(heading), 4.0, 2.0, boxes)
    distance = point_rectangle_distance(px, py, cx, cy, heading, 4.0, 2.0)
    corners = rectangle_corners(cx, cy, heading, 4.0, 2.0)
    _, _, along, across = points_in_frame(px, py, cx, cy, np.cos(heading), np.sin(heading))
    farthest = local_rectangle_farthest(along, across, 2.0, 1.0)
    for i in range(n):
        car = Car(Point(cx[i], cy[i]), heading[i])
        box = RectangleBuilding(Point(boxes[i, 0], boxes[i, 1]), Point(2 * boxes[i, 2], 2 * boxes[i, 3]))
        assert overlap[i] == car.collidesWith(box) == box.collidesWith(car)
        assert distance[i] == pytest.approx(car.distanceTo(Point(px[i], py[i])), abs=1e-12)
        np.testing.assert_allclose(corners[i], [[c.x, c.y] for c in car.corners], atol=1e-12)
        assert farthest[i] == pytest.approx(np.hypot(corners[i, :, 0] - px[i], corners[i, :, 1] - py[i]).max())
    assert 50 < overlap.sum() < n - 50  # both answers are exercised
    # CARLO's corner order: front-left, rear-left, rear-right, front-right.
    np.testing.assert_allclose([[c.x, c.y] for c in Car(Point(0, 0), 0.0).corners],
                               [[2, 1], [-2, 1], [-2, -1], [2, -1]])


def test_entity_collisions_use_the_current_shapes():
    car, pedestrian = Car(Point(0, 0), 0.0), Pedestrian(Point(2.4, 0), 0.0)
    assert car.collidesWith(pedestrian) and pedestrian.collidesWith(car)  # 0.4 m of overlap
    pedestrian.center = Point(2.6, 0)
    assert not car.collidesWith(pedestrian)
    assert car.distanceTo(pedestrian) == pytest.approx(0.1)
    round_building = CircleBuilding(Point(0, 5), 3.0)
    assert not car.collidesWith(round_building)
    car.center = Point(0, 1.5)  # the car's top edge at 2.5 enters the disc (from y = 2)
    assert car.collidesWith(round_building) and round_building.collidesWith(car)
    for a, b in itertools.combinations([car, pedestrian, round_building], 2):
        assert a.collidesWith(b) == b.collidesWith(a)
