"""analysis.human_statistics on hand-built drives, its verdicts, and the command line of
bench.human_statistics (the error for a missing file, the CSV)."""
import math
import os

import numpy as np
import pandas as pd
import pytest

from conftest import run_main
from analysis import human_statistics as hs

LANE = 42.45


def straight_drive():
    """60 steps north at 1 m a step from y = 0, iy = 30: a brake press of 5 steps starting
    at y = 20 (y - iy = -10), speed 6 there; one sideways wobble of 0.7 m; below 0.5 m/s
    at step 30 (after the first second)."""
    n = 60
    d = np.zeros((n, 7))
    d[:, 0] = LANE
    d[40, 0] = LANE + 0.7
    d[:, 1] = np.arange(n, dtype=float)
    d[:, 2] = 8.0
    d[20, 2] = 6.0
    d[30, 2] = 0.2
    d[:, 3] = np.pi / 2
    d[12, 3] = np.pi / 2 + 0.02
    d[:, 4] = 30.0
    d[:, 6] = 1.5
    d[20:25, 6] = -1.5  # the brake press
    return d


def left_drive():
    """North up the lane to y = 39 (iy = 35), then west along y = 37.45 at 2 m a step to
    x = 0.45. Presses: 0.5 for steps 10-12 (3 steps) and 20-26 (7), and one wrong-way step
    -0.5 at 30. Speed 5 + 0.01 * step, except 0.3 at step 5 (within the first second)."""
    n = 61
    d = np.zeros((n, 7))
    i = np.arange(n)
    d[:40, 0] = LANE
    d[:40, 1] = i[:40]
    d[40:, 0] = LANE - 2.0 * (i[40:] - 39)
    d[40:, 1] = 37.45
    d[:, 2] = 5.0 + 0.01 * i
    d[5, 2] = 0.3
    d[:, 3] = np.pi / 2
    d[:, 4] = 35.0
    d[10:13, 5] = 0.5
    d[20:27, 5] = 0.5
    d[30, 5] = -0.5
    d[:, 6] = 1.5
    return d


@pytest.fixture(scope="module")
def measured():
    return hs.measure({"straight": [straight_drive()], "left": [left_drive()]})


def test_runs():
    starts, lengths = hs.runs([0, 1, 1, 0, 1, 0, 0, 1, 1, 1])
    assert starts.tolist() == [1, 4, 7] and lengths.tolist() == [2, 1, 3]
    assert [a.tolist() for a in hs.runs([0, 0])] == [[], []]


def test_braking(measured):
    assert measured["brake presses per drive", "straight"] == 1
    assert measured["drives braking at least once", "straight"] == 1
    assert measured["y - iy at brake onset, median", "straight"] == -10
    assert measured["speed at brake onset, 10% .. 90%", "all"] == (6.0, 6.0)
    assert measured["throttle < -1: share", "straight"] == pytest.approx(5 / 60)
    assert measured["brake presses per drive", "left"] == 0
    assert math.isnan(measured["y - iy at brake onset, median", "left"])
    # the straight drive dips below 0.5 m/s at step 30; the left one only at step 5
    assert measured["drives slowing below 0.5 m/s after their first second", "all"] == 0.5


def test_steering_presses(measured):
    assert measured["steering presses per drive", "left"] == 3  # 3 steps, 7 steps, 1 step
    assert measured["press length (steps), median", "left"] == 3
    assert measured["press length (steps), 90th percentile", "left"] == pytest.approx(
        np.percentile([3, 7, 1], 90))
    assert measured["steps steering against the goal", "turns"] == pytest.approx(1 / 61)
    assert measured["turn onset y - iy, median", "left"] == 10 - 35
    assert measured["speed at turn onset, median", "left"] == pytest.approx(5.10)
    assert measured["steering >= 0.3: share", "left"] == pytest.approx(10 / 61)
    assert measured["steering >= 0.3: mean", "left"] == pytest.approx(0.5)
    assert measured["steering <= -0.3: share", "left"] == pytest.approx(1 / 61)
    assert measured["|steering| <= 0.1: share", "left"] == pytest.approx(50 / 61)
    assert measured["steering presses per drive", "straight"] == 0


