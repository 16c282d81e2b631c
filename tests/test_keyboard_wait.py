"""Keyboard drives wait for the driver (play.py, intent_inference.py, shared_autonomy.py):
the car stands still, with the keys written in the window and the terminal, until an arrow
key is pressed anew (one held through the end of the drive before, auto-repeating, does not
count); a drive never started is not counted; while a drive runs the window names it and
its time left; closing the window while waiting ends the script cleanly.

Headless, a stand-in window (Agg frames, keys pressed at a chosen frame) runs each script
in-process and counts env.step calls; under Xvfb each script is opened, left alone for
10 s, then driven by a held Up: its one drive is counted, and it is the drive a held Up
gives from the start (computed here without a window).
"""
import contextlib
import functools
import os
import re
import subprocess
import sys
import time

import numpy as np
import pytest

import carlo
from carlo.keyboard import KeyboardController
from carlo.rendering import WorldRenderer
from carlo.scenarios.base import KEYBOARD_THROTTLE_LIMIT
from conftest import ROOT, focus_window, headless_env, wait_for_line, xdotool, xvfb_server

HELD_UP = np.array([0.0, KEYBOARD_THROTTLE_LIMIT])  # Up held, no steering key
PLAY_SEED = 4  # a held Up reaches the straight target from this start
KEYS_LINE = r"Keys: .* q \(or closing the window\) quits\."


# ---- what a held Up gives, without a window ---------------------------------------------
def held_up_rows(seed: int) -> np.ndarray:
    """play.py --record's rows of a drive that holds Up from its first step."""
    env = carlo.SCENARIOS["intersection"]("all")
    obs, _ = env.reset(seed=seed)
    rows, done = [], False
    while not done:
        rows.append(np.concatenate([obs, HELD_UP]))
        obs, _, terminated, truncated, _ = env.step(HELD_UP)
        done = terminated or truncated
    return np.stack(rows)


class HeldUp:
    """A simulated driver for hri.intent.run_intent_inference: Up held, no steering."""

    def act(self, obs):
        return np.tile(HELD_UP, (len(obs), 1))


def held_up_intent(seed: int) -> tuple[str, str]:
    """(overall prediction, goal reached) of an intersection drive holding Up, headless."""
    import intent_inference
    from hri import intent
    from hri.goal_policies import load_goal_policies

    names = carlo.SCENARIOS["intersection"].goals
    result = intent.run_intent_inference("intersection", HeldUp(),
                                         load_goal_policies("intersection", "policies"),
                                         [names.index("straight")], [seed],
                                         goal_posterior=intent_inference.goal_posterior)
    return names[result.predictions[0]], names[result.reached_goal[0]]


def held_up_assisted(scenario: str, seed: int) -> str:
    """shared_autonomy.py's outcome word of a keyboard drive without a steering key."""
    import shared_autonomy
    from carlo.experts import get_expert
    from hri.assistance import Assistant
    from hri.goal_policies import load_goal_policies

    env = carlo.SCENARIOS[scenario](goal="all")
    obs, _ = env.reset(seed=seed)
    assistant = Assistant(scenario, load_goal_policies(scenario, os.path.join("policies", "human")),
                          1, goal_posterior=shared_autonomy.goal_posterior,
                          robot_action=shared_autonomy.robot_action)
    expert, rng, done = get_expert(scenario), np.random.default_rng(seed), False
    while not done:
        action, _, _ = shared_autonomy.keyboard_step(assistant, obs, 0.0, expert(obs, 0, rng)[0, 1])
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    return ("collision" if info["collision"] else
            "success" if info["is_success"] else "no lane reached")


# ---- headless: a stand-in window --------------------------------------------------------
def send_key(figure, kind: str, key: str, milliseconds: int | None = None):
    """A key event ('press' or 'release') on `figure` as a window's toolkit gives it,
    stamped with the window system's time (None: no time, as some toolkits give)."""
    from types import SimpleNamespace

    from matplotlib.backend_bases import KeyEvent

    name = f"key_{kind}_event"
    gui = None if milliseconds is None else SimpleNamespace(time=milliseconds)
    figure.canvas.callbacks.process(name, KeyEvent(name, figure.canvas, key, guiEvent=gui))


