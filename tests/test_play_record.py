"""play.py --record: successful drives appended, atomically, to demonstration files that
the training scripts read. A window-less test of the appending, and one real window under
Xvfb whose Up key (held by xdotool) drives the car straight into a recorded file."""
import os
import re
import subprocess
import sys

import numpy as np
import pytest

import carlo
import play
from utils import load_data, obs_sizes
from conftest import headless_env, hold_key_until_exit, run_main

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PLAY = os.path.join(ROOT, "play.py")
RECORD_LINE = re.compile(r"drive (\d+): (\w+), (\d+) steps -> (.+) \((\d+) drives?\)")


def straight_drive(seed: int) -> np.ndarray:
    """Demonstration rows of full throttle, no steering, from an intersection start."""
    env = carlo.SCENARIOS["intersection"]("all")
    obs, _ = env.reset(seed=seed)
    rows, done = [], False
    while not done:
        action = [0.0, 1.5]
        rows.append(np.concatenate([obs, action]))
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    assert env.goals[info["reached_goal"]] == "straight"
    return np.stack(rows)


# ---- without a window ----------------------------------------------------------------
def test_append_drive_adds_rows_after_the_existing_ones(tmp_path):
    path = str(tmp_path / "deeper" / "intersection_straight.npy")
    first, second = straight_drive(0), straight_drive(1)
    assert play.append_drive("intersection", path, first) == (len(first), 1)
    assert play.append_drive("intersection", path, second) == (len(first) + len(second), 2)
    data = np.load(path)
    assert data.dtype == np.float64 and data.shape[1] == obs_sizes["intersection"] + 2
    np.testing.assert_array_equal(data, np.concatenate([first, second]))
    assert os.listdir(tmp_path / "deeper") == ["intersection_straight.npy"]


def test_recorder_lines_and_counts_where_drives_cannot_be_split(tmp_path):
    folder = str(tmp_path)
    recorder = play.Recorder("intersection", folder)
    rows = straight_drive(2)
    line = recorder.record(3, "straight", rows)
    assert line == (f"drive 3: straight, {len(rows)} steps -> "
                    f"{os.path.join(folder, 'intersection_straight.npy')} (1 drive)")
    # lanechange files cannot be split into drives: the session counts its own
    lane_rows = np.zeros((5, obs_sizes["lanechange"] + 2))
    lanes = play.Recorder("lanechange", folder)
    assert lanes.record(1, "left", lane_rows).endswith("lanechange_left.npy (1 drive)")
    assert lanes.record(2, "left", lane_rows).endswith("lanechange_left.npy (2 drives)")
    later = play.Recorder("lanechange", folder)  # a new session on the same file
    line = later.record(1, "left", lane_rows)
    assert "(1 drive this run, after 10 earlier rows" in line
    assert np.load(os.path.join(folder, "lanechange_left.npy")).shape == (15, 5)


def test_circularroad_drive_counts_for_the_lane_it_ends_in():
    env = carlo.SCENARIOS["circularroad"]("all")
    ok = {"collision": False, "is_success": True, "reached_goal": -1}
    assert play.reached_goal_name("circularroad", env, ok, np.array([32.5, 0, 5, 0])) == "inner"
    assert play.reached_goal_name("circularroad", env, ok, np.array([37.0, 0, 5, 0])) == "outer"
    failed = {**ok, "is_success": False}
    assert play.reached_goal_name("circularroad", env, failed, np.array([32.5, 0, 5, 0])) is None


def test_unwritable_record_dir_is_a_one_line_error(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    result = run_main("play.py", "--scenario", "intersection", "--record", str(blocker / "drives"))
    assert result.returncode == 2 and result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("play.py: cannot record to "), result.stderr


def test_a_file_of_the_wrong_shape_is_refused_before_the_window(tmp_path):
    np.save(tmp_path / "intersection_left.npy", np.zeros((3, 4)))
    result = run_main("play.py", "--scenario", "intersection", "--record", str(tmp_path))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "intersection_left.npy" in lines[0] and "(3, 4)" in lines[0]


# ---- the real window -----------------------------------------------------------------


SEED = 4  # full throttle, no steering reaches the straight target in about 76 steps


@pytest.mark.slow  # a live window, then a training run
def test_holding_up_records_a_straight_drive_that_trains(xvfb_display, tmp_path):
    record = str(tmp_path / "human")
    env = {**headless_env(), "DISPLAY": xvfb_display, "MPLBACKEND": "TkAgg",
           "PYTHONUNBUFFERED": "1"}
    play_proc = subprocess.Popen([sys.executable, PLAY, "--scenario", "intersection", "--record",
                                  record, "--episodes", "1", "--seed", str(SEED)],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                 env=env, cwd=ROOT)
    stdout, stderr = hold_key_until_exit(xvfb_display, play_proc, "CARLO: intersection", "Up",
                                         focus_timeout=30, timeout=40)
    assert play_proc.returncode == 0, stderr
    assert "Traceback" not in stderr, stderr
    lines = [line for line in stdout.splitlines() if line.startswith(("episode ", "drive "))]
    assert len(lines) == 2, stdout
    outcome = re.fullmatch(r"episode 1: success \(straight\) after (\d+) steps \(.*\)", lines[0])
    assert outcome, stdout
    path = os.path.join(record, "intersection_straight.npy")
    recorded = RECORD_LINE.fullmatch(lines[1])
    assert recorded, stdout
    assert recorded.group(1, 2, 4, 5) == ("1", "straight", path, "1")
    assert recorded.group(3) == outcome.group(1)
    data = np.load(path)
    assert data.shape == (int(recorded.group(3)), 7) and data.dtype == np.float64
    assert np.all(data[:, 5] == 0.0)  # no steering key was pressed
    assert set(np.unique(data[:, 6])) <= {0.0, 1.5} and data[-1, 6] == 1.5
    assert sorted(os.listdir(record)) == ["intersection_straight.npy"]  # no temporary left
    assert len(load_data("intersection", "straight", record)["x_train"]) == len(data)

    policies = tmp_path / "policies"
    # --without stops: on a loaded machine the held key can reach the window a second or
    # more after the start, and a start that slow counts as a stop to the recipe (it checks
    # the speed from the first second, key or no key), which would leave no drive to learn.
    train = run_main("train_il.py", "--scenario", "intersection", "--goal", "straight", "--data-dir",
                     record, "--policy-dir", str(policies), "--epochs", "2", "--without", "stops")
    assert train.returncode == 0, train.stderr[-2000:]
    assert (policies / "intersection_straight_IL.keras").is_file(), train.stdout
