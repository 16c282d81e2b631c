"""The three scenarios (their rules: each env's docstring): starts, episode ends, actions,
goals, attributes, and CARLO-style World code."""
import math
import re

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils import seeding

import carlo
from carlo import Car, Painting, Pedestrian, Point, RectangleBuilding, World

# The course simulator's constants, written here by hand rather than imported.
DT = 0.1
BW = (80 - 2 * 2.0 - 2 * 4.4 - 0.5) / 2  # 33.35
TOP, BOT = 113.35, -6.65
RIGHT_LANE = 42.45
SCENARIOS = {"intersection": carlo.IntersectionScenario, "lanechange": carlo.LanechangeScenario,
             "circularroad": carlo.CircularroadScenario}


def place(env, x, y, heading, speed):
    """Put the ego by hand, CARLO style."""
    env.ego.center = Point(x, y)
    env.ego.heading = heading
    env.ego.velocity = Point(speed * math.cos(heading), speed * math.sin(heading))


def run(env, action, steps=300):
    """Step until the episode ends; returns (number of steps, last step's results)."""
    for k in range(1, steps + 1):
        result = env.step(action)
        if result[2] or result[3]:
            return k, result
    return steps, result


# ---- starts ------------------------------------------------------------------------------

def test_intersection_reset_ranges():
    env = carlo.IntersectionScenario("left")
    for seed in range(400):
        obs, info = env.reset(seed=seed)
        x, y, speed, heading, iy = obs
        assert 30 <= iy < 90 and env.intersection_y == iy
        assert RIGHT_LANE - 0.5 <= x < RIGHT_LANE + 0.5
        assert 0 <= y < iy - 12
        assert heading == pytest.approx(math.pi / 2, abs=1e-15) and 0 <= speed < 5
        assert env.ego.velocity.x == 0 and env.t == 0
        assert not env.collision_exists and not env.target_reached
        assert obs in env.observation_space and info == {}


def test_lanechange_reset_ranges():
    env = carlo.LanechangeScenario("right")
    headings = []
    for seed in range(400):
        obs, _ = env.reset(seed=seed)
        x, speed, heading = obs
        assert 37.35 <= x < 42.65 and 0 <= env.ego.center.y < 12 and 0 <= speed < 10
        assert abs(heading - math.pi / 2) < 0.6  # 0.1 N: six standard deviations
        headings.append(heading)
        assert obs in env.observation_space
    assert np.std(headings) == pytest.approx(0.1, rel=0.15)


def test_circularroad_reset_ranges():
    env = carlo.CircularroadScenario("inner")
    for seed in range(400):
        obs, _ = env.reset(seed=seed)
        r, angle, speed, heading = obs
        dx, dy = env.ego.center.x - 60, env.ego.center.y - 60
        assert 32 <= math.hypot(dx, dy) < 37.3 and 2.5 <= speed < 7.5
        assert angle == pytest.approx(math.atan2(dy, dx))
        assert heading == pytest.approx((angle + math.pi / 2) % (2 * math.pi), abs=1e-9)
        assert r == pytest.approx(math.hypot(dx, dy) - 1, abs=1e-9)  # side of the car, 1 m nearer
        assert obs in env.observation_space and not env.collision_exists


def expected_start(scenario, seed):
    """The course's start draws, by hand from the env's generator, in the course's order."""
    rng = seeding.np_random(seed)[0]
    if scenario == "intersection":
        iy = 30 + 60 * rng.random()
        x = RIGHT_LANE + (rng.random() - 0.5)
        y = rng.random() * (iy - 12)
        speed = 5 * rng.random()
        return [x, y, speed, math.pi / 2, iy]
    if scenario == "lanechange":
        x = 37.35 + 5.3 * rng.random()
        y = 12 * rng.random()
        heading = math.pi / 2 + 0.1 * rng.standard_normal()
        speed = 10 * rng.random()
        return [x, speed, heading], y
    theta = 2 * math.pi * rng.random()
    radius = 30 + 2 + rng.random() * (2 * 4.4 + 0.5 - 4)
    speed = 2.5 + 5 * rng.random()
    return theta, radius, speed