class ScriptedWindow(WorldRenderer):
    """An Agg renderer standing in for the driving window: at frame `press_at` (a `draw`
    or an `idle`) it presses `key` and holds it, sending its auto-repeat (a release and a
    press at one instant, as X does) at every later frame; with `press_anew` it releases
    the key and presses it again once the window has idled that many frames in a row (a
    driver asked to start the next drive). At frame `close_at` it closes the window. At
    every frame it notes how many env steps have been taken and what the window says."""

    FRAME_MS = 50  # the window system's clock moves one frame (20 per second) per frame

    def __init__(self, env, press_at=None, close_at=None, key="up", press_anew=None):
        super().__init__(env.world, mode="rgb_array")
        self.keyboard = KeyboardController(self.figure, env.keyboard_steering_limit)
        self.press_at, self.close_at, self.key = press_at, close_at, key
        self.press_anew, self.idled = press_anew, 0
        self.steps, self.draws = 0, []  # draws: (steps so far, text shown) at each frame
        self.drawn = []  # the frames that drew the picture anew
        step = env.step

        def counted_step(action):
            self.steps += 1
            return step(action)

        env.step = counted_step

    def draw(self) -> bool:
        self.drawn.append(len(self.draws))
        self.idled = 0
        return self._frame(super().draw)

    def idle(self) -> bool:
        self.idled += 1
        return self._frame(super().idle)

    def send(self, kind: str, milliseconds: int):
        send_key(self.figure, kind, self.key, milliseconds)

    def _frame(self, show) -> bool:
        frame = len(self.draws) + 1
        now = frame * self.FRAME_MS
        if frame == self.close_at:
            self.closed = self.keyboard.closed = True
            return False
        if frame == self.press_at:
            self.send("press", now)
        elif self.press_at is not None and frame > self.press_at:
            if self.idled == self.press_anew:
                self.send("release", now - self.FRAME_MS // 2)
                self.send("press", now)
            else:
                self.send("release", now)  # the held key's auto-repeat
                self.send("press", now)
        self.draws.append((self.steps, self._text))
        return show()


@pytest.fixture
def stand_in_window(monkeypatch):
    """Make the keyboard scripts open ScriptedWindows: call it with their arguments; the
    windows opened are in its `windows` list."""
    import carlo.keyboard
    import carlo.rendering
    import play

    windows = []

    def configure(**kwargs):
        def open_window(env, title, fps):
            windows.append(ScriptedWindow(env, **kwargs))
            return windows[-1], windows[-1].keyboard

        monkeypatch.setattr(carlo.keyboard, "open_driving_window", open_window)
        monkeypatch.setattr(play, "open_driving_window", open_window)
        monkeypatch.setattr(carlo.rendering, "display_available", lambda: True)
        return windows

    return configure


PRESS_AT = 50  # draws of the still car before the key: 2.5 s of window time


def waited(window) -> list:
    """The texts the window showed while no step had been taken."""
    assert window.draws[PRESS_AT - 1][0] == 0, "the car moved before the first key"
    return [text for steps, text in window.draws[:PRESS_AT] if steps == 0]


def test_play_waits_for_the_first_key_and_records_only_the_drive(stand_in_window, tmp_path, capsys):
    import play

    windows = stand_in_window(press_at=PRESS_AT)
    record = tmp_path / "drives"
    assert play.main(["--scenario", "intersection", "--episodes", "1", "--seed", str(PLAY_SEED),
                      "--record", str(record)]) == 0
    lines = capsys.readouterr().out.splitlines()
    expected = held_up_rows(PLAY_SEED)
    assert lines == [
        "Keys: Up accelerates, Down brakes, Left and Right steer; q (or closing the window) quits.",
        "1 drive follows (--episodes sets how many); each starts when you press an arrow key in "
        "the window, and the car stands still until then.",
        f"episode 1: success (straight) after {len(expected)} steps ({len(expected) / 10:.1f} s)",
        f"drive 1: straight, {len(expected)} steps -> {record / 'intersection_straight.npy'} (1 drive)",
        "That was the only drive."]
    texts = waited(windows[0])
    assert set(texts) == {"Drive 1 of 1: press an arrow key to start\nUp: accelerate   Down: brake\n"
                          "Left, Right: steer   q: quit"}
    assert windows[0].steps == len(expected)
    assert windows[0].drawn[:2] == [0, PRESS_AT]  # while waiting: one picture, then no redraw
    np.testing.assert_array_equal(np.load(record / "intersection_straight.npy"), expected)


def test_play_counts_only_the_drives_started(stand_in_window, capsys):
    import play

    stand_in_window(close_at=30)  # the window goes before any key
    assert play.main(["--scenario", "lanechange", "--episodes", "3"]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[1].startswith("3 drives follow (--episodes sets how many)")
    assert len(out.splitlines()) == 2, out  # the keys and the drives to come: no drive


def test_intent_inference_waits_and_scores_only_the_drive(stand_in_window, capsys):
    import intent_inference

    windows = stand_in_window(press_at=PRESS_AT, press_anew=PRESS_AT)
    assert intent_inference.main(["--scenario", "intersection", "--episodes", "2"]) == 0
    lines = capsys.readouterr().out.splitlines()
    prediction, went = held_up_intent(0)
    assert went == "straight"
    assert lines[:2] == [
        "Keys: Up accelerates, Down brakes, Left and Right steer; q (or closing the window) quits.",
        "2 drives follow (--episodes sets how many); each starts when you press an arrow key in "
        "the window, and the car stands still until then."]
    correct = int(prediction == "straight")
    assert lines[2] == (f"Episode 1: overall prediction {prediction}, you went straight: "
                        f"{'correct' if correct else 'wrong'} ({correct} of 1 correct so far)")
    assert lines[3] == "1 drive to go: press an arrow key in the window to start the next."
    assert lines[4].startswith("Episode 2: ") and lines[5] == "That was the last of 2 drives."
    assert set(waited(windows[0])) == {"Drive 1 of 2: press an arrow key to start\n"
                                       "Up: accelerate   Down: brake\nLeft, Right: steer   q: quit"}


def test_intent_inference_says_press_a_key_once_its_window_is_up(stand_in_window, capsys,
                                                                  monkeypatch):
    """The terminal's "press an arrow key in the window" comes after the window opens, not
    while the policies load before it."""
    import carlo.keyboard
    import intent_inference

    stand_in_window(close_at=5)
    open_window, said_before = carlo.keyboard.open_driving_window, []

    def note_then_open(env, title, fps):
        said_before.append(capsys.readouterr().out)
        return open_window(env, title, fps)

    monkeypatch.setattr(carlo.keyboard, "open_driving_window", note_then_open)
    assert intent_inference.main(["--scenario", "lanechange", "--episodes", "1"]) == 0
    assert len(said_before) == 1 and "press an arrow key" not in said_before[0]
    assert "press an arrow key in the window" in capsys.readouterr().out


def test_intent_inference_closed_while_waiting_scores_nothing(stand_in_window, capsys):
    import intent_inference

    stand_in_window(close_at=20)
    assert intent_inference.main(["--scenario", "lanechange", "--episodes", "2"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines == [
        "Keys: Left and Right steer (the scripted driver gives the throttle); q (or closing the "
        "window) quits.",
        "2 drives follow (--episodes sets how many); each starts when you press an arrow key in "
        "the window, and the car stands still until then.",
        "No drive finished: nothing to score."]


def test_shared_autonomy_waits_and_assists_only_the_drive(stand_in_window, capsys):
    import shared_autonomy

    windows = stand_in_window(press_at=PRESS_AT)
    assert shared_autonomy.main(["--scenario", "lanechange", "--episodes", "1"]) == 0
    lines = capsys.readouterr().out.splitlines()
    outcome = held_up_assisted("lanechange", 0)
    assert lines[1:] == [
        "Keys: Left and Right steer (the scripted driver gives the throttle); q (or closing the "
        "window) quits.",
        "1 drive follows (--episodes sets how many); each starts when you press an arrow key in "
        "the window, and the car stands still until then.",
        f"Episode 1: {outcome} ({int(outcome == 'success')} of 1 successes)",
        "That was the only drive.",
        f"Success Rate (with assistance) = {float(outcome == 'success')} "
        f"({int(outcome == 'success')} of 1 episodes finished)"]
    assert set(waited(windows[0])) == {"Drive 1 of 1: press an arrow key to start\n"
                                       "Left, Right: steer (the throttle is automatic)\nq: quit"}


def lanechange_keyboard():
    """A KeyboardController on a lanechange window, and send(kind, key, milliseconds) for
    its key events (`send_key`)."""
    env = carlo.SCENARIOS["lanechange"]("all")
    env.reset(seed=0)
    keyboard = KeyboardController(WorldRenderer(env.world, mode="rgb_array").figure, 0.15)
    return keyboard, functools.partial(send_key, keyboard.figure)


def test_a_key_held_through_the_end_of_a_drive_does_not_start_the_next():
    keyboard, send = lanechange_keyboard()
    assert keyboard.started  # a controller no script waits on drives at once
    send("press", "down", 1000)
    keyboard.arm()  # the drive has ended with Down held
    assert not keyboard.started
    send("release", "down", 1500)  # X's auto-repeat: a release and a press at one time
    send("press", "down", 1500)
    assert not keyboard.started and keyboard.throttle == -1.5
    send("press", "down", 1540)  # a toolkit's auto-repeat without the release
    assert not keyboard.started
    send("release", "down")  # and one that gives no times
    send("press", "down")
    assert not keyboard.started and keyboard.throttle == -1.5
    send("press", "q", 1600)
    send("press", "a", 1620)
    assert not keyboard.started  # only the arrows start a drive
    keyboard.arm(held_counts=True)  # the first drive: Down held since the window opened
    assert keyboard.started
    send("release", "down", 1700)
    keyboard.arm(held_counts=True)
    send("release", "up", 1800)  # Up's first press went elsewhere: only its auto-repeat comes
    send("press", "up", 1800)
    assert keyboard.started


def test_a_fresh_press_starts_the_next_drive():
    keyboard, send = lanechange_keyboard()
    keyboard.arm()
    send("press", "down", 1000)  # the first drive's first key
    assert keyboard.started and keyboard.throttle == -1.5
    keyboard.arm()
    send("release", "down", 2000)
    send("press", "down", 2060)  # Down tapped again: a press of its own
    assert keyboard.started
    keyboard.arm()
    send("press", "left", 3000)  # another arrow while Down stays held
    assert keyboard.started and keyboard.steering == 0.15 and keyboard.throttle == -1.5
    keyboard.arm()
    keyboard.key_pressed("up")  # in shared autonomy Up only starts the drive
    assert keyboard.started


def test_play_holds_the_next_drive_until_a_fresh_press(stand_in_window, capsys):
    import play

    anew = 30  # idle frames of the waiting window before the driver presses Up anew
    windows = stand_in_window(press_at=PRESS_AT, press_anew=anew)
    assert play.main(["--scenario", "intersection", "--episodes", "2", "--seed",
                      str(PLAY_SEED)]) == 0
    lines = capsys.readouterr().out.splitlines()
    first = len(held_up_rows(PLAY_SEED))
    assert lines[2] == f"episode 1: success (straight) after {first} steps ({first / 10:.1f} s)"
    assert lines[3] == "1 drive to go: press an arrow key in the window to start the next."
    assert lines[4].startswith("episode 2: ") and lines[5] == "That was the last of 2 drives."
    between = [text for steps, text in windows[0].draws if steps == first]
    # Up held through drive 1's end and auto-repeating: the car stands still until pressed anew
    assert len(between) >= anew, between[:3]
    assert set(between[1:anew]) == {"Drive 1: success (straight)\nDrive 2 of 2: press an arrow "
                                    "key to start\nUp: accelerate   Down: brake\n"
                                    "Left, Right: steer   q: quit"}


def drive_overlays(window) -> list:
    """(steps taken, the overlay's first line) at each frame of the drive after the key."""
    return [(steps, text.split("\n")[0]) for steps, text in window.draws[PRESS_AT:]
            if text and text.startswith("Drive 1 of 1: ")]


@pytest.mark.parametrize("script, arguments, first_frame, more_lines", [
    ("play", ["--scenario", "intersection", "--seed", str(PLAY_SEED)], 0, False),
    ("intent_inference", ["--scenario", "intersection"], 1, True),
    ("shared_autonomy", ["--scenario", "lanechange"], 1, True),
])
def test_the_window_names_the_drive_and_its_time_left(stand_in_window, capsys, script,
                                                       arguments, first_frame, more_lines):
    import importlib

    windows = stand_in_window(press_at=PRESS_AT)
    assert importlib.import_module(script).main([*arguments, "--episodes", "1"]) == 0
    capsys.readouterr()
    window = windows[0]  # 200 steps of 0.1 s: 20 s
    assert drive_overlays(window) == [(steps, f"Drive 1 of 1: {20 - steps / 10:.1f} s left")
                                      for steps in range(first_frame, window.steps + 1)]
    shown = [text for _, text in window.draws[PRESS_AT:] if text and text.startswith("Drive 1 of 1: ")]
    # the script's own overlay (goal probabilities) stays below the drive's line
    assert all(("\n" in text) == more_lines for text in shown)


# ---- under Xvfb: 10 s without a key, then Up held ---------------------------------------
FOCUS_TIMEOUT = 90  # TensorFlow's import and the policies' load come before the window
WAIT = 4.0  # s without a key (dozens of steps, had the env run meanwhile): the first drive must still be counted
CLOSE_WAIT = 1.0  # s without a key before the window is closed: any wait shows the plumbing
EXIT_TIMEOUT = 90


class LiveRun:
    """A keyboard script in a window on `display`: `ready()` waits for its window and its
    keys line, `check_waiting()` that it has neither ended nor begun a drive, `end(how)`
    holds Up (until it exits), presses q or closes the window ('Up', 'q', 'windowclose'),
    and `finish()` gives its (exit status, stdout lines, stderr)."""

    def __init__(self, display, command, title, folder):
        self.display, self.title, self.folder = display, title, folder
        env = {**headless_env(), "DISPLAY": display, "MPLBACKEND": "TkAgg",
               "PYTHONUNBUFFERED": "1", "TF_CPP_MIN_LOG_LEVEL": "3"}
        # files, not pipes: several runs go at once, and nobody reads a pipe until the end
        with open(folder / "stdout", "w") as stdout, open(folder / "stderr", "w") as stderr:
            self.proc = subprocess.Popen([sys.executable, *command], stdout=stdout, stderr=stderr,
                                         text=True, env=env, cwd=ROOT)
        self.window = None

    def stdout(self) -> str:
        return (self.folder / "stdout").read_text()

    def ready(self):
        self.window = focus_window(self.display, self.title, self.proc, timeout=FOCUS_TIMEOUT)
        wait_for_line(self.folder / "stdout", KEYS_LINE, self.proc, FOCUS_TIMEOUT)

    def check_waiting(self):
        assert self.proc.poll() is None, f"{self.title}: the script ended without a key"
        assert not re.search(r"^[Ee]pisode ", self.stdout(), re.M), self.stdout()  # still waiting

    def end(self, how: str):
        if how == "Up":
            xdotool(self.display, "keydown", "Up")
        elif how == "q":
            xdotool(self.display, "key", "q")
        else:
            xdotool(self.display, "windowclose", self.window)

    def finish(self) -> tuple[int, list, str]:
        try:
            self.proc.wait(timeout=EXIT_TIMEOUT)
        finally:
            self.stop()
        stderr = (self.folder / "stderr").read_text()
        assert "Traceback" not in stderr and "TclError" not in stderr, stderr[-2000:]
        return self.proc.returncode, self.stdout().splitlines(), stderr

    def stop(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        subprocess.run(["xdotool", "keyup", "Up"], env={**os.environ, "DISPLAY": self.display},
                       capture_output=True, timeout=20)


LIVE_DRIVES = {  # each script's command (given a folder for its files) and window title
    "play": (lambda folder: ["play.py", "--scenario", "intersection", "--episodes", "1", "--seed",
                             str(PLAY_SEED), "--record", str(folder / "drives")], "CARLO: intersection"),
    "intent_inference": (lambda folder: ["intent_inference.py", "--scenario", "intersection",
                                         "--episodes", "1"], "Intent inference: intersection"),
    "shared_autonomy": (lambda folder: ["shared_autonomy.py", "--scenario", "lanechange",
                                        "--episodes", "1"], "Shared autonomy: lanechange"),
}


@pytest.fixture(scope="module")
def live_drives(tmp_path_factory):
    """The three keyboard scripts at once, each in a window on a display of its own: each is
    opened, left WAIT s without a key, then driven by a held Up until it exits. Per script,
    its (exit status, stdout lines, stderr) and its folder."""
    with contextlib.ExitStack() as stack:
        runs = {}
        for name, (command, title) in LIVE_DRIVES.items():
            display = stack.enter_context(xvfb_server())
            folder = tmp_path_factory.mktemp(name)
            runs[name] = LiveRun(display, command(folder), title, folder)
            stack.callback(runs[name].stop)
        for run in runs.values():
            run.ready()
        time.sleep(WAIT)  # after the last is ready: each has waited at least WAIT s
        for run in runs.values():
            run.check_waiting()
        for run in runs.values():
            run.end("Up")
        return {name: (*run.finish(), run.folder) for name, run in runs.items()}


# The three tests below share the fixture's one run: one worker runs them (xdist_group).
@pytest.mark.slow
@pytest.mark.xdist_group("live_drives")
def test_play_live_counts_the_first_drive_after_a_wait(live_drives):
    status, lines, stderr, folder = live_drives["play"]
    assert status == 0, stderr[-2000:]
    expected = held_up_rows(PLAY_SEED)
    assert lines[2] == f"episode 1: success (straight) after {len(expected)} steps " \
                       f"({len(expected) / 10:.1f} s)", lines
    assert lines[-1] == "That was the only drive."
    # the drive a held Up gives from the start: no row of the 10 s of waiting
    np.testing.assert_array_equal(np.load(folder / "drives" / "intersection_straight.npy"), expected)


@pytest.mark.slow
@pytest.mark.xdist_group("live_drives")
def test_intent_inference_live_counts_the_first_drive_after_a_wait(live_drives):
    status, lines, stderr, _ = live_drives["intent_inference"]
    assert status == 0, stderr[-2000:]
    prediction, went = held_up_intent(0)
    correct = int(prediction == went)
    assert lines[2] == (f"Episode 1: overall prediction {prediction}, you went {went}: "
                        f"{'correct' if correct else 'wrong'} ({correct} of 1 correct so far)"), lines
    assert lines[3] == "That was the only drive."
    assert lines[-1] == f"Accuracy = {float(correct)} ({correct} of 1 episodes that reached a goal)"


@pytest.mark.slow
@pytest.mark.xdist_group("live_drives")
def test_shared_autonomy_live_counts_the_first_drive_after_a_wait(live_drives):
    status, lines, stderr, _ = live_drives["shared_autonomy"]  # Up steers nothing: it only starts
    assert status == 0, stderr[-2000:]
    outcome = held_up_assisted("lanechange", 0)
    successes = int(outcome == "success")
    assert lines[3:] == [f"Episode 1: {outcome} ({successes} of 1 successes)",
                         "That was the only drive.",
                         f"Success Rate (with assistance) = {float(successes)} "
                         f"({successes} of 1 episodes finished)"], lines


@pytest.mark.slow  # live windows; two of the scripts load TensorFlow first
@pytest.mark.parametrize("command, title, end", [
    (["play.py", "--scenario", "intersection"], "CARLO: intersection", "q"),
    (["intent_inference.py", "--scenario", "intersection"], "Intent inference: intersection",
     "windowclose"),
    (["shared_autonomy.py", "--scenario", "lanechange"], "Shared autonomy: lanechange", "q"),
])
def test_closing_the_window_while_waiting_ends_cleanly(xvfb_display, tmp_path, command, title, end):
    run = LiveRun(xvfb_display, command, title, tmp_path)
    try:
        run.ready()
        time.sleep(CLOSE_WAIT)
        run.check_waiting()
        run.end(end)
        status, lines, stderr = run.finish()
    finally:
        run.stop()
    assert status == 0, stderr[-2000:]
    assert not any(line.lower().startswith("episode") for line in lines), lines
    assert "X Error" not in stderr, stderr[-2000:]
