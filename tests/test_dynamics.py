"""The kinematic bicycle model (carlo/entities.py) against hand-worked cases, an independent
reference, and the course's step; its invariants; and state assignment taking effect."""
import math

import numpy as np
import pytest

import carlo
from carlo import Car, Pedestrian, Point, RectangleBuilding, bicycle_step
from reference_carlo import (CAR_FRICTION, CAR_LR, PEDESTRIAN_FRICTION, PEDESTRIAN_LR,
                             CourseIntersection, reference_tick)

DT = 0.1
TWO_PI = 2 * math.pi


def angle_gap(a, b):
    """|a - b| as angles (2*pi and 0 are the same heading)."""
    return np.abs((np.asarray(a) - np.asarray(b) + math.pi) % TWO_PI - math.pi)


def car_state(car):
    return np.array([car.center.x, car.center.y, car.heading, car.velocity.x, car.velocity.y])


# ---- cases worked out by hand ----------------------------------------------------------

def test_straight_coasting_loses_friction_times_dt_each_tick():
    car = Car(Point(0, 0), 0.0)
    car.velocity = Point(10, 0)
    car.tick(DT)
    # v_new = 10 - 0.06 * 0.1 = 9.994; x = (10 + 9.994) * 0.1 / 2 = 0.9997; no turn.
    assert car.speed == pytest.approx(9.994, abs=1e-12)
    assert (car.center.x, car.center.y, car.heading) == (pytest.approx(0.9997, abs=1e-12), 0.0, 0.0)
    assert (car.velocity.x, car.velocity.y) == (pytest.approx(9.994, abs=1e-12), 0.0)
    assert car.acceleration == pytest.approx(-0.06)
    for _ in range(99):
        car.tick(DT)
    # Speed falls linearly to 10 - 100 * 0.006 = 9.4; the trapezoid rule is exact for a
    # linear speed, so x = 10 s * (10 + 9.4) / 2 = 97.
    assert car.speed == pytest.approx(9.4, abs=1e-9)
    assert car.center.x == pytest.approx(97.0, abs=1e-9)
    assert car.center.y == 0.0 and car.heading == 0.0


def test_steering_case_by_the_formulas():
    # Car at (10, 20) heading north at 5 m/s, steering 0.3, throttle 1.0, lr = lf = 2:
    #   beta  = atan(2 / 4 * tan 0.3) = atan(0.5 * 0.309336249609623) = 0.153452194891849
    #   v_new = 5 + (1.0 - 0.06) * 0.1 = 5.094
    #   h_new = pi/2 + ((5 + 5.094) / 2) * sin(beta) * 0.1 / 2
    #         = 1.570796326794897 + 5.047 * 0.152850665683288 * 0.05 = 1.609368192280074
    #   phi   = (pi/2 + h_new) / 2 + beta = 1.743534454429335
    #   x     = 10 + 10.094 * cos(phi) * 0.05 = 9.913251978082359
    #   y     = 20 + 10.094 * sin(phi) * 0.05 = 20.497188968796950
    #   v     = 5.094 * (cos h_new, sin h_new) = (-0.196436365021238, 5.090211071703927)
    expected = np.array([9.913251978082359, 20.49718896879695, 1.609368192280074,
                         -0.196436365021238, 5.090211071703927])
    car = Car(Point(10, 20), math.pi / 2)
    car.velocity = Point(0, 5)
    car.set_control(0.3, 1.0)
    car.tick(DT)
    np.testing.assert_allclose(car_state(car), expected, rtol=0, atol=1e-12)
    assert car.speed == pytest.approx(5.094, abs=1e-12)
    assert car.angular_velocity == pytest.approx(5 * 0.3)  # CARLO's bookkeeping: v * delta
    # The array function gives the same numbers.
    out = bicycle_step(10.0, 20.0, math.pi / 2, 5.0, 0.3, 1.0, lr=2.0, friction=0.06,
                       min_speed=0.0, max_speed=math.inf, dt=DT)
    np.testing.assert_allclose(np.array(out, dtype=float), expected, rtol=0, atol=1e-12)