@pytest.mark.parametrize("scenario", list(SCENARIOS))
def test_reset_is_deterministic_and_draws_in_the_spec_order(scenario):
    env = SCENARIOS[scenario]()
    for seed in [0, 1, 7, 12345, 2 ** 31 - 1]:
        obs, _ = env.reset(seed=seed)
        np.testing.assert_array_equal(env.reset(seed=seed)[0], obs)  # same seed, same start
        expected = expected_start(scenario, seed)
        if scenario == "intersection":
            np.testing.assert_allclose(obs, expected, rtol=0, atol=1e-12)
        elif scenario == "lanechange":
            np.testing.assert_allclose(obs, expected[0], rtol=0, atol=1e-12)
            assert env.ego.center.y == pytest.approx(expected[1], abs=1e-12)
        else:
            theta, radius, speed = expected
            np.testing.assert_allclose([env.ego.center.x, env.ego.center.y],
                                       [60 + radius * math.cos(theta), 60 + radius * math.sin(theta)],
                                       rtol=0, atol=1e-12)
            assert obs[2] == pytest.approx(speed, abs=1e-12)
            assert obs[3] == pytest.approx((theta + math.pi / 2) % (2 * math.pi), abs=1e-12)
    starts = {tuple(env.reset(seed=s)[0]) for s in range(20)}
    assert len(starts) == 20
    # Reset without a seed continues the generator, the Gymnasium way.
    first, _ = env.reset(seed=3)
    second, _ = env.reset()
    again = SCENARIOS[scenario]()
    again.reset(seed=3)
    np.testing.assert_array_equal(again.reset()[0], second)
    assert not np.array_equal(first, second)


def test_intersection_course_seed_gives_the_course_start():
    from reference_carlo import CourseIntersection

    course, env = CourseIntersection(0), carlo.IntersectionScenario(0)
    for seed in range(10):
        np.testing.assert_array_equal(env.reset(seed=seed)[0], course.reset(seed=seed))


def test_intersection_layout_follows_the_spec():
    env = carlo.IntersectionScenario()
    env.reset(seed=4)
    iy = env.intersection_y
    buildings = [a for a in env.world.static_agents if isinstance(a, RectangleBuilding)]
    expected = [((80 - BW / 2, 120 - (TOP - iy) / 2), (BW, TOP - iy)),
                ((BW / 2, 120 - (TOP - iy) / 2), (BW, TOP - iy)),
                ((BW / 2, (BOT + iy) / 2), (BW, BOT + iy)),
                ((80 - BW / 2, (BOT + iy) / 2), (BW, BOT + iy))]
    assert len(buildings) == 4
    for building, (center, size) in zip(buildings, expected):
        np.testing.assert_allclose([building.center.x, building.center.y], center, atol=1e-9)
        np.testing.assert_allclose([building.size.x, building.size.y], size, atol=1e-9)
        sidewalks = [a for a in env.world.static_agents if isinstance(a, Painting)
                     and a.center.x == building.center.x and a.center.y == building.center.y]
        assert [(s.size.x, s.size.y) for s in sidewalks] == [pytest.approx((size[0] + 4, size[1] + 4))]
    pedestrians = [a for a in env.world.dynamic_agents if isinstance(a, Pedestrian)]
    np.testing.assert_allclose(sorted((p.center.x, p.center.y) for p in pedestrians),
                               [(BW + 1, BOT + iy + 1), (80 - BW - 1, BOT + iy + 1)], atol=1e-9)
    assert all(not p.collidable for p in env.world.static_agents if isinstance(p, Painting))


# ---- episode ends -------------------------------------------------------------------------

def test_hitting_a_building_ends_the_episode():
    env = carlo.IntersectionScenario("straight")
    env.reset(seed=0)
    iy = env.intersection_y
    # Heading east below the crossing: the bottom-right building starts at x = 80 - BW.
    place(env, RIGHT_LANE, iy - 15, 0.0, 5.0)
    steps, (obs, reward, terminated, truncated, info) = run(env, [0.0, 0.5])
    front = env.ego.center.x + 2
    assert terminated and not truncated and steps < 10
    assert info["collision"] and not info["target_reached"] and not info["is_success"]
    assert info["reached_goal"] == -1 and reward == -200
    assert env.collision_exists and env.world.collision_exists()  # the object API agrees
    assert 80 - BW <= front < 80 - BW + 0.6  # it stopped at the building's face
    # One step earlier the car was clear.
    env2 = carlo.IntersectionScenario("straight")
    env2.reset(seed=0)
    place(env2, RIGHT_LANE, iy - 15, 0.0, 5.0)
    for _ in range(steps - 1):
        assert not env2.step([0.0, 0.5])[2]
    assert env2.ego.center.x + 2 < 80 - BW


