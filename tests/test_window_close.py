"""Every windowed script ends cleanly when its window goes: closed by the window system
(`xdotool windowclose`, under Xvfb) or by matplotlib's quit key q. Exit status 0, no
traceback, and what was done so far is printed. Every script reads the two ends the same
way (its renderer turns `closed`), so q is pressed in play.py's window here and in the
waiting windows of tests/test_keyboard_wait.py.

Where a script's summary is per episode (intent inference, shared autonomy), held keys
crash the car at once so that the first episode ends; the window is closed while the next
waits for a key pressed anew.
"""
import os
import re
import subprocess
import sys
import time
from dataclasses import dataclass

import pytest

from conftest import focus_window, headless_env, wait_for_line, xdotool

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FOCUS_TIMEOUT = 90  # TensorFlow's import and the policies' load come before the window
LINE_TIMEOUT = 60
EXIT_TIMEOUT = 30


@dataclass
class WindowedRun:
    command: list  # the script and its arguments
    title: str  # the window's title
    ready: str  # a line (regex) the script prints once the window is in use
    summary: str  # a line (regex) that must be printed by the time the script exits
    keys: tuple = ()  # held down once the window is focused, until the script exits


RUNS = {
    "play": WindowedRun(
        ["play.py", "--scenario", "intersection", "--log-controls"], "CARLO: intersection",
        keys=("Up",),  # the drive starts at the first arrow key
        ready=r"step 1 .*", summary=r"episode 1: stopped after \d+ steps \(.* s\)"),
    "intent_inference": WindowedRun(  # Up and Right: into the building within 2 s
        ["intent_inference.py", "--scenario", "intersection", "--episodes", "3"],
        "Intent inference: intersection", keys=("Up", "Right"),
        ready=r"Episode 1: .*", summary=r"Episode 1: overall prediction \w+, no goal reached "
                                       r"\(0 of 0 correct so far\)"),
    "shared_autonomy": WindowedRun(  # Right, unassisted: off the road within 4 s
        ["shared_autonomy.py", "--scenario", "lanechange", "--no-assistance"],
        "Shared autonomy: lanechange", keys=("Right",),
        ready=r"Episode 1: .*",
        summary=r"Success Rate \(without assistance\) = 0\.0 \(0 of \d+ episodes finished\)"),
    "test_coil": WindowedRun(  # the episode under way finishes off-screen and counts
        ["test_coil.py", "--scenario", "intersection", "--visualize", "--episodes", "3"],
        "CARLO", ready="", summary=r"Success Rate = [\d.]+"),
}


def run_and_end(display, run: WindowedRun, end: str, out_dir) -> tuple[int, str, str]:
    """Start `run`, wait until its window is in use, end it by `end` ('windowclose' or
    'q'); its (exit status, stdout, stderr)."""
    stdout_path = out_dir / "stdout"  # a file, so that the test can poll it for a line
    env = {**headless_env(), "DISPLAY": display, "MPLBACKEND": "TkAgg",
           "PYTHONUNBUFFERED": "1", "TF_CPP_MIN_LOG_LEVEL": "3"}
    with open(stdout_path, "w") as stdout:
        proc = subprocess.Popen([sys.executable, *run.command], stdout=stdout,
                                stderr=subprocess.PIPE, text=True, env=env, cwd=ROOT)
    try:
        window = focus_window(display, run.title, proc, timeout=FOCUS_TIMEOUT)
        for key in run.keys:
            xdotool(display, "keydown", key)
        if run.ready:
            wait_for_line(stdout_path, run.ready, proc, LINE_TIMEOUT)
        else:
            time.sleep(1.0)  # an episode under way
        if end == "windowclose":
            xdotool(display, "windowclose", window)
        else:
            xdotool(display, "key", end)
        _, stderr = proc.communicate(timeout=EXIT_TIMEOUT)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for key in run.keys:
            subprocess.run(["xdotool", "keyup", key], env={**os.environ, "DISPLAY": display},
                           capture_output=True, timeout=20)
    return proc.returncode, stdout_path.read_text(), stderr


@pytest.mark.slow  # live windows; three of the scripts load TensorFlow first
@pytest.mark.parametrize("script, end", [(name, "windowclose") for name in RUNS] + [("play", "q")])
def test_the_window_ends_the_script_cleanly(script, end, xvfb_display, tmp_path):
    run = RUNS[script]
    status, stdout, stderr = run_and_end(xvfb_display, run, end, tmp_path)
    assert status == 0, stderr[-2000:]
    assert "Traceback" not in stderr and "TclError" not in stderr, stderr[-2000:]
    assert "X Error" not in stderr, stderr[-2000:]
    assert any(re.fullmatch(run.summary, line) for line in stdout.splitlines()), stdout


DRAW_AFTER_OUTSIDE_DESTRUCTION = """
import ctypes, ctypes.util
import carlo
from carlo.rendering import WorldRenderer

env = carlo.SCENARIOS["intersection"]("all")
env.reset(seed=0)
renderer = WorldRenderer(env.world, "human")
renderer.draw()
xlib = ctypes.CDLL(ctypes.util.find_library("X11") or "libX11.so.6")
xlib.XOpenDisplay.restype, xlib.XOpenDisplay.argtypes = ctypes.c_void_p, [ctypes.c_char_p]
xlib.XDestroyWindow.argtypes = [ctypes.c_void_p, ctypes.c_ulong]
xlib.XSync.argtypes = [ctypes.c_void_p, ctypes.c_int]
other_client = xlib.XOpenDisplay(None)
xlib.XDestroyWindow(other_client, int(renderer.figure.canvas.manager.window.wm_frame(), 16))
xlib.XSync(other_client, 0)
for _ in range(5):  # draws to the destroyed window before Tk has heard of it
    renderer.draw()
print("drew on")
"""


def test_drawing_to_a_window_destroyed_from_outside_does_not_end_the_process(xvfb_display):
    """Another X client destroys the window's frame; the draws that follow, before Tk reads
    the news, get X errors (BadDrawable, BadPixmap) that Xlib's default handler would end
    the process on, with status 1."""
    env = {**headless_env(), "DISPLAY": xvfb_display, "MPLBACKEND": "TkAgg"}
    done = subprocess.run([sys.executable, "-c", DRAW_AFTER_OUTSIDE_DESTRUCTION], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and done.stdout == "drew on\n", done.stderr[-2000:]
    assert "X Error" not in done.stderr, done.stderr[-2000:]