def test_velocity_only_matters_through_its_norm():
    # A velocity not aligned with the heading: the tick uses its norm and realigns it.
    car = Car(Point(0, 0), 0.0)
    car.velocity = Point(3, 4)  # speed 5, pointing off the heading
    car.tick(DT)
    # v_new = 5 - 0.006 = 4.994, straight along +x: x = (5 + 4.994) * 0.05 = 0.4997.
    np.testing.assert_allclose(car_state(car), [0.4997, 0.0, 0.0, 4.994, 0.0], atol=1e-12)


# ---- against the independent reference and the course's step ----------------------------

def test_random_actions_match_the_reference_for_200_steps():
    rng = np.random.default_rng(0)
    for trial in range(20):
        x, y = rng.uniform(-50, 50, 2)
        heading = rng.uniform(0, TWO_PI)
        vx, vy = rng.uniform(-8, 8, 2)  # not aligned with the heading
        max_speed = [math.inf, 30.0][trial % 2]
        car = Car(Point(x, y), heading)
        car.velocity = Point(vx, vy)
        car.max_speed = max_speed
        ref = (x, y, heading, vx, vy)
        # Raw inputs, beyond the env's clip: Entity.tick applies whatever it is given.
        steering = rng.uniform(-0.8, 0.8, 200)
        throttle = rng.uniform(-3.0, 3.0, 200)
        for k in range(200):
            car.set_control(steering[k], throttle[k])
            car.tick(DT)
            ref = reference_tick(*ref, steering[k], throttle[k], lr=CAR_LR, friction=CAR_FRICTION,
                                 max_speed=max_speed)
            got = car_state(car)
            np.testing.assert_allclose(got[[0, 1, 3, 4]], np.array(ref)[[0, 1, 3, 4]], rtol=0, atol=1e-9)
            assert angle_gap(got[2], ref[2]) < 1e-9


def test_batched_step_matches_the_reference_car_by_car():
    rng = np.random.default_rng(1)
    n = 64
    x, y = rng.uniform(-50, 50, n), rng.uniform(-50, 50, n)
    heading = rng.uniform(0, TWO_PI, n)
    speed = rng.uniform(0, 12, n)
    vx, vy = speed * np.cos(heading), speed * np.sin(heading)
    refs = [tuple(float(a[i]) for a in (x, y, heading, vx, vy)) for i in range(n)]
    for _ in range(200):
        steering, throttle = rng.uniform(-0.5, 0.5, n), rng.uniform(-2, 1.5, n)
        x, y, heading, vx, vy = bicycle_step(x, y, heading, np.hypot(vx, vy), steering, throttle,
                                             lr=2.0, friction=0.06, min_speed=0.0,
                                             max_speed=30.0, dt=DT)
        refs = [reference_tick(*refs[i], steering[i], throttle[i], lr=CAR_LR,
                               friction=CAR_FRICTION, max_speed=30.0) for i in range(n)]
    ref = np.array(refs)
    np.testing.assert_allclose(np.stack([x, y, vx, vy], 1), ref[:, [0, 1, 3, 4]], rtol=0, atol=1e-9)
    assert angle_gap(heading, ref[:, 2]).max() < 1e-9


