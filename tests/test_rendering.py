"""Drawing: frames in the course's look, the car where it is, text, GIFs, no-display errors."""
import os
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

import carlo
from carlo.geometry import Point
from carlo.rendering import (NoDisplayError, WorldRenderer, display_available, save_animation,
                             x11_color)

PPM = 5
RED = (255, 0, 0)
BUILDING, SIDEWALK, ROAD = (0x42,) * 3, (0xa3,) * 3, (0xcc,) * 3


def rgb_env(name="intersection", seed=3, goal=0):
    env = carlo.SCENARIOS[name](goal, render_mode="rgb_array")
    env.reset(seed=seed)
    return env


def red_mask(frame):
    return np.all(frame == RED, axis=2)


def pixel(frame, x, y):
    """The colour at world point (x, y): 5 px per metre, y up."""
    return tuple(int(v) for v in frame[int(frame.shape[0] - y * PPM), int(x * PPM)])


@pytest.mark.parametrize("name, shape", [("intersection", (600, 400, 3)),
                                         ("lanechange", (600, 400, 3)),
                                         ("circularroad", (600, 600, 3))])
def test_frame_is_uint8_at_five_pixels_per_metre(name, shape):
    frame = rgb_env(name).render()
    assert frame.shape == shape and frame.dtype == np.uint8


def test_car_red_pixels_lie_where_the_car_is():
    env = rgb_env()
    for step in range(15):
        env.step([0.3 if step < 8 else 0.0, 1.5])
    frame = env.render()
    rows, cols = np.nonzero(red_mask(frame))
    assert len(rows) > 100  # a 4 x 2 m car is 20 x 10 px
    expected_col = env.ego.center.x * PPM
    expected_row = frame.shape[0] - env.ego.center.y * PPM  # y up in the world, down in images
    assert abs(cols.mean() - expected_col) < 1.0
    assert abs(rows.mean() - expected_row) < 1.0
    corners = np.array([[c.x * PPM, frame.shape[0] - c.y * PPM] for c in env.ego.corners])
    assert cols.min() >= corners[:, 0].min() - 1 and cols.max() <= corners[:, 0].max() + 1
    assert rows.min() >= corners[:, 1].min() - 1 and rows.max() <= corners[:, 1].max() + 1


def test_car_drawn_along_its_heading_and_moved_without_a_trail():
    env = rgb_env()
    env.ego.center = Point(42.45, 10.0)
    env.ego.heading = 0.0  # length along x: 20 px wide, 10 px high
    frame = env.render()
    rows, cols = np.nonzero(red_mask(frame))
    assert cols.max() - cols.min() + 1 == pytest.approx(20, abs=1)
    assert rows.max() - rows.min() + 1 == pytest.approx(10, abs=1)
    env.ego.heading = np.pi / 2
    env.ego.center = Point(42.45, 20.0)
    frame = env.render()
    rows, cols = np.nonzero(red_mask(frame))
    assert cols.max() - cols.min() + 1 == pytest.approx(10, abs=1)
    assert rows.max() - rows.min() + 1 == pytest.approx(20, abs=1)
    assert pixel(frame, 42.45, 10.0) == ROAD  # the old place is road again


def test_course_colours_and_drawing_order():
    env = rgb_env()
    frame = env.render()
    iy = env.intersection_y
    assert pixel(frame, 10.0, iy - 20.0) == BUILDING  # building drawn over its sidewalk
    bottom_left_building_top = iy - 6.65
    assert pixel(frame, 10.0, bottom_left_building_top + 1.0) == SIDEWALK
    assert pixel(frame, 38.0, 5.0) == ROAD  # background gray80 is the road
    assert tuple(frame[0, 0]) == BUILDING
    marker = env.world.static_agents[-1]  # a white lane marker
    assert pixel(frame, marker.center.x, marker.center.y) == (255, 255, 255)
    for pedestrian in env.world.dynamic_agents[:2]:
        assert pixel(frame, pedestrian.center.x, pedestrian.center.y) == (0xcd, 0x81, 0x62)


def test_ring_building_is_an_annulus():
    frame = rgb_env("circularroad").render()
    assert pixel(frame, 60.0, 60.0) == BUILDING  # the central circle
    assert pixel(frame, 60.0 + 36.0, 60.0 + 0.3) in (ROAD, (255, 255, 255), RED)  # the road
    assert pixel(frame, 2.0, 2.0) == BUILDING  # the ring, out to the corners


