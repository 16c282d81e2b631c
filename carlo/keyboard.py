"""Driving with the arrow keys, on matplotlib key events, as the course's scripts did.

`KeyboardController` gives steering and throttle as the course's controller did: a held
arrow sets its control to the limit, releasing it sets that control back to 0.
`GoalController` lets the arrows choose a goal (CoIL's high-level command). Both work on
any matplotlib Figure, so tests can drive them with synthesized KeyEvents. The window
and its key bindings come from carlo.rendering, which knows nothing of the controllers.

`DriverWait` holds a keyboard drive until the driver is there: the world is not stepped
before an arrow key is pressed anew (a key held from the drive before, auto-repeat and all,
does not count), so a drive's clock starts with the driver's first key. It writes what the
keys do in the window and for the terminal, and during a drive which drive runs and the
time it has left.
"""
from __future__ import annotations

import math
import time

from .rendering import ARROW_KEYS, WorldRenderer, base_key, reserve_keys_for_driving
from .scenarios.base import KEYBOARD_THROTTLE_LIMIT


# A held key's auto-repeat comes as a release and a press at one instant (X gives both the
# same time); a person's release and press of a key are tens of milliseconds apart.
AUTO_REPEAT_GAP = 0.002  # s


def event_time(event) -> float:
    """When a key event happened, in seconds: the window system's time where it gives one
    (Tk, GTK), else the time it is handled."""
    stamp = getattr(event.guiEvent, "time", None)
    return stamp / 1000 if isinstance(stamp, int) else time.perf_counter()


class _FigureKeys:
    """Connects a controller to a figure's key and close events; a press that is a held
    key's auto-repeat (it comes at the instant of that key's release) is passed on with
    `repeat` True."""

    def __init__(self, figure):
        self.figure = figure
        self.closed = False
        self._released_at = {}
        reserve_keys_for_driving(figure)
        canvas = figure.canvas
        self._connections = [canvas.mpl_connect("key_press_event", self._on_press),
                             canvas.mpl_connect("key_release_event", self._on_release),
                             canvas.mpl_connect("close_event", self._on_close)]

    def _on_press(self, event):
        key = base_key(event.key)
        released = self._released_at.pop(key, None)
        self.key_pressed(key, repeat=released is not None
                         and event_time(event) - released <= AUTO_REPEAT_GAP)

    def _on_release(self, event):
        key = base_key(event.key)
        self._released_at[key] = event_time(event)
        self.key_released(key)

    def _on_close(self, event):
        self.closed = True

    def key_pressed(self, key: str | None, repeat: bool = False):
        pass

    def key_released(self, key: str | None):
        pass

    def disconnect(self):
        """Stop listening to the figure."""
        for connection in self._connections:
            self.figure.canvas.mpl_disconnect(connection)
        self._connections = []


class KeyboardController(_FigureKeys):
    """Steering and throttle from the arrow keys, as the course's KeyboardController.

    Up: throttle = +throttle_limit; Down: throttle = -throttle_limit; Left: steering =
    +steering_limit; Right: steering = -steering_limit. Releasing Up or Down sets the
    throttle to 0, releasing Left or Right the steering. `closed` turns True when the
    window is closed. `started` turns True at the first arrow key pressed anew after
    `arm()` (a key held then, or its auto-repeat, does not count unless `arm` is told it
    does); it starts True.
    """

    def __init__(self, figure, steering_limit: float,
                 throttle_limit: float = KEYBOARD_THROTTLE_LIMIT):
        if not steering_limit > 0 or not throttle_limit > 0:
            raise ValueError(f"limits must be positive, got steering_limit={steering_limit!r}, "
                             f"throttle_limit={throttle_limit!r}")
        self.steering_limit, self.throttle_limit = float(steering_limit), float(throttle_limit)
        self._steering = 0.0
        self._throttle = 0.0
        self._held = set()
        self._pressed_anew, self._held_counts = True, False
        super().__init__(figure)

    def arm(self, held_counts: bool = False):
        """Wait for the driver: `started` is False until an arrow key is pressed anew, so a
        key held through the end of a drive does not start the next one unseen. With
        `held_counts` (the first drive, which no drive's end comes before) an arrow held
        then, or from then on, starts it (its first press may have gone to another window,
        and only its auto-repeat come to this one)."""
        self._pressed_anew, self._held_counts = False, held_counts

    @property
    def started(self) -> bool:
        return self._pressed_anew or (self._held_counts and bool(self._held))

    @property
    def steering(self) -> float:
        return self._steering

    @property
    def throttle(self) -> float:
        return self._throttle

    def key_pressed(self, key, repeat=False):
        if key in ARROW_KEYS:
            # A press of a key already down is its auto-repeat where no release comes between.
            self._pressed_anew |= not repeat and key not in self._held
            self._held.add(key)
        if key == "up":
            self._throttle = self.throttle_limit
        elif key == "down":
            self._throttle = -self.throttle_limit
        elif key == "left":
            self._steering = self.steering_limit
        elif key == "right":
            self._steering = -self.steering_limit

    def key_released(self, key):
        self._held.discard(key)
        if key in ("up", "down"):
            self._throttle = 0.0
        elif key in ("left", "right"):
            self._steering = 0.0