@pytest.mark.parametrize("goal", [0, 1, 2, 3])
def test_intersection_env_retraces_the_course_step(goal):
    """Same seed and actions (out-of-range ones too): the course's states to 1e-9 for the
    whole episode, and the same episode end."""
    rng = np.random.default_rng(10 + goal)
    steps_compared = 0
    for seed in range(3 * goal, 3 * goal + 3):
        course, env = CourseIntersection(goal), carlo.IntersectionScenario(goal)
        np.testing.assert_array_equal(env.reset(seed=seed)[0], course.reset(seed=seed))
        for _ in range(200):
            # Gentle steering keeps some episodes long; the range exceeds the clip.
            action = [rng.normal(0, 0.3), rng.uniform(-2.5, 2.5)]
            course_obs, course_reward, course_done, _ = course.step(action)
            obs, reward, terminated, truncated, _ = env.step(action)
            steps_compared += 1
            assert obs[3] < TWO_PI
            np.testing.assert_allclose(obs[[0, 1, 2, 4]], course_obs[[0, 1, 2, 4]], rtol=0, atol=1e-9)
            assert angle_gap(obs[3], course_obs[3]) < 1e-9
            # The course's float32 corners carry about 1e-6 of rounding into distances.
            assert reward == pytest.approx(course_reward, abs=1e-6)
            assert (terminated or truncated) == course_done
            if course_done:
                break
    assert steps_compared > 150


# ---- invariants --------------------------------------------------------------------------

