"""Keyboard and goal controllers, driven by synthesized matplotlib key events."""
import pytest
from matplotlib import backend_bases
from matplotlib.backend_bases import CloseEvent, FigureManagerBase, KeyEvent
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

import carlo
from carlo.keyboard import GoalController, KeyboardController, reserve_keys_for_driving

STEERING_LIMITS = {"intersection": 0.5, "lanechange": 0.15, "circularroad": 0.15}


def agg_figure(with_manager=False):
    figure = Figure(figsize=(4, 6), dpi=100)
    canvas = FigureCanvasAgg(figure)
    if with_manager:  # what a window has: matplotlib's default key bindings
        FigureManagerBase(canvas, 1)
    figure.add_axes((0, 0, 1, 1))
    return figure


def send(figure, kind, key):
    canvas = figure.canvas
    event = KeyEvent(f"key_{kind}_event", canvas, key, x=200, y=300)
    canvas.callbacks.process(f"key_{kind}_event", event)


def press(figure, key):
    send(figure, "press", key)


def release(figure, key):
    send(figure, "release", key)


def test_scenarios_declare_the_course_steering_limits():
    assert {name: cls.keyboard_steering_limit for name, cls in carlo.SCENARIOS.items()} \
        == STEERING_LIMITS


@pytest.mark.parametrize("scenario", sorted(STEERING_LIMITS))
def test_arrows_set_steering_and_throttle_as_the_course(scenario):
    limit = carlo.SCENARIOS[scenario].keyboard_steering_limit
    figure = agg_figure()
    controller = KeyboardController(figure, limit)
    assert (controller.steering, controller.throttle) == (0.0, 0.0)
    press(figure, "up")
    assert (controller.steering, controller.throttle) == (0.0, 1.5)
    press(figure, "left")  # steering and throttle are independent
    assert (controller.steering, controller.throttle) == (limit, 1.5)
    release(figure, "up")
    assert (controller.steering, controller.throttle) == (limit, 0.0)
    press(figure, "right")
    assert controller.steering == -limit
    release(figure, "right")
    assert controller.steering == 0.0
    press(figure, "down")
    assert controller.throttle == -1.5
    release(figure, "down")
    assert controller.throttle == 0.0


def test_a_release_zeroes_its_control_even_if_the_opposite_key_was_last():
    figure = agg_figure()
    controller = KeyboardController(figure, 0.5)
    press(figure, "up")
    press(figure, "down")
    release(figure, "up")  # the course: any Up/Down release sets the throttle to 0
    assert controller.throttle == 0.0
    press(figure, "left")
    release(figure, "right")
    assert controller.steering == 0.0


def test_modifiers_and_other_keys():
    figure = agg_figure()
    controller = KeyboardController(figure, 0.15, throttle_limit=1.0)
    press(figure, "shift+up")
    assert controller.throttle == 1.0
    press(figure, "a")
    press(figure, None)
    release(figure, "b")
    assert (controller.steering, controller.throttle) == (0.0, 1.0)


def test_keyboard_controller_rejects_bad_limits():
    with pytest.raises(ValueError, match="steering_limit=0"):
        KeyboardController(agg_figure(), 0)


@pytest.mark.parametrize("num_goals, expected", [
    (3, {"left": 0, "up": 1, "right": 2, "down": 2}),
    (2, {"left": 0, "up": 1, "right": 1, "down": 1}),
    (4, {"left": 0, "up": 1, "right": 2, "down": 3}),
])
def test_goal_controller_maps_arrows_and_clips_to_the_last_goal(num_goals, expected):
    figure = agg_figure()
    controller = GoalController(figure, num_goals)
    assert controller.goal == 0
    for key, goal in expected.items():
        press(figure, key)
        release(figure, key)  # the goal holds after the key is let go
        assert controller.goal == goal, key
    press(figure, "x")
    assert controller.goal == expected["down"]


def test_goal_controller_rejects_a_bad_goal_count():
    with pytest.raises(ValueError, match="num_goals"):
        GoalController(agg_figure(), 0)


def test_two_controllers_share_a_figure_and_see_it_close():
    figure = agg_figure()
    keyboard, goals = KeyboardController(figure, 0.5), GoalController(figure, 3)
    press(figure, "right")
    assert keyboard.steering == -0.5 and goals.goal == 2
    assert not keyboard.closed and not goals.closed
    figure.canvas.callbacks.process("close_event", CloseEvent("close_event", figure.canvas))
    assert keyboard.closed and goals.closed
    keyboard.disconnect()
    press(figure, "left")
    assert keyboard.steering == -0.5 and goals.goal == 0


def test_arrows_do_not_reach_matplotlib_default_bindings(monkeypatch):
    handled = []
    monkeypatch.setattr(backend_bases, "key_press_handler",
                        lambda event, *args, **kwargs: handled.append(event.key))
    plain = agg_figure(with_manager=True)
    # The default handler was bound when the manager was made; rebind it to the spy.
    plain.canvas.mpl_disconnect(plain.canvas.manager.key_press_handler_id)
    plain.canvas.mpl_connect("key_press_event", lambda e: backend_bases.key_press_handler(e))
    press(plain, "left")
    assert handled == ["left"]  # control: an ordinary figure pans back on Left

    handled.clear()
    figure = agg_figure(with_manager=True)
    controller = KeyboardController(figure, 0.5)
    reserve_keys_for_driving(figure)  # twice is harmless
    for key in ("left", "right", "up", "down", "l", "k", "g", "q"):
        press(figure, key)
    assert handled == ["q"]  # only quit (and full screen) still act on a driving window
    assert controller.steering == -0.5 and controller.throttle == -1.5
