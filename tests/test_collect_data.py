"""collect_data.py: the file format, determinism, failed episodes, --evaluate, errors."""
import os
import subprocess
import sys

import numpy as np
import pytest

from carlo import collection
from conftest import run_main
from carlo.experts import lanechange_expert
from utils import goals, obs_sizes

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run(*args, cwd):
    """collect_data.py in this process, from the folder `cwd`."""
    return run_main("collect_data.py", *args, cwd=cwd)


def run_process(*args, cwd):
    """collect_data.py in a process of its own."""
    return subprocess.run([sys.executable, os.path.join(ROOT, "collect_data.py"), *args],
                          cwd=cwd, capture_output=True, text=True, timeout=300,
                          env={**os.environ, "PYTHONPATH": ROOT})


def test_file_format(tmp_path):
    result = run("--scenario", "intersection", "--goal", "right", "--episodes", "4",
                 "--driver", "human", "--out", "demos", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    path = tmp_path / "demos" / "intersection_right.npy"
    data = np.load(path)
    assert data.dtype == np.float64 and data.ndim == 2
    assert data.shape[1] == obs_sizes["intersection"] + 2
    assert 4 * 50 < len(data) < 4 * 200  # four episodes of the course's lengths
    # The keyboard human's recorded keys: 0 or +-0.5 and 0 or +-1.5, plus bounded noise
    # (the course's files: steering within +-0.6, throttle within +-1.8; ours within +-0.66
    # and +-1.85, the steering noise being correlated from step to step; the env clips).
    steering, throttle = data[:, -2], data[:, -1]
    assert np.all(np.abs(steering) <= 0.7) and np.all(np.abs(throttle) <= 1.9)
    assert np.mean(np.abs(steering) < 0.1) > 0.5 and np.mean(np.abs(throttle - 1.5) < 0.4) > 0.3
    assert np.all(np.isfinite(data))
    assert os.listdir(tmp_path / "demos") == ["intersection_right.npy"]  # no temporary left
    # Episodes follow each other: each has its own intersection height.
    starts = np.flatnonzero(np.diff(data[:, 4]) != 0)
    assert len(starts) == 3


def test_the_path_tracker_stays_within_the_action_limits(tmp_path):
    result = run("--scenario", "intersection", "--goal", "left", "--episodes", "3", "--driver",
                 "expert", "--out", "demos", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    data = np.load(tmp_path / "demos" / "intersection_left.npy")
    steering, throttle = data[:, -2], data[:, -1]
    assert np.all(np.abs(steering) <= 0.5) and np.all((throttle >= -2.0) & (throttle <= 1.5))
    assert 0 < np.mean(np.abs(steering) > 0.1) and np.mean((throttle > 0.3) & (throttle < 1.2)) > 0.05


def test_same_seed_same_bytes_other_seed_other_bytes(tmp_path):
    for folder, seed in (("a", "3"), ("b", "3"), ("c", "4")):
        result = run("--scenario", "lanechange", "--goal", "left", "--episodes", "3",
                     "--seed", seed, "--out", folder, cwd=tmp_path)
        assert result.returncode == 0, result.stderr
    read = lambda folder: (tmp_path / folder / "lanechange_left.npy").read_bytes()
    assert read("a") == read("b")
    assert read("a") != read("c")


def test_no_scenario_regenerates_all_seven_files(tmp_path):
    """A process of its own: the script runs as a user runs it."""
    result = run_process("--episodes", "1", "--out", "d", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    expected = sorted(f"{s}_{g}.npy" for s in goals for g in goals[s])
    assert len(expected) == 7 and sorted(os.listdir(tmp_path / "d")) == expected


def test_evaluate_prints_the_success_rate_and_writes_nothing(tmp_path):
    result = run("--scenario", "circularroad", "--goal", "outer", "--evaluate", "--episodes", "20",
                 "--out", "nothing", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    line = [l for l in result.stdout.splitlines() if l.startswith("Success Rate = ")]
    assert len(line) == 1 and float(line[0].split("=")[1]) >= 0.9
    assert not (tmp_path / "nothing").exists()


@pytest.mark.parametrize("args,words", [
    (["--scenario", "lanechange", "--goal", "straight"], ["'straight'", "left, right"]),
    (["--scenario", "highway"], ["highway", "intersection"]),
    (["--goal", "left"], ["--scenario"]),
    (["--all", "--scenario", "lanechange"], ["--all"]),
    (["--episodes", "0"], ["--episodes"]),
])
def test_bad_arguments_are_clear_errors(tmp_path, args, words):
    result = run(*args, cwd=tmp_path)
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    for word in words:
        assert word in result.stderr


def test_failed_episodes_are_dropped_and_replaced(monkeypatch):
    """An expert that drives into the left building whenever it is left of the road's
    centre line: those episodes fail; their seeds are replaced by later ones."""
    class CrashingExpert:
        def __init__(self, goals, rng):
            self.goals, self.rng = goals, rng

        def act(self, obs):
            actions = lanechange_expert(obs, self.goals, self.rng)
            actions[obs[:, 0] < 40.0] = [0.5, 1.5]
            return actions

    monkeypatch.setattr(collection, "make_driver",
                        lambda name, scenario, goals, rng: CrashingExpert(goals, rng))
    data, info = collection.collect("lanechange", "right", episodes=10, seed=0, verbose=False)
    assert info["dropped"] > 0
    assert info["seeds_tried"] == 10 + info["dropped"]
    assert len(info["lengths"]) == 10 and info["lengths"].sum() == len(data)
    first_rows = np.cumsum(np.r_[0, info["lengths"][:-1]])
    assert np.all(data[first_rows, 0] >= 40.0)  # every kept demonstration started right of it
