"""intent_inference.py at the keyboard, for real: its Tk window under Xvfb, the Up key held
by xdotool for the whole run, so the car drives straight (steering exactly 0) in each of
three episodes. The overall prediction must then be 'straight' in most of them: the ILDIST
policies must explain a human who simply holds the throttle and does not steer."""
import os
import re
import subprocess
import sys

from conftest import headless_env, hold_key_until_exit

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
INTENT = os.path.join(ROOT, "intent_inference.py")
EPISODE_LINE = re.compile(r"Episode (\d+): overall prediction (\w+), (.*)")
EPISODES, SEED = 3, 0
TIMEOUT = 100  # TensorFlow's import, then up to 3 x (200 steps at 20 fps + a 1 s pause)




def test_holding_up_in_the_intersection_is_predicted_straight(xvfb_display):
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
    # holding Up with no steering reaches the straight target from every start
    assert all("you went straight" in m.group(3) for m in episodes), stdout
    predictions = [m.group(2) for m in episodes]
    assert predictions.count("straight") >= 2, (
        f"overall predictions {predictions} for three straight drives; the run printed:\n{stdout}")