class GoalController(_FigureKeys):
    """A goal index from the arrow keys (CoIL's command): Left 0, Up 1, Right 2, Down 3,
    clipped to the last goal, `num_goals - 1`. Starts at 0 and holds until changed."""

    KEY_GOALS = {"left": 0, "up": 1, "right": 2, "down": 3}

    def __init__(self, figure, num_goals: int):
        if int(num_goals) != num_goals or num_goals < 1:
            raise ValueError(f"num_goals must be a positive integer, got {num_goals!r}")
        self.num_goals = int(num_goals)
        self._goal = 0
        super().__init__(figure)

    @property
    def goal(self) -> int:
        return self._goal

    def key_pressed(self, key, repeat=False):
        if key in self.KEY_GOALS:
            self._goal = min(self.KEY_GOALS[key], self.num_goals - 1)

    @classmethod
    def keys_text(cls, goal_names) -> str:
        """Which arrow commands which goal: 'Left: left, Up: straight, Right/Down: right'."""
        keys = {}
        for key, index in cls.KEY_GOALS.items():
            keys.setdefault(goal_names[min(index, len(goal_names) - 1)], []).append(key.capitalize())
        return ", ".join(f"{'/'.join(pressed)}: {goal}" for goal, pressed in keys.items())


def open_driving_window(env, title: str, fps: float):
    """A window on `env`'s world (reset it first) driven by the arrow keys at the
    scenario's keyboard limits: (renderer, KeyboardController). Raises
    `carlo.rendering.NoDisplayError` where no window can be opened."""
    renderer = WorldRenderer(env.world, mode="human", fps=fps, title=title)
    return renderer, KeyboardController(renderer.figure, env.keyboard_steering_limit)


# ---- waiting for the driver --------------------------------------------------------------
def keys_text(throttle_keys: bool = True) -> str:
    """What the keys do, in a sentence: with `throttle_keys` False the arrows only steer."""
    if throttle_keys:
        return "Up accelerates, Down brakes, Left and Right steer"
    return "Left and Right steer (the scripted driver gives the throttle)"


class DriverWait:
    """The pause before each keyboard drive, and what the window says around it.

    `wait(drive)` shows which keys do what in the window and draws it, without stepping
    the world, until the driver presses an arrow key anew (a key still held from the drive
    before does not start the next; one held before the first starts it). While drive `drive` runs, `show(text)` writes which
    drive it is and the time `env` has left, above the script's own `text`.
    `introduction()` is the same for the terminal, with the number of drives;
    `remaining(drive)` the line after a drive ends. `episodes` 0 means drives until the
    window is closed.
    """

    def __init__(self, env, renderer, keyboard: KeyboardController, episodes: int,
                 throttle_keys: bool = True):
        self.env, self.renderer, self.keyboard = env, renderer, keyboard
        self.episodes, self.throttle_keys = int(episodes), throttle_keys
        self.drive = 0

    def introduction(self) -> str:
        if self.episodes:
            count = (f"{self.episodes} drive{'s' if self.episodes != 1 else ''} follow"
                     f"{'s' if self.episodes == 1 else ''} (--episodes sets how many)")
        else:
            count = "Drives follow one another until you quit (--episodes N stops after N)"
        return (f"Keys: {keys_text(self.throttle_keys)}; q (or closing the window) quits.\n"
                f"{count}; each starts when you press an arrow key in the window, and the car "
                "stands still until then.")

    def _drive_name(self, drive: int) -> str:
        return f"Drive {drive}{f' of {self.episodes}' if self.episodes else ''}"

    def window_text(self, drive: int, note: str | None = None) -> str:
        keys = (["Up: accelerate   Down: brake", "Left, Right: steer   q: quit"] if self.throttle_keys
                else ["Left, Right: steer (the throttle is automatic)", "q: quit"])
        return "\n".join(([note] if note else [])
                         + [f"{self._drive_name(drive)}: press an arrow key to start"] + keys)

    def drive_text(self, text: str | None = None) -> str:
        """'Drive 2 of 3: 12.5 s left', then `text`'s lines. The time is simulated: the
        steps still to come before env's time limit, times dt (the limit lies mid-step: T =
        19.95 s gives 200 steps, 20 s)."""
        env = self.env
        if math.isinf(env.T):
            clock = "no time limit"
        else:
            steps = math.ceil(round((env.T - env.t) / env.dt, 6))  # round: t's float error
            clock = f"{max(steps, 0) * env.dt:.1f} s left"
        return "\n".join([f"{self._drive_name(self.drive)}: {clock}"] + ([text] if text else []))

    def show(self, text: str | None = None):
        """Write in the window which drive runs and its time left, above `text`."""
        self.renderer.write(self.drive_text(text))

    def wait(self, drive: int, note: str | None = None) -> bool:
        """Hold the car still until the driver presses an arrow key anew; False if the
        window was closed first. `note` (the last drive's outcome) is shown above the keys;
        once the drive starts, the window says which drive runs and its time left."""
        self.drive = drive
        self.keyboard.arm(held_counts=drive == 1)  # a key held since the window opened
        self.renderer.write(self.window_text(drive, note))
        if not self.renderer.draw():
            return False
        while not self.keyboard.started:  # the car stands still: nothing to draw anew
            if not self.renderer.idle():
                return False
        self.show()
        return not (self.keyboard.closed or self.renderer.closed)

    def remaining(self, drive: int) -> str:
        """The line after drive `drive` (1-based) has ended: how many drives remain."""
        if not self.episodes:
            return "Next drive: press an arrow key in the window (q quits)."
        left = self.episodes - drive
        if left <= 0:
            return ("That was the only drive." if self.episodes == 1 else
                    f"That was the last of {self.episodes} drives.")
        return (f"{left} drive{'s' if left != 1 else ''} to go: press an arrow key in the window "
                "to start the next.")