def test_hitting_a_pedestrian_ends_the_episode():
    env = carlo.IntersectionScenario("left")
    env.reset(seed=1)
    iy = env.intersection_y
    pedestrian = Point(80 - BW - 1, BOT + iy + 1)
    # Driving north at x = 45, clear of the building face at 46.65, into the pedestrian.
    place(env, 45.0, iy - 12, math.pi / 2, 4.0)
    steps, (obs, reward, terminated, truncated, info) = run(env, [0.0, 0.0])
    assert terminated and info["collision"] and reward == -200 and steps < 20
    assert env.ego.distanceTo(pedestrian) <= 0.5 + 1e-9  # touching the 0.5 m disc
    assert max(c.x for c in env.ego.corners) < 80 - BW  # and not the building
    assert env.world.collision_exists(env.ego)


def test_a_pedestrian_wholly_under_the_car_is_a_collision():
    # The course's edge tests missed this; ours catches containment.
    env = carlo.IntersectionScenario("left")
    env.reset(seed=2)
    iy = env.intersection_y
    place(env, 80 - BW - 1, BOT + iy + 1 - 0.1, math.pi / 2, 0.0)
    assert env.collision_exists
    assert env.step([0.0, 0.0])[2]


@pytest.mark.parametrize("goal, start, heading", [
    ("left", lambda iy: (3.6, iy + 2.45), math.pi),
    ("straight", lambda iy: (RIGHT_LANE, 116.4), math.pi / 2),
    ("right", lambda iy: (76.4, iy - 2.45), 0.0),
])
def test_reaching_each_intersection_target(goal, start, heading):
    index = ["left", "straight", "right"].index(goal)
    for env_goal in (goal, "all"):
        env = carlo.IntersectionScenario(env_goal)
        env.reset(seed=5)
        place(env, *start(env.intersection_y), heading, 3.0)
        assert not env.target_reached  # 1.6 m away
        steps, (obs, reward, terminated, truncated, info) = run(env, [0.0, 0.0])
        assert terminated and not truncated and steps <= 3
        assert info["target_reached"] and info["reached_goal"] == index and info["is_success"]
        assert not info["collision"] and env.target_reached and -0.01 < reward < 0
    # Another goal's target does not end the episode.
    other = ["straight", "left", "left"][index]
    env = carlo.IntersectionScenario(other)
    env.reset(seed=5)
    place(env, *start(env.intersection_y), heading, 3.0)
    for _ in range(3):
        obs, reward, terminated, truncated, info = env.step([0.0, 0.0])
        assert not terminated and not info["target_reached"] and info["reached_goal"] == -1


def test_driving_straight_reaches_the_straight_target():
    env = carlo.IntersectionScenario("straight")
    for seed in range(3):
        env.reset(seed=seed)
        steps, (obs, reward, terminated, truncated, info) = run(env, [0.0, 1.0], steps=200)
        assert terminated and info["reached_goal"] == 1 and info["is_success"]
        assert obs[1] > 116  # the car's front is within 1 m of (42.45, 120)
        assert env.ego.distanceTo(Point(RIGHT_LANE, 120)) < 1


@pytest.mark.parametrize("goal, lane_x", [("left", 37.55), ("right", 42.45)])
def test_reaching_each_lanechange_target_and_its_buildings(goal, lane_x):
    env = carlo.LanechangeScenario(goal)
    env.reset(seed=0)
    place(env, lane_x, 116.4, math.pi / 2, 3.0)
    _, (obs, _, terminated, _, info) = run(env, [0.0, 0.0])
    assert terminated and info["is_success"] and info["reached_goal"] == ["left", "right"].index(goal)
    env.reset(seed=0)
    place(env, lane_x, 50, math.pi / 2 + (0.5 if goal == "left" else -0.5), 8.0)
    _, (obs, reward, terminated, _, info) = run(env, [0.0, 0.0])
    assert terminated and info["collision"] and reward == -200
    assert 33.35 - 2.3 < obs[0] < 33.35 + 2.3 if goal == "left" else 46.65 - 2.3 < obs[0] < 46.65 + 2.3