def test_paths_and_lane(measured):
    # x = 20 lies between step 50 (x 20.45) and 51 (18.45), both at y - iy = 2.45
    assert measured["y - iy at x = 20, median", "left"] == pytest.approx(2.45)
    assert measured["first lane departure y - iy, median", "left"] == pytest.approx(2.45)
    assert measured["drives ending at the goal's exit", "left"] == 1
    assert measured["drives ending at the goal's exit", "straight"] == 0  # ends at y = 59
    assert measured["speed at the crossing, median", "left"] == pytest.approx(5.35)  # step 35
    assert measured["speed at the crossing, median", "straight"] == 0.2  # step 30, y = 30
    assert measured["largest |x - 42.45| per drive, median", "straight"] == pytest.approx(0.7)
    assert measured["largest |heading - pi/2| per drive, median", "straight"] == pytest.approx(0.02)


def test_size_and_starts(measured):
    assert measured["rows", "left"] == 61 and measured["drives", "straight"] == 1
    assert measured["steps per drive, mean", "straight"] == 60
    assert measured["start y", "all"] == (0.0, 0.0)
    assert measured["iy (the crossing)", "all"] == (30.0, 35.0)
    assert measured["steering range", "all"] == (-0.5, 0.5)
    assert measured["throttle range", "all"] == (-1.5, 1.5)
    assert measured["throttle noise about the key level 1.5", "all"] == 0


def test_verdicts():
    figure = hs.parse_figure
    assert figure("46,968").values == (46968.0,)
    assert figure("3.3%").share and figure("3.3%").values == (pytest.approx(0.033),)
    assert figure("-25 .. -3").values == (-25.0, -3.0)
    # one number: within 35% (relative), shares at least 1 point, plus half the last digit
    assert hs.verdict(6.0, figure("5.3"), None) and not hs.verdict(7.3, figure("5.3"), None)
    assert hs.verdict(0.009, figure("0.0%"), None) and not hs.verdict(0.0156, figure("0.0%"), None)
    # a spread printed beside the figure
    assert hs.verdict(-20.0, figure("-5.2"), figure("-25 .. -3"))
    assert not hs.verdict(-2.0, figure("-5.2"), figure("-25 .. -3"))
    assert hs.verdict(0.045, figure("3% .. 4%"), figure("3% .. 4%"))  # 4% stands for < 4.5%
    # a range against a range: each end within 35% of the width
    assert hs.verdict((41.7, 43.2), figure("41.95 .. 42.95"), None)
    assert not hs.verdict((41.5, 42.95), figure("41.95 .. 42.95"), None)
    assert not hs.verdict(math.nan, figure("0.44"), None)


def test_every_figure_is_measured(measured):
    assert len({(f[1], f[2]) for f in hs.FIGURES}) == len(hs.FIGURES)  # no row twice
    full = hs.measure({"left": [left_drive()], "straight": [straight_drive()],
                       "right": [left_drive()]})
    assert {(f[1], f[2]) for f in hs.FIGURES} <= set(full)


def _run(*args):
    return run_main("-m", "bench.human_statistics", *args)


def test_missing_file(tmp_path):
    np.save(tmp_path / "intersection_left.npy", left_drive())
    result = _run("--data-dir", str(tmp_path))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1
    assert "intersection_straight.npy" in lines[0]
    assert "python collect_data.py --scenario intersection --goal straight" in lines[0]


def test_command_line_and_csv(tmp_path):
    for goal, drive in (("left", left_drive()), ("straight", straight_drive()),
                        ("right", left_drive())):
        np.save(tmp_path / f"intersection_{goal}.npy", drive)
    csv = tmp_path / "out" / "statistics.csv"
    result = _run("--data-dir", str(tmp_path), "--csv", str(csv))
    assert result.returncode == 0, result.stderr
    assert f"of {len(hs.FIGURES)} rows within the course's spread" in result.stdout
    table = pd.read_csv(csv)
    assert len(table) == len(hs.FIGURES)
    assert set(table["verdict"]) <= {"ok", "OFF"}
    assert os.listdir(csv.parent) == ["statistics.csv"]  # no temporary file left behind
