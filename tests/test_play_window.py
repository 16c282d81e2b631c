"""play.py: its argument errors, its no-display exit, and one real window under Xvfb
whose arrow keys (pressed by xdotool) change the car's steering and throttle."""
import os
import queue
import re
import subprocess
import sys
import threading
import time

from conftest import headless_env, run_main, xdotool

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PLAY = os.path.join(ROOT, "play.py")
STEP_LINE = re.compile(r"step (\d+) steering=(\S+) throttle=(\S+)")


def run_play(*args):
    """play.py in this process, headless."""
    return run_main("play.py", *args)


def test_unknown_scenario_is_an_argparse_error_listing_the_choices():
    result = run_play("--scenario", "highway")
    assert result.returncode == 2
    assert "invalid choice: 'highway'" in result.stderr
    for name in ("intersection", "lanechange", "circularroad"):
        assert name in result.stderr


def test_unknown_goal_names_the_scenario_goals():
    result = run_play("--scenario", "lanechange", "--goal", "straight")
    assert result.returncode == 2
    assert "'straight'" in result.stderr and "left, right, all" in result.stderr


def test_without_a_display_play_says_so_in_one_line():
    """A process of its own, without a display."""
    result = subprocess.run([sys.executable, PLAY, "--scenario", "intersection"], capture_output=True,
                            text=True, env=headless_env(), cwd=ROOT, timeout=60)
    assert result.returncode == 2
    assert result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr
    assert "DISPLAY" in lines[0]


# ---- the real window -----------------------------------------------------------------
class LineReader:
    """Collects a process's stdout lines on a thread, so the test can wait for them."""

    def __init__(self, stream):
        self.lines = []
        self._queue = queue.Queue()
        threading.Thread(target=self._pump, args=(stream,), daemon=True).start()

    def _pump(self, stream):
        for line in stream:
            self._queue.put(line.rstrip("\n"))
        self._queue.put(None)

    def wait_for(self, predicate, timeout: float):
        """The first new line satisfying `predicate`, reading at most `timeout` seconds."""
        deadline = time.monotonic() + timeout
        while (remaining := deadline - time.monotonic()) > 0:
            try:
                line = self._queue.get(timeout=remaining)
            except queue.Empty:
                break
            if line is None:
                break
            self.lines.append(line)
            if predicate(line):
                return line
        tail = "\n".join(self.lines[-10:])
        raise AssertionError(f"no expected line within {timeout} s; last lines:\n{tail}")


def controls(line):
    match = STEP_LINE.fullmatch(line)
    return None if match is None else (float(match.group(2)), float(match.group(3)))


def test_arrow_keys_in_the_real_window_drive_the_car(xvfb_display):
    env = {**headless_env(), "DISPLAY": xvfb_display, "MPLBACKEND": "TkAgg",
           "PYTHONUNBUFFERED": "1"}
    play = subprocess.Popen([sys.executable, PLAY, "--scenario", "intersection", "--seed", "0",
                             "--log-controls", "--max-steps", "600"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env, cwd=ROOT)
    try:
        reader = LineReader(play.stdout)
        reader.wait_for(lambda line: line.startswith("Keys: "), timeout=30)  # waits for a key
        window = xdotool(xvfb_display, "search", "--sync", "--name", "CARLO: intersection")
        window = window.split()[0]
        xdotool(xvfb_display, "windowfocus", "--sync", window)

        def key_changes(action, key, expected):
            xdotool(xvfb_display, action, key)
            reader.wait_for(lambda line: controls(line) == expected, timeout=5)

        key_changes("keydown", "Up", (0.0, 1.5))
        key_changes("keyup", "Up", (0.0, 0.0))
        key_changes("keydown", "Left", (0.5, 0.0))
        key_changes("keyup", "Left", (0.0, 0.0))
        key_changes("keydown", "Down", (0.0, -1.5))
        key_changes("keydown", "Right", (-0.5, -1.5))
        key_changes("keyup", "Right", (0.0, -1.5))
        key_changes("keyup", "Down", (0.0, 0.0))
        xdotool(xvfb_display, "key", "q")  # matplotlib's quit key closes the window
        assert play.wait(timeout=15) == 0
        outcome = reader.wait_for(lambda line: line.startswith("episode "), timeout=5)
        assert re.fullmatch(r"episode 1: (stopped|collision|success.*|time-out) after \d+ "
                            r"steps \(.*\)", outcome), outcome
    finally:
        if play.poll() is None:
            play.kill()
        play.wait()
    stderr = play.stderr.read()
    assert "Traceback" not in stderr, stderr


HUMAN_ENV_SCRIPT = """
import time, numpy as np, matplotlib, carlo
env = carlo.LanechangeScenario('left', render_mode='human')
env.reset(seed=0)
renderer = env.world.visualizer
assert matplotlib.get_backend().lower() == 'tkagg', matplotlib.get_backend()
assert renderer.figure.canvas.manager.get_window_title() == 'CARLO'
start = time.perf_counter()
for _ in range(10):
    env.step([0.0, 1.0])
per_step = (time.perf_counter() - start) / 10
frame = renderer.frame()  # the window's pixels: Tk may scale 5 px/m to the screen's dpi
ppm = frame.shape[1] / env.world.width
assert abs(frame.shape[0] / env.world.height - ppm) < 0.05 and 4.9 < ppm < 6.5, frame.shape
rows, cols = np.nonzero(np.all(frame == (255, 0, 0), axis=2))
print(f'{per_step:.4f} {cols.mean() / ppm:.2f} {(frame.shape[0] - rows.mean()) / ppm:.2f} '
      f'{env.ego.center.x:.2f} {env.ego.center.y:.2f}')
env.close()
"""


def test_human_render_mode_opens_a_window_paced_at_twice_real_time(xvfb_display):
    env = {**headless_env(), "DISPLAY": xvfb_display}
    env.pop("MPLBACKEND", None)  # matplotlib's own choice must find the window system
    result = subprocess.run([sys.executable, "-c", HUMAN_ENV_SCRIPT], capture_output=True,
                            text=True, env=env, cwd=ROOT, timeout=60)
    assert result.returncode == 0, result.stderr
    per_step, drawn_x, drawn_y, car_x, car_y = map(float, result.stdout.split())
    assert 0.045 < per_step < 0.09  # each 0.1 s step shown for 0.05 s
    assert abs(drawn_x - car_x) < 0.2 and abs(drawn_y - car_y) < 0.2
