"""Independent references for the simulator tests, written without carlo's code.

- `reference_tick`: the course's bicycle model (carlo/entities.py), written plainly with
  `math` on floats, one line per equation.
- `CourseIntersection`: the course's intersection env re-created in pure Python
  (tests/course_reference.py, which imports nothing of carlo), with Point objects,
  edge-crossing collisions and float32 corners as the original did it.
"""
from __future__ import annotations

import math

from course_reference import CourseIntersection  # the course's step

__all__ = ["reference_tick", "CourseIntersection", "CAR_LR", "CAR_FRICTION", "PEDESTRIAN_LR",
           "PEDESTRIAN_FRICTION"]

# As in the course's simulator: lr = lf = max(length, width) / 2 for a rectangle, the radius
# for a circle.
CAR_LR, CAR_FRICTION = 4.0 / 2, 0.06
PEDESTRIAN_LR, PEDESTRIAN_FRICTION = 0.5, 0.2


def reference_tick(x, y, heading, vx, vy, steering, acceleration, *, lr, friction,
                   min_speed=0.0, max_speed=math.inf, dt=0.1):
    """One tick of the course's kinematic bicycle model; returns (x, y, heading, vx, vy)."""
    v = math.sqrt(vx * vx + vy * vy)
    lf = lr
    beta = math.atan(lr / (lf + lr) * math.tan(steering))
    v_new = min(max(v + (acceleration - friction) * dt, min_speed), max_speed)
    h_new = heading + ((v + v_new) / lr) * math.sin(beta) * dt / 2
    phi = (heading + h_new) / 2 + beta
    x_new = x + (v + v_new) * math.cos(phi) * dt / 2
    y_new = y + (v + v_new) * math.sin(phi) * dt / 2
    vx_new, vy_new = v_new * math.cos(h_new), v_new * math.sin(h_new)
    return x_new, y_new, h_new % (2 * math.pi), vx_new, vy_new