def circling_steering(radius):
    """Steering that holds a car's centre on a circle of `radius`: sin(beta) = lr / R."""
    return math.atan(2 * math.tan(math.asin(2.0 / radius)))


def test_circularroad_lane_success_and_collisions():
    # The car's inner side on r = 32.2 (the inner lane), held there for the whole episode.
    for goal, success in (("inner", True), ("outer", False), ("all", True)):
        env = carlo.CircularroadScenario(goal)
        env.reset(seed=0)
        place(env, 60 + 33.2, 60, math.pi / 2, 5.0)
        steps, (obs, reward, terminated, truncated, info) = run(env, [circling_steering(33.2), 0.06])
        assert steps == 200 and truncated and not terminated
        assert abs(obs[0] - 32.2) < 0.5 and info["is_success"] is success
    # Into the central building, and into the outer ring.
    for heading in (math.pi, 0.0):
        env = carlo.CircularroadScenario("inner")
        env.reset(seed=0)
        place(env, 60 + 33.2, 60, heading, 5.0)
        steps, (obs, reward, terminated, truncated, info) = run(env, [0.0, 0.0])
        assert terminated and info["collision"] and not info["is_success"] and steps < 12
        farthest = max(math.hypot(c.x - 60, c.y - 60) for c in env.ego.corners)
        if heading == math.pi:  # r, to the nearest point of the car, reached the disc's 30
            assert 30 - 0.6 < obs[0] <= 30
        else:  # the farthest corner reached the ring's 39.3
            assert 39.3 <= farthest < 39.3 + 0.6


@pytest.mark.parametrize("scenario", list(SCENARIOS))
def test_time_out_at_exactly_step_200(scenario):
    env = SCENARIOS[scenario]()
    assert env.T == 200 * DT - DT / 2
    env.reset(seed=0)
    # Braking to a stop in the lane (intersection, lanechange) or circling (circularroad).
    action = [circling_steering(33.2), 0.06] if scenario == "circularroad" else [0.0, -2.0]
    if scenario == "circularroad":
        place(env, 60 + 33.2, 60, math.pi / 2, 5.0)
    for k in range(1, 200):
        obs, reward, terminated, truncated, info = env.step(action)
        assert not terminated and not truncated, k
    obs, reward, terminated, truncated, info = env.step(action)
    assert truncated and not terminated and env.t == pytest.approx(20.0)


def test_time_limit_is_settable():
    env = carlo.IntersectionScenario(T=5 - DT / 2)
    env.reset(seed=0)
    assert run(env, [0.0, -2.0])[0] == 50
    env.T = 10 - DT / 2
    env.reset(seed=0)
    assert run(env, [0.0, -2.0])[0] == 100
    env = gym.make("lanechangeScenario-v0", T=3 - DT / 2).unwrapped
    env.reset(seed=0)
    assert env.T == pytest.approx(2.95) and run(env, [0.0, -2.0])[0] == 30
    env.T = math.inf
    assert not np.isfinite(env.observation_space.high[0])  # honest: no time limit, no box
    for bad in (0, -1.0, math.nan, "soon", None):
        with pytest.raises(ValueError, match="time limit T="):
            env.T = bad


# ---- actions -----------------------------------------------------------------------------

@pytest.mark.parametrize("action, shown", [
    ([math.nan, 0.0], "nan"), ([0.0, math.inf], "inf"), ([-math.inf, 1.0], "-inf"),
    ([0.1, 0.2, 0.3], "(3,)"), ([[0.1], [0.2]], "(2, 1)"), (0.5, "()"), ("left", "'left'"),
])
def test_bad_actions_raise_value_error_naming_the_value(action, shown):
    env = carlo.IntersectionScenario()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=re.escape(shown)):
        env.step(action)