def test_new_episode_redraws_the_static_map():
    env = rgb_env(seed=3)
    first_iy = env.intersection_y
    before = env.render()
    env.reset(seed=4)
    assert abs(env.intersection_y - first_iy) > 10
    after = env.render()
    old_lane, new_lane = first_iy + 2.45, env.intersection_y + 2.45  # the west road's north lane
    assert pixel(before, 10.0, old_lane) == ROAD and pixel(before, 10.0, new_lane) == BUILDING
    assert pixel(after, 10.0, new_lane) == ROAD and pixel(after, 10.0, old_lane) == BUILDING


def test_text_overlay_changes_top_left_pixels_and_can_be_removed():
    env = rgb_env()
    plain = env.render()
    env.write("Inferred Intent: Going left (0.87)")
    written = env.render()
    changed = np.any(written != plain, axis=2)
    rows, cols = np.nonzero(changed)
    assert changed.sum() > 200
    assert rows.max() < 60 and cols.min() < 20  # a line of text at the top left
    env.write(None)
    np.testing.assert_array_equal(env.render(), plain)


def test_renderer_on_a_plain_carlo_world():
    world = carlo.World(0.1, width=20, height=10, ppm=5)
    world.add(carlo.Painting(Point(10, 5), Point(20, 1), "ghost white"))
    car = carlo.Car(Point(5, 5), 0.0)
    world.add(car)
    renderer = WorldRenderer(world, mode="rgb_array")
    frame = renderer.frame()
    assert frame.shape == (50, 100, 3)
    assert tuple(frame[25, 90]) == (0xf8, 0xf8, 0xff)  # ghost white
    car.center = Point(15, 5)
    assert red_mask(renderer.frame())[:, 70:].any() and not red_mask(renderer.frame())[:, :50].any()
    renderer.close()


def test_x11_colour_names():
    assert x11_color("gray26") == "#424242" and x11_color("gray64") == "#a3a3a3"
    assert x11_color("gray80") == "#cccccc" and x11_color("LightSalmon3") == "#cd8162"
    assert x11_color("ghost white") == "ghostwhite" and x11_color("green") == "#00ff00"
    with pytest.raises(ValueError, match="'no such colour'"):
        x11_color("no such colour")


def test_save_animation_writes_a_gif(tmp_path):
    env = rgb_env()
    frames = [env.render()]
    for _ in range(5):
        env.step([0.0, 1.5])
        frames.append(env.render())
    path = tmp_path / "episode.gif"
    assert save_animation(frames, str(path), fps=20) == str(path)
    with Image.open(path) as gif:
        assert gif.format == "GIF" and gif.size == (400, 600)
        assert gif.n_frames == 6
        assert gif.info["duration"] == 50
        gif.seek(5)
        last = np.asarray(gif.convert("RGB"))
    assert abs(np.nonzero(red_mask(last))[0].mean() - np.nonzero(red_mask(frames[-1]))[0].mean()) < 1
    assert sorted(os.listdir(tmp_path)) == ["episode.gif"]  # no temporary file left


def test_save_animation_rejects_bad_frames_and_writes_nothing(tmp_path):
    frame = np.zeros((60, 40, 3), np.uint8)
    with pytest.raises(ValueError, match="no frames"):
        save_animation([], str(tmp_path / "a.gif"))
    with pytest.raises(ValueError, match="frame 1"):
        save_animation([frame, np.zeros((40, 40, 3), np.uint8)], str(tmp_path / "a.gif"))
    with pytest.raises(ValueError, match=r"\.gif"):
        save_animation([frame], str(tmp_path / "a.png"))
    assert os.listdir(tmp_path) == []


@pytest.fixture
def no_display(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")


def test_human_mode_without_display_is_a_one_line_error(no_display):
    assert not display_available()
    env = carlo.IntersectionScenario(0)
    env.reset(seed=0)
    with pytest.raises(NoDisplayError) as caught:
        WorldRenderer(env.world, mode="human")
    message = str(caught.value)
    assert "\n" not in message and "DISPLAY" in message and "xvfb-run" in message
    human = carlo.IntersectionScenario(0, render_mode="human")
    with pytest.raises(NoDisplayError):
        human.reset(seed=0)


def test_bad_render_mode_names_the_choices():
    env = carlo.IntersectionScenario(0)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="'window'.*human, rgb_array"):
        WorldRenderer(env.world, mode="window")


def test_frames_need_neither_pyplot_nor_tensorflow():
    code = ("import sys, carlo, carlo.rendering, carlo.keyboard\n"
            "assert 'matplotlib' not in sys.modules, 'import carlo loaded matplotlib'\n"
            "env = carlo.IntersectionScenario(0, render_mode='rgb_array'); env.reset(seed=0)\n"
            "assert env.render().shape == (600, 400, 3)\n"
            "for name in ('matplotlib.pyplot', 'tkinter', 'tensorflow'):\n"
            "    assert name not in sys.modules, name\n")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            env=env, timeout=60)
    assert result.returncode == 0, result.stderr
