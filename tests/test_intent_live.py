"""intent_inference.py at the keyboard, for real: its Tk window under Xvfb, the Up key held
by xdotool for the whole run, so the car drives straight (steering exactly 0). One episode
checks the window's plumbing: the keys reach the car, the episode is scored and said, the
script ends cleanly. What the policies make of a driver holding Up (at least two of the
three drives from seeds 0, 1 and 2 read as straight) is checked headless, by
tests/test_hold_up.py."""
import re
import subprocess
import sys

import pytest

from conftest import ROOT, headless_env, hold_key_until_exit

pytestmark = pytest.mark.slow  # a live window, TensorFlow in a process of its own

INTENT = f"{ROOT}/intent_inference.py"
EPISODE_LINE = re.compile(r"Episode (\d+): overall prediction (\w+), (.*)")
EPISODES, SEED = 1, 0
TIMEOUT = 100  # TensorFlow's import, then 200 steps at 20 fps and a 1 s pause


def test_holding_up_in_the_intersection_drives_straight_and_is_scored(xvfb_display):
    env = {**headless_env(), "DISPLAY": xvfb_display, "MPLBACKEND": "TkAgg",
           "PYTHONUNBUFFERED": "1", "TF_CPP_MIN_LOG_LEVEL": "3"}
    proc = subprocess.Popen([sys.executable, INTENT, "--scenario", "intersection",
                             "--episodes", str(EPISODES), "--seed", str(SEED)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env, cwd=ROOT)
    # the window opens once the policies are loaded (TensorFlow: several seconds)
    stdout, stderr = hold_key_until_exit(xvfb_display, proc, "Intent inference: intersection",
                                         "Up", focus_timeout=60, timeout=TIMEOUT)
    assert proc.returncode == 0, stderr[-2000:]
    assert "Traceback" not in stderr, stderr[-2000:]
    episodes = [EPISODE_LINE.fullmatch(line) for line in stdout.splitlines()]
    episodes = [match for match in episodes if match]
    assert [int(m.group(1)) for m in episodes] == list(range(1, EPISODES + 1)), stdout
    # holding Up with no steering reaches the straight target
    [episode] = episodes
    assert episode.group(3).startswith("you went straight"), stdout
    prediction = episode.group(2)
    assert prediction in ("left", "straight", "right"), stdout
    right = int(prediction == "straight")
    assert episode.group(3) == f"you went straight: {'right' if right else 'wrong'} ({right} of 1 right so far)"
    assert f"Accuracy = {float(right)} ({right} of 1 episodes that reached a goal)" in stdout