def test_out_of_range_actions_are_clipped():
    clipped, raw = carlo.IntersectionScenario(), carlo.IntersectionScenario()
    clipped.reset(seed=3)
    raw.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(30):
        action = rng.uniform([-3, -6], [3, 6])
        expected = clipped.step(np.clip(action, [-0.5, -2.0], [0.5, 1.5]))
        got = raw.step(action)
        np.testing.assert_array_equal(got[0], expected[0])
        assert got[1:] == expected[1:]
        assert (raw.ego.inputSteering, raw.ego.inputAcceleration) == tuple(np.clip(action, [-0.5, -2.0], [0.5, 1.5]))
        if got[2]:
            break
    obs, *_ = raw.step(np.array([10.0, 10.0], dtype=np.float32))  # float32 accepted
    assert raw.ego.inputSteering == 0.5 and raw.ego.inputAcceleration == 1.5


# ---- goals and attributes -----------------------------------------------------------------

def test_goal_names_and_indices():
    for cls, names in ((carlo.IntersectionScenario, ["left", "straight", "right"]),
                       (carlo.LanechangeScenario, ["left", "right"]),
                       (carlo.CircularroadScenario, ["inner", "outer"])):
        assert list(cls.goals) == names
        for index, name in enumerate(names + ["all"]):
            assert cls(name).goal == index == cls(index).goal == cls(np.int64(index)).goal
            assert cls(name).active_goal == index
        for bad in ("up", len(names) + 1, -1, True, 1.0, None):
            with pytest.raises(ValueError) as err:
                cls(bad)
            message = str(err.value)
            assert repr(bad) in message and all(name in message for name in names + ["all"])


def test_intersection_attributes():
    env = carlo.IntersectionScenario("right")
    obs, _ = env.reset(seed=8)
    iy = env.intersection_y
    assert iy == obs[4] and env.dt == DT
    assert isinstance(env.ego, Car) and isinstance(env.world, World) and env.ego in env.world.dynamic_agents
    assert env.goals == ("left", "straight", "right")
    # Approaching: BOT + iy - 5 < y < 120 - (TOP - iy) - 2 - 4.4, BW < x < 80 - BW.
    y_min, y_max = BOT + iy - 5, 120 - (TOP - iy) - 2.0 - 4.4
    for (x, y), inside in [((RIGHT_LANE, y_min + 0.01), True), ((RIGHT_LANE, y_min - 0.01), False),
                           ((RIGHT_LANE, y_max - 0.01), True), ((RIGHT_LANE, y_max + 0.01), False),
                           ((BW + 0.01, iy), True), ((BW - 0.01, iy), False),
                           ((80 - BW - 0.01, iy), True), ((80 - BW + 0.01, iy), False)]:
        place(env, x, y, math.pi / 2, 0.0)
        assert env.ego_approaching_intersection is inside, (x, y)
    # collision_exists and target_reached follow hand-placed states at once.
    place(env, RIGHT_LANE, iy - 20, math.pi / 2, 0.0)
    assert not env.collision_exists and not env.target_reached
    place(env, 80 - BW + 0.5, iy - 20, math.pi / 2, 0.0)
    assert env.collision_exists
    place(env, 79.0, iy - 2.45, 0.0, 0.0)
    assert env.target_reached and not env.collision_exists


def test_carlo_style_world_code():
    """A CARLO script written against the course's names runs unchanged."""
    world = World(0.1, 120, 120, ppm=6)
    world.add(Painting(Point(60, 60), Point(10, 120), "gray80"))  # a road: decoration only
    world.add(RectangleBuilding(Point(60, 105), Point(120, 10)))  # a wall from y = 100
    car = Car(Point(60, 20), math.pi / 2)
    car.velocity = Point(0, 5)
    world.add(car)
    walker = Pedestrian(Point(30, 60), 0.0)
    world.add(walker)
    car.set_control(0.0, 0.5)
    walker.set_control(0.0, 0.3)
    assert not world.collision_exists()
    ticks = 0
    while not world.collision_exists() and ticks < 500:
        world.tick()
        ticks += 1
    assert world.t == pytest.approx(ticks * 0.1)
    assert 100 <= car.center.y + 2 < 101  # stopped at the wall's face
    assert world.collision_exists(car) and not world.collision_exists(walker)
    assert walker.center.x > 30 and walker.speed > 0  # 0.3 - 0.2 friction: it walks
    car2 = carlo.Car(carlo.Point(walker.center.x, walker.center.y + 0.5), 0.0)  # over the walker
    world.add(car2)
    assert world.collision_exists(car2) and world.collision_exists(walker)