def test_heading_stays_in_zero_to_two_pi():
    rng = np.random.default_rng(2)
    car = Car(Point(0, 0), 0.1)
    car.velocity = Point(10, 0)
    for k in range(600):  # circles both ways, crossing 0 / 2*pi many times
        car.set_control(0.5 if (k // 150) % 2 == 0 else -0.5, rng.uniform(-0.05, 0.1))
        car.tick(DT)
        assert 0.0 <= car.heading < TWO_PI
    # Wrapping: turning right from heading 0 gives a heading just below 2*pi.
    _, _, h, _, _ = bicycle_step(0.0, 0.0, 0.0, 5.0, -0.1, 0.0, lr=2.0, friction=0.06,
                                 min_speed=0.0, max_speed=30.0, dt=DT)
    assert 6.2 < h < TWO_PI
    # A tiny negative angle: mod 2*pi alone rounds it to 2*pi; ours gives 0.
    assert np.mod(-1e-20, TWO_PI) == TWO_PI
    _, _, h, _, _ = bicycle_step(0.0, 0.0, 0.0, 1e-3, -1e-17, 0.06, lr=2.0, friction=0.06,
                                 min_speed=0.0, max_speed=30.0, dt=DT)
    assert 0.0 <= h < TWO_PI
    h = bicycle_step(np.zeros(3), np.zeros(3), np.array([0.0, 1e-300, TWO_PI - 1e-15]),
                     np.full(3, 1e-3), np.array([-1e-17, -1e-17, 1e-14]), np.full(3, 0.06),
                     lr=2.0, friction=0.06, min_speed=0.0, max_speed=30.0, dt=DT)[2]
    assert np.all((0.0 <= h) & (h < TWO_PI))


def test_speed_clips_at_max_and_min():
    car = Car(Point(0, 0), math.pi / 2)
    car.max_speed = 30.0
    car.velocity = Point(0, 29.9)
    car.set_control(0.0, 1.5)
    car.tick(DT)
    assert car.speed == pytest.approx(30.0, abs=1e-12)  # 29.9 + 0.144 clipped to 30
    for _ in range(50):
        car.tick(DT)
        assert car.speed <= 30.0 + 1e-12
    assert car.speed == pytest.approx(30.0, abs=1e-12)
    # Hard braking: speed 0, never negative, and the car does not roll backwards.
    car.set_control(0.0, -2.0)
    last_y = car.center.y
    for _ in range(200):
        car.tick(DT)
        assert car.speed >= 0.0 and car.center.y >= last_y
        last_y = car.center.y
    assert car.speed == 0.0
    # The env's ego: the speed never leaves [0, 30] under full throttle or full brake.
    env = carlo.LanechangeScenario("left")
    env.reset(seed=3)
    env.T = 1000.0
    for k in range(500):
        obs, *_ = env.step([0.0, 1.5 if k < 300 else -2.0])
        assert 0.0 <= obs[1] <= 30.0 + 1e-12
    assert obs[1] == 0.0


def test_friction_stops_a_coasting_car():
    car = Car(Point(0, 0), 0.0)
    car.velocity = Point(1, 0)
    for _ in range(200):
        car.tick(DT)
    # 166 ticks of -0.006 leave 0.004 m/s, the 167th stops the car (clipped at 0):
    # x = 16.6 s * (1 + 0.004) / 2 + (0.004 + 0) * 0.05 = 8.3334.
    assert car.speed == 0.0
    assert car.center.x == pytest.approx(8.3334, abs=1e-9)
    stopped_at = car.center.x
    for _ in range(100):
        car.tick(DT)
    assert car.center.x == stopped_at and car.speed == 0.0


def test_pedestrian_with_no_input_stays_put():
    pedestrian = Pedestrian(Point(3.5, -4.25), math.pi)
    for _ in range(300):
        pedestrian.tick(DT)
    assert (pedestrian.center.x, pedestrian.center.y) == (3.5, -4.25)
    assert pedestrian.heading == math.pi and pedestrian.speed == 0.0
    # A walking pedestrian slows at its friction, 0.2 m/s^2 (lr = its radius).
    pedestrian.velocity = Point(0, 1)
    pedestrian.tick(DT)
    assert pedestrian.speed == pytest.approx(1 - PEDESTRIAN_FRICTION * DT)
    ref = reference_tick(3.5, -4.25, math.pi, 0.0, 1.0, 0.0, 0.0, lr=PEDESTRIAN_LR,
                         friction=PEDESTRIAN_FRICTION)
    np.testing.assert_allclose(car_state(pedestrian), ref, atol=1e-12)


def test_buildings_do_not_move():
    building = RectangleBuilding(Point(5, 5), Point(2, 3))
    building.tick(DT)
    assert (building.center.x, building.center.y, building.heading) == (5.0, 5.0, 0.0)
    world = carlo.World(DT, 20, 20)
    world.add(building)
    world.tick()
    assert building.center.x == 5.0 and world.t == pytest.approx(DT)


# ---- assigning state takes effect at once ------------------------------------------------

def test_assigning_center_heading_velocity_takes_effect_at_once():
    car = Car(Point(0, 0), 0.0)
    wall = RectangleBuilding(Point(10, 0), Point(2, 2))
    assert not car.collidesWith(wall)
    car.center = Point(8.5, 0)  # front edge at 10.5: inside the wall, no rebuild call
    assert car.collidesWith(wall)
    np.testing.assert_allclose(sorted(p.x for p in car.corners), [6.5, 6.5, 10.5, 10.5])
    car.center = Point(6.5, 0)  # front edge at 8.5: clear of the wall (from x = 9)
    assert not car.collidesWith(wall)
    car.heading = math.pi / 2  # now 2 wide along x: clear
    assert not car.collidesWith(wall)
    np.testing.assert_allclose(sorted(p.x for p in car.corners), [5.5, 5.5, 7.5, 7.5], atol=1e-12)
    car.center += Point(2, 0)  # += goes through the setter too
    assert car.center.x == 8.5 and car.collidesWith(wall)
    car.velocity = Point(0, 3)
    assert car.speed == 3.0
    car.tick(DT)
    assert car.center.y == pytest.approx((3 + 3 - 0.006) * DT / 2)
    # In an env, hand-placed states are what the next step starts from.
    env = carlo.IntersectionScenario("straight")
    env.reset(seed=0)
    env.ego.center = Point(42.45, 50.0)
    env.ego.heading = math.pi / 2
    env.ego.velocity = Point(0, 10)
    obs, *_ = env.step([0.0, 0.0])
    ref = reference_tick(42.45, 50.0, math.pi / 2, 0.0, 10.0, 0.0, 0.0, lr=CAR_LR, friction=CAR_FRICTION,
                         max_speed=30.0)
    np.testing.assert_allclose(obs[:4], [ref[0], ref[1], math.hypot(ref[3], ref[4]), ref[2]], atol=1e-12)
