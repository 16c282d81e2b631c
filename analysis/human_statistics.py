"""The statistics of the course's human intersection demonstrations, measured on other
drives, and whether each lands within the course's spread (`python -m
bench.human_statistics` prints them; the tests of the keyboard human and of its variants
read them).

The course's figures, as the course's document of its human drives prints them, are one
table, FIGURES. `measure(drives_by_goal)` gives every statistic of it, `drive_statistics` the
rows (ours, the course's figure, the window, the verdict), `load_drives` a folder's drives.

When a row lands (all in `verdict`):
- The document prints a spread for the figure (a figure that is itself a range, "sd
  0.019-0.034", or a central figure with its interval, "median 2.3 (0.5 .. 3.6)"): ours
  must lie within that spread.
- The figure is an interval and so is ours (a range such as "x 41.95-42.95", measured as
  our min .. max; the braking spread, measured as our 10% .. 90%): each of our two ends
  must lie within INTERVAL_TOLERANCE of the interval's width from the course's end.
- The document gives one number: ours must lie within RELATIVE_TOLERANCE of it
  (relative), or within SHARE_FLOOR of it for shares of steps or drives, whichever is wider.
- Every window is widened by half a unit in the last digit the document prints (its
  "0.50" stands for 0.495 .. 0.505, its "4%" for 3.5% .. 4.5%).
A statistic that cannot be measured (no drive turned, say) is "OFF".

Pure NumPy.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from carlo.scenarios.intersection import RIGHT_LANE_X  # (42.45)
from hri.errors import UserError
from utils import data_path, split_drives

# ---- how close is close enough (chosen once, for every row) -------------------------------
RELATIVE_TOLERANCE = 0.35  # a single-number figure: ours within 35% of it (relative) ...
SHARE_FLOOR = 0.01  # ... or, for a share, within 1 percentage point, whichever is wider
INTERVAL_TOLERANCE = 0.35  # an interval against an interval: each end within 35% of its width

GOALS = ("left", "straight", "right")
X, Y, SPEED, HEADING, IY, STEERING, THROTTLE = range(7)
STEP = 0.1  # s between rows
KEY = 0.3  # |steering| above this is a steering key held (a "press")
BRAKE = -1.0  # throttle below this is the down key held (a "brake press")
KEY_LEVELS = (-1.5, 0.0, 1.5)  # the throttle keys' levels (carlo.keyboard: +-1.5 or 0)
LANE_HALF_WIDTH = 1.0  # |x - 42.45| above this: the car has left its lane
EXITS = {"left": lambda x, y: x < 4.2, "straight": lambda x, y: y > 115.0,
         "right": lambda x, y: x > 75.0}
PATH_X = {"left": 20.0, "right": 60.0}  # where the paths are cut after each turn

# ---- the course's figures, as the course's document of its human drives prints them -----
# (section, statistic, goal, course figure, spread). A figure "a .. b" is a range. The
# spread is the one the document prints for that very figure, where it prints one (the
# comment on each row says where it comes from); None where it gives a single number (the
# tolerances above apply) or where figure and ours are both intervals (the ends rule).
FIGURES = [
    # Size table: one number per cell; the mean's spread is the table's "(min-max)".
    ("Size", "rows", "left", "46,968", None),
    ("Size", "drives", "left", "400", None),
    ("Size", "steps per drive, mean", "left", "117", "66 .. 199"),  # its (min-max)
    ("Size", "steps per drive, min", "left", "66", None),
    ("Size", "steps per drive, max", "left", "199", None),
    ("Size", "rows", "straight", "54,847", None),
    ("Size", "drives", "straight", "400", None),
    ("Size", "steps per drive, mean", "straight", "137", "75 .. 199"),  # its (min-max)
    ("Size", "steps per drive, min", "straight", "75", None),
    ("Size", "steps per drive, max", "straight", "199", None),
    ("Size", "rows", "right", "46,588", None),
    ("Size", "drives", "right", "400", None),
    ("Size", "steps per drive, mean", "right", "116", "70 .. 188"),  # its (min-max)
    ("Size", "steps per drive, min", "right", "70", None),
    ("Size", "steps per drive, max", "right", "188", None),
    # Starts, every goal's drives together: ranges (min .. max), matched end by end.
    ("Starts", "start x", "all", "41.95 .. 42.95", None),
    ("Starts", "start heading - pi/2", "all", "-0.001 .. 0.001", None),  # "pi/2 +- 0.001"
    ("Starts", "start speed", "all", "0 .. 5", None),
    ("Starts", "start y", "all", "0 .. 77", None),
    ("Starts", "iy (the crossing)", "all", "30 .. 90", None),
    # "Every drive ends at its goal's exit": the spread is all of them.
    ("Starts", "drives ending at the goal's exit", "left", "100%", "100% .. 100%"),
    ("Starts", "drives ending at the goal's exit", "straight", "100%", "100% .. 100%"),
    ("Starts", "drives ending at the goal's exit", "right", "100%", "100% .. 100%"),
    # Steering table: share of steps per band; "m +- s" is the band's mean and its sd
    # (the spread of the values, not of the mean: each is a single number); the no-key sd
    # of the turns is printed as a range, which is its spread.
    ("Steering bands", "steering <= -0.3: share", "left", "3.3%", None),
    ("Steering bands", "steering <= -0.3: mean", "left", "-0.46", None),
    ("Steering bands", "steering <= -0.3: sd", "left", "0.07", None),
    ("Steering bands", "steering <= -0.3: share", "straight", "0.1%", None),
    ("Steering bands", "steering <= -0.3: share", "right", "25.4%", None),
    ("Steering bands", "steering <= -0.3: mean", "right", "-0.49", None),
    ("Steering bands", "steering <= -0.3: sd", "right", "0.06", None),
    ("Steering bands", "-0.3 < steering < -0.1: share", "left", "1.8%", None),
    ("Steering bands", "-0.3 < steering < -0.1: share", "straight", "0.0%", None),
    ("Steering bands", "-0.3 < steering < -0.1: share", "right", "0.9%", None),
    ("Steering bands", "|steering| <= 0.1: share", "left", "73.5%", None),
    ("Steering bands", "|steering| <= 0.1: sd", "left", "0.019 .. 0.034", "0.019 .. 0.034"),
    ("Steering bands", "|steering| <= 0.1: share", "straight", "99.9%", None),
    ("Steering bands", "|steering| <= 0.1: sd", "straight", "0.007", None),
    ("Steering bands", "|steering| <= 0.1: share", "right", "68.4%", None),
    ("Steering bands", "|steering| <= 0.1: sd", "right", "0.019 .. 0.034", "0.019 .. 0.034"),
    ("Steering bands", "0.1 < steering < 0.3: share", "left", "1.3%", None),
    ("Steering bands", "0.1 < steering < 0.3: share", "straight", "0.0%", None),
    ("Steering bands", "0.1 < steering < 0.3: share", "right", "1.2%", None),
    ("Steering bands", "steering >= 0.3: share", "left", "20.2%", None),
    ("Steering bands", "steering >= 0.3: mean", "left", "0.48", None),
    ("Steering bands", "steering >= 0.3: sd", "left", "0.07", None),
    ("Steering bands", "steering >= 0.3: share", "straight", "0.1%", None),
    ("Steering bands", "steering >= 0.3: share", "right", "4.1%", None),
    ("Steering bands", "steering >= 0.3: mean", "right", "0.47", None),
    ("Steering bands", "steering >= 0.3: sd", "right", "0.07", None),
    # Steering bullets.
    ("Steering", "steering range", "all", "-0.6 .. 0.6", None),  # min .. max, end by end
    ("Steering", "steering presses per drive", "left", "5.3", None),
    ("Steering", "steering presses per drive", "right", "4.0", None),
    ("Steering", "steering presses per drive", "straight", "0.09", None),
    ("Steering", "press length (steps), median", "left", "3", None),
    ("Steering", "press length (steps), median", "right", "3", None),
    ("Steering", "press length (steps), 90th percentile", "left", "15", None),
    ("Steering", "press length (steps), 90th percentile", "right", "27", None),
    ("Steering", "steps steering against the goal", "turns", "3% .. 4%", "3% .. 4%"),  # "3-4%"
    ("Steering", "turn onset y - iy, median", "left", "-5.2", "-25 .. -3"),  # its (10-90%)
    ("Steering", "turn onset y - iy, 10%", "left", "-25", None),
    ("Steering", "turn onset y - iy, 90%", "left", "-3", None),
    ("Steering", "turn onset y - iy, median", "right", "-10.3", "-20 .. -6"),  # its (10-90%)
    ("Steering", "turn onset y - iy, 10%", "right", "-20", None),
    ("Steering", "turn onset y - iy, 90%", "right", "-6", None),
    ("Steering", "speed at turn onset, median", "left", "6.1", None),
    ("Steering", "speed at turn onset, median", "right", "5.4", None),
    ("Steering", "largest |x - 42.45| per drive, median", "straight", "0.50", None),
    ("Steering", "largest |x - 42.45| per drive, 90th percentile", "straight", "1.18", None),
    ("Steering", "largest |x - 42.45| per drive, worst", "straight", "4.2", None),
    ("Steering", "largest |heading - pi/2| per drive, median", "straight", "0.014", None),
    ("Steering", "|change of steering| per step, median", "straight", "0.006", None),
    # "0.009-0.010 (turns)": a range, its own spread, for each turn.
    ("Steering", "|change of steering| per step, median", "left", "0.009 .. 0.010", "0.009 .. 0.010"),
    ("Steering", "|change of steering| per step, median", "right", "0.009 .. 0.010", "0.009 .. 0.010"),
    ("Steering", "lag-1 correlation of steering", "straight", "0.44", None),
    # Paths: "spans 0.5 .. 3.6 (5-95%, median 2.3)": the median's spread is its 5-95%.
    ("Paths", "y - iy at x = 20, 5%", "left", "0.5", None),
    ("Paths", "y - iy at x = 20, median", "left", "2.3", "0.5 .. 3.6"),
    ("Paths", "y - iy at x = 20, 95%", "left", "3.6", None),
    ("Paths", "y - iy at x = 60, 5%", "right", "-3.4", None),
    ("Paths", "y - iy at x = 60, median", "right", "-2.1", "-3.4 .. -0.9"),
    ("Paths", "y - iy at x = 60, 95%", "right", "-0.9", None),
    ("Paths", "first lane departure y - iy, median", "left", "-2.4", None),
    ("Paths", "first lane departure y - iy, median", "right", "-4.3", None),
    ("Paths", "first lane departure y - iy, 5%", "left", "-32", None),
    ("Paths", "first lane departure y - iy, 5%", "right", "-15", None),
    # Throttle table, read as the steering table.
    ("Throttle bands", "throttle > 1: share", "left", "51%", None),
    ("Throttle bands", "throttle > 1: mean", "left", "1.47", None),
    ("Throttle bands", "throttle > 1: sd", "left", "0.19", None),
    ("Throttle bands", "throttle > 1: share", "straight", "62%", None),
    ("Throttle bands", "throttle > 1: mean", "straight", "1.49", None),
    ("Throttle bands", "throttle > 1: sd", "straight", "0.18", None),
    ("Throttle bands", "throttle > 1: share", "right", "53%", None),
    ("Throttle bands", "throttle > 1: mean", "right", "1.48", None),
    ("Throttle bands", "throttle > 1: sd", "right", "0.18", None),
    ("Throttle bands", "0.3 < throttle <= 1: share", "left", "7.5%", None),
    ("Throttle bands", "0.3 < throttle <= 1: mean", "left", "0.52", None),
    ("Throttle bands", "0.3 < throttle <= 1: share", "straight", "3.5%", None),
    ("Throttle bands", "0.3 < throttle <= 1: mean", "straight", "0.50", None),
    ("Throttle bands", "0.3 < throttle <= 1: share", "right", "6.5%", None),
    ("Throttle bands", "0.3 < throttle <= 1: mean", "right", "0.48", None),
    ("Throttle bands", "|throttle| <= 0.3: share", "left", "35%", None),
    ("Throttle bands", "|throttle| <= 0.3: sd", "left", "0.16", None),
    ("Throttle bands", "|throttle| <= 0.3: share", "straight", "22%", None),
    ("Throttle bands", "|throttle| <= 0.3: sd", "straight", "0.17", None),
    ("Throttle bands", "|throttle| <= 0.3: share", "right", "33%", None),
    ("Throttle bands", "|throttle| <= 0.3: sd", "right", "0.16", None),
    ("Throttle bands", "-1 <= throttle < -0.3: share", "left", "5.0%", None),
    ("Throttle bands", "-1 <= throttle < -0.3: mean", "left", "-0.43", None),
    ("Throttle bands", "-1 <= throttle < -0.3: share", "straight", "2.8%", None),
    ("Throttle bands", "-1 <= throttle < -0.3: mean", "straight", "-0.48", None),
    ("Throttle bands", "-1 <= throttle < -0.3: share", "right", "5.0%", None),
    ("Throttle bands", "-1 <= throttle < -0.3: mean", "right", "-0.44", None),
    ("Throttle bands", "throttle < -1: share", "left", "1.7%", None),
    ("Throttle bands", "throttle < -1: mean", "left", "-1.41", None),
    ("Throttle bands", "throttle < -1: sd", "left", "0.20", None),
    ("Throttle bands", "throttle < -1: share", "straight", "10%", None),
    ("Throttle bands", "throttle < -1: mean", "straight", "-1.46", None),
    ("Throttle bands", "throttle < -1: sd", "straight", "0.19", None),
    ("Throttle bands", "throttle < -1: share", "right", "3.2%", None),
    ("Throttle bands", "throttle < -1: mean", "right", "-1.45", None),
    ("Throttle bands", "throttle < -1: sd", "right", "0.20", None),
    # Throttle bullets.
    ("Throttle", "throttle range", "all", "-1.8 .. 1.8", None),  # min .. max, end by end
    # "noise about 0.18-0.23 around each key level": a range, its own spread, per level.
    ("Throttle", "throttle noise about the key level 1.5", "all", "0.18 .. 0.23", "0.18 .. 0.23"),
    ("Throttle", "throttle noise about the key level 0", "all", "0.18 .. 0.23", "0.18 .. 0.23"),
    ("Throttle", "throttle noise about the key level -1.5", "all", "0.18 .. 0.23", "0.18 .. 0.23"),
    ("Throttle", "|change of throttle| per step, median", "all", "0.19", None),
    ("Throttle", "lag-1 correlation of throttle", "all", "0.92", None),
    # Braking bullets.
    ("Braking", "brake presses per drive", "left", "0.8", None),
    ("Braking", "brake presses per drive", "straight", "1.6", None),
    ("Braking", "brake presses per drive", "right", "0.55", None),
    ("Braking", "drives braking at least once", "left", "29%", None),
    ("Braking", "drives braking at least once", "straight", "80%", None),
    ("Braking", "drives braking at least once", "right", "34%", None),
    # "y - iy about -24 .. -8 (median -15 left, -12 straight, -19 right)": each median's
    # spread is that range; the range itself is read as every goal's 10% .. 90%.
    ("Braking", "y - iy at brake onset, median", "left", "-15", "-24 .. -8"),
    ("Braking", "y - iy at brake onset, median", "straight", "-12", "-24 .. -8"),
    ("Braking", "y - iy at brake onset, median", "right", "-19", "-24 .. -8"),
    ("Braking", "y - iy at brake onset, 10% .. 90%", "all", "-24 .. -8", None),
    ("Braking", "speed at brake onset, 10% .. 90%", "all", "5 .. 8", None),  # "at 5-8 m/s"
    # "About 4-5% of drives": a range, its own spread.
    ("Braking", "drives slowing below 0.5 m/s after their first second", "all", "4% .. 5%",
     "4% .. 5%"),
    # Speed table: the median's spread is the row's 5% .. 95%, the crossing median's its
    # (10-90%); the other cells are single numbers.
    ("Speed", "speed, 5%", "left", "1.8", None),
    ("Speed", "speed, median", "left", "6.4", "1.8 .. 10.3"),
    ("Speed", "speed, 95%", "left", "10.3", None),
    ("Speed", "speed, max", "left", "15.4", None),
    ("Speed", "speed at the crossing, median", "left", "6.7", "4.9 .. 9.4"),
    ("Speed", "speed at the crossing, 10%", "left", "4.9", None),
    ("Speed", "speed at the crossing, 90%", "left", "9.4", None),
    ("Speed", "speed, 5%", "straight", "1.8", None),
    ("Speed", "speed, median", "straight", "6.2", "1.8 .. 12.4"),
    ("Speed", "speed, 95%", "straight", "12.4", None),
    ("Speed", "speed, max", "straight", "17.3", None),
    ("Speed", "speed at the crossing, median", "straight", "5.6", "4.6 .. 8.5"),
    ("Speed", "speed at the crossing, 10%", "straight", "4.6", None),
    ("Speed", "speed at the crossing, 90%", "straight", "8.5", None),
    ("Speed", "speed, 5%", "right", "1.9", None),
    ("Speed", "speed, median", "right", "5.8", "1.9 .. 9.5"),
    ("Speed", "speed, 95%", "right", "9.5", None),
    ("Speed", "speed, max", "right", "12.2", None),
    ("Speed", "speed at the crossing, median", "right", "5.7", "4.2 .. 8.1"),
    ("Speed", "speed at the crossing, 10%", "right", "4.2", None),
    ("Speed", "speed at the crossing, 90%", "right", "8.1", None),
]

STEERING_BANDS = [  # (name, test): the document's bands; a boundary value goes as written
    ("steering <= -0.3", lambda s: s <= -0.3),
    ("-0.3 < steering < -0.1", lambda s: (s > -0.3) & (s < -0.1)),
    ("|steering| <= 0.1", lambda s: np.abs(s) <= 0.1),
    ("0.1 < steering < 0.3", lambda s: (s > 0.1) & (s < 0.3)),
    ("steering >= 0.3", lambda s: s >= 0.3),
]
THROTTLE_BANDS = [  # "> 1", "0.3 .. 1", "-0.3 .. 0.3", "-1 .. -0.3", "< -1" (boundaries: ours)
    ("throttle > 1", lambda t: t > 1.0),
    ("0.3 < throttle <= 1", lambda t: (t > 0.3) & (t <= 1.0)),
    ("|throttle| <= 0.3", lambda t: np.abs(t) <= 0.3),
    ("-1 <= throttle < -0.3", lambda t: (t >= -1.0) & (t < -0.3)),
    ("throttle < -1", lambda t: t < -1.0),
]


# ---- measuring ----------------------------------------------------------------------------
def runs(mask) -> tuple[np.ndarray, np.ndarray]:
    """Start indices and lengths of the runs of consecutive True in a 1-D mask."""
    padded = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    starts, ends = edges[0::2], edges[1::2]
    return starts, ends - starts


def _first(mask) -> int | None:
    hits = np.flatnonzero(mask)
    return int(hits[0]) if len(hits) else None


def _percentile(values, q) -> float:
    values = np.asarray(values, dtype=np.float64)
    return float(np.percentile(values, q)) if len(values) else math.nan


def _mean(values) -> float:
    return float(np.mean(values)) if len(values) else math.nan


def _sd(values) -> float:  # the population sd of the values (ddof 0); nan for none
    return float(np.std(values)) if len(values) else math.nan


def _lag1_correlation(drives, column) -> float:
    """Pearson correlation of (value at t, value at t + 1), the pairs of every drive pooled
    (no pair spans two drives; the pooled mean is used, not each drive's)."""
    a = np.concatenate([d[:-1, column] for d in drives]) if drives else np.empty(0)
    b = np.concatenate([d[1:, column] for d in drives]) if drives else np.empty(0)
    if len(a) < 2 or np.std(a) == 0 or np.std(b) == 0:
        return math.nan
    return float(np.corrcoef(a, b)[0, 1])


def _y_at_x(drive, x_cut: float, leftward: bool) -> float:
    """y - iy where the drive first reaches x = x_cut (linear between the two rows either
    side of it); nan if it never does."""
    x, y = drive[:, X], drive[:, Y]
    i = _first(x <= x_cut if leftward else x >= x_cut)
    if i is None:
        return math.nan
    if i == 0 or x[i] == x[i - 1]:
        return float(y[i] - drive[i, IY])
    fraction = (x_cut - x[i - 1]) / (x[i] - x[i - 1])
    return float(y[i - 1] + fraction * (y[i] - y[i - 1]) - drive[i, IY])


def crossing_step(drive) -> int:
    """The step "at the crossing": the first with y >= iy. A right turn never gets there (it
    turns into the eastbound lane, whose centre is 2.45 m short of iy), yet the document
    gives its speed at the crossing: for a drive that never reaches y >= iy we take the step
    nearest the crossing, the one with the smallest |y - iy| (our reading, not the
    document's words)."""
    i = _first(drive[:, Y] >= drive[:, IY])
    return i if i is not None else int(np.argmin(np.abs(drive[:, Y] - drive[:, IY])))


def measure(drives_by_goal: dict[str, list[np.ndarray]]) -> dict[tuple[str, str], object]:
    """Every statistic of FIGURES, measured on the given drives: {(statistic, goal): value},
    a float (nan where nothing can be measured) or, for a range, a (low, high) pair.

    drives_by_goal: {goal: [drive, ...]}, each drive an (n, 7) array of rows
    [x, y, speed, heading, iy, steering, throttle], 0.1 s apart. Goals may be missing."""
    out: dict[tuple[str, str], object] = {}
    everything = [d for g in GOALS for d in drives_by_goal.get(g, [])]
    brake_y, brake_speed, slowed = [], [], []
    for goal in GOALS:
        drives = [np.asarray(d, dtype=np.float64) for d in drives_by_goal.get(goal, [])]
        if not drives:
            continue
        lengths = np.array([len(d) for d in drives])
        rows = np.concatenate(drives)
        steering, throttle, speed = rows[:, STEERING], rows[:, THROTTLE], rows[:, SPEED]

        out["rows", goal] = float(len(rows))
        out["drives", goal] = float(len(drives))
        out["steps per drive, mean", goal] = float(lengths.mean())
        out["steps per drive, min", goal] = float(lengths.min())
        out["steps per drive, max", goal] = float(lengths.max())
        # "ends at its goal's exit": the drive's last row is past the exit line
        out["drives ending at the goal's exit", goal] = _mean(
            [bool(EXITS[goal](d[-1, X], d[-1, Y])) for d in drives])

        for name, band in STEERING_BANDS:
            inside = steering[band(steering)]
            out[f"{name}: share", goal] = len(inside) / len(rows)
            out[f"{name}: mean", goal] = _mean(inside)
            out[f"{name}: sd", goal] = _sd(inside)
        for name, band in THROTTLE_BANDS:
            inside = throttle[band(throttle)]
            out[f"{name}: share", goal] = len(inside) / len(rows)
            out[f"{name}: mean", goal] = _mean(inside)
            out[f"{name}: sd", goal] = _sd(inside)

        # A press: a run of consecutive steps with |steering| > 0.3 (either direction).
        press_counts, press_lengths, onset_y, onset_speed = [], [], [], []
        brake_counts, goal_brake_y, departure_y, crossing_speed, path_y = [], [], [], [], []
        for d in drives:
            starts, run_lengths = runs(np.abs(d[:, STEERING]) > KEY)
            press_counts.append(len(starts))
            press_lengths.extend(run_lengths.tolist())
            if len(starts):  # turn onset: the first step with |steering| > 0.3
                onset_y.append(d[starts[0], Y] - d[starts[0], IY])
                onset_speed.append(d[starts[0], SPEED])
            # A brake press: a run with throttle < -1; where it happens is its first step.
            starts, _ = runs(d[:, THROTTLE] < BRAKE)
            brake_counts.append(len(starts))
            goal_brake_y.extend((d[starts, Y] - d[starts, IY]).tolist())
            brake_speed.extend(d[starts, SPEED].tolist())
            # "after their first second": any step from t = 1.0 s on (row 10 on)
            slowed.append(bool(np.any(d[int(round(1.0 / STEP)):, SPEED] < 0.5)))
            i = _first(np.abs(d[:, X] - RIGHT_LANE_X) > LANE_HALF_WIDTH)
            if i is not None:
                departure_y.append(d[i, Y] - d[i, IY])
            crossing_speed.append(d[crossing_step(d), SPEED])
            if goal in PATH_X:
                path_y.append(_y_at_x(d, PATH_X[goal], leftward=goal == "left"))

        out["steering presses per drive", goal] = _mean(press_counts)
        out["press length (steps), median", goal] = _percentile(press_lengths, 50)
        out["press length (steps), 90th percentile", goal] = _percentile(press_lengths, 90)
        for label, q in (("median", 50), ("10%", 10), ("90%", 90)):
            out[f"turn onset y - iy, {label}", goal] = _percentile(onset_y, q)
        out["speed at turn onset, median", goal] = _percentile(onset_speed, 50)

        drift = [np.abs(d[:, X] - RIGHT_LANE_X).max() for d in drives]
        out["largest |x - 42.45| per drive, median", goal] = _percentile(drift, 50)
        out["largest |x - 42.45| per drive, 90th percentile", goal] = _percentile(drift, 90)
        out["largest |x - 42.45| per drive, worst", goal] = float(np.max(drift))
        out["largest |heading - pi/2| per drive, median", goal] = _percentile(
            [np.abs(d[:, HEADING] - np.pi / 2).max() for d in drives], 50)
        out["|change of steering| per step, median", goal] = _percentile(
            np.concatenate([np.abs(np.diff(d[:, STEERING])) for d in drives]), 50)
        out["lag-1 correlation of steering", goal] = _lag1_correlation(drives, STEERING)

        if goal in PATH_X:
            path_y = np.asarray(path_y)
            path_y = path_y[np.isfinite(path_y)]  # drives that never reach the cut: left out
            cut = f"y - iy at x = {PATH_X[goal]:g}"
            for label, q in (("5%", 5), ("median", 50), ("95%", 95)):
                out[f"{cut}, {label}", goal] = _percentile(path_y, q)
        out["first lane departure y - iy, median", goal] = _percentile(departure_y, 50)
        out["first lane departure y - iy, 5%", goal] = _percentile(departure_y, 5)

        out["brake presses per drive", goal] = _mean(brake_counts)
        out["drives braking at least once", goal] = _mean(np.array(brake_counts) > 0)
        out["y - iy at brake onset, median", goal] = _percentile(goal_brake_y, 50)
        brake_y.extend(goal_brake_y)

        for label, q in (("5%", 5), ("median", 50), ("95%", 95)):
            out[f"speed, {label}", goal] = _percentile(speed, q)
        out["speed, max", goal] = float(speed.max())
        for label, q in (("median", 50), ("10%", 10), ("90%", 90)):
            out[f"speed at the crossing, {label}", goal] = _percentile(crossing_speed, q)

    if not everything:
        return out
    everything = [np.asarray(d, dtype=np.float64) for d in everything]
    rows = np.concatenate(everything)
    starts = np.stack([d[0] for d in everything])
    out["start x", "all"] = (float(starts[:, X].min()), float(starts[:, X].max()))
    heading = starts[:, HEADING] - np.pi / 2
    out["start heading - pi/2", "all"] = (float(heading.min()), float(heading.max()))
    out["start speed", "all"] = (float(starts[:, SPEED].min()), float(starts[:, SPEED].max()))
    out["start y", "all"] = (float(starts[:, Y].min()), float(starts[:, Y].max()))
    out["iy (the crossing)", "all"] = (float(starts[:, IY].min()), float(starts[:, IY].max()))
    out["steering range", "all"] = (float(rows[:, STEERING].min()), float(rows[:, STEERING].max()))
    out["throttle range", "all"] = (float(rows[:, THROTTLE].min()), float(rows[:, THROTTLE].max()))

    # "3-4% of steps in a turn steer against the goal": left and right drives' steps pooled.
    against = total = 0
    for goal, wrong in (("left", lambda s: s <= -0.3), ("right", lambda s: s >= 0.3)):
        for d in drives_by_goal.get(goal, []):
            against += int(np.sum(wrong(np.asarray(d)[:, STEERING])))
            total += len(d)
    out["steps steering against the goal", "turns"] = against / total if total else math.nan

    # Noise "around each key level": throttle minus the key level it lies nearest to (-1.5,
    # 0 or 1.5, split at -0.75 and 0.75), its sd over the steps nearest each level.
    throttle = rows[:, THROTTLE]
    levels = np.asarray(KEY_LEVELS)
    nearest = np.argmin(np.abs(throttle[:, None] - levels[None, :]), axis=1)
    for k, level in enumerate(KEY_LEVELS):
        out[f"throttle noise about the key level {level:g}", "all"] = _sd(
            throttle[nearest == k] - level)
    out["|change of throttle| per step, median", "all"] = _percentile(
        np.concatenate([np.abs(np.diff(d[:, THROTTLE])) for d in everything]), 50)
    out["lag-1 correlation of throttle", "all"] = _lag1_correlation(everything, THROTTLE)

    out["y - iy at brake onset, 10% .. 90%", "all"] = (
        _percentile(brake_y, 10), _percentile(brake_y, 90))
    out["speed at brake onset, 10% .. 90%", "all"] = (
        _percentile(brake_speed, 10), _percentile(brake_speed, 90))
    out["drives slowing below 0.5 m/s after their first second", "all"] = _mean(slowed)
    return out


# ---- comparing ------------------------------------------------------------------------------
@dataclass
class Figure:
    """One of the document's figures, parsed: values (one, or two for a range), whether it
    is a share (printed as a percentage) and the digits it is printed with."""
    values: tuple[float, ...]
    share: bool
    decimals: int

    @property
    def slack(self) -> float:  # half a unit in the last printed digit
        return 0.5 * 10.0 ** -self.decimals / (100.0 if self.share else 1.0)


def parse_figure(text: str) -> Figure:
    """'46,968' -> 46968; '3.3%' -> 0.033 (a share, 1 decimal); '-25 .. -3' -> a range."""
    parts = [p.strip() for p in text.split("..")]
    share = all(p.endswith("%") for p in parts)
    numbers = [p.rstrip("%").replace(",", "") for p in parts]
    decimals = max(len(n.split(".")[1]) if "." in n else 0 for n in numbers)
    scale = 100.0 if share else 1.0
    return Figure(tuple(float(n) / scale for n in numbers), share, decimals)


def window(course: Figure, spread: Figure | None) -> list[tuple[float, float]]:
    """The accepted values, one (low, high) per value of ours (two for a range)."""
    if spread is not None:
        slack = max(course.slack, spread.slack)
        return [(spread.values[0] - slack, spread.values[-1] + slack)]
    if len(course.values) == 2:  # a range against a range: each end near its own
        width = course.values[1] - course.values[0]
        allowance = INTERVAL_TOLERANCE * width + course.slack
        return [(v - allowance, v + allowance) for v in course.values]
    value = course.values[0]
    allowance = max(RELATIVE_TOLERANCE * abs(value), SHARE_FLOOR if course.share else 0.0)
    allowance += course.slack
    return [(value - allowance, value + allowance)]


def verdict(ours, course: Figure, spread: Figure | None) -> bool:
    """Whether ours (a number, or a (low, high) pair for a range) lands: see the top."""
    values = list(ours) if isinstance(ours, tuple) else [ours]
    bounds = window(course, spread)
    if spread is None and len(course.values) == 2 and len(values) == 1:  # a range figure
        bounds = [(course.values[0] - course.slack, course.values[1] + course.slack)]
    if len(values) != len(bounds) or not all(np.isfinite(values)):
        return False
    return all(low <= v <= high for v, (low, high) in zip(values, bounds))


def _format(value, figure: Figure) -> str:
    if isinstance(value, tuple):
        return " .. ".join(_format(v, figure) for v in value)
    if value is None or not np.isfinite(value):
        return "n/a"
    if figure.share:
        return f"{100 * value:.{figure.decimals + 1}f}%"
    if figure.decimals == 0 and float(value).is_integer():
        return f"{value:.0f}"
    return f"{value:.{figure.decimals + 1}f}"


def _format_window(course: Figure, spread: Figure | None, spread_text: str | None) -> str:
    if spread is not None:
        return spread_text
    if len(course.values) == 2:
        return f"ends +-{100 * INTERVAL_TOLERANCE:.0f}% of width"
    floor = f", >= {100 * SHARE_FLOOR:g} pt" if course.share else ""
    return f"+-{100 * RELATIVE_TOLERANCE:.0f}%{floor}"


@dataclass
class Row:
    section: str
    statistic: str
    goal: str
    ours: object  # float, or (low, high) for a range; nan where it cannot be measured
    course: str  # as the document prints it
    within: str  # the window ours must lie in, in words
    ok: bool

    def ours_text(self) -> str:
        return _format(self.ours, parse_figure(self.course))


def drive_statistics(drives_by_goal: dict[str, list[np.ndarray]]) -> list[Row]:
    """FIGURES row by row: the statistic measured on these drives, the course's figure, and
    whether ours lands within the course's spread."""
    measured = measure(drives_by_goal)
    result = []
    for section, statistic, goal, course_text, spread_text in FIGURES:
        course = parse_figure(course_text)
        spread = parse_figure(spread_text) if spread_text else None
        ours = measured.get((statistic, goal), math.nan)
        result.append(Row(section, statistic, goal, ours, course_text,
                          _format_window(course, spread, spread_text),
                          verdict(ours, course, spread)))
    return result


def load_drives(data_dir: str) -> dict[str, list[np.ndarray]]:
    """Each goal's drives from <data_dir>/intersection_<goal>.npy. A UserError where a file
    is missing (its message names the command that makes it) or has the wrong shape."""
    drives = {}
    for goal in GOALS:
        path = data_path("intersection", goal, data_dir)
        if not os.path.exists(path):
            raise UserError(
                f"no demonstrations at {path}: make them with `python collect_data.py "
                f"--scenario intersection --goal {goal} --out {data_dir}`")
        data = np.load(path)
        if data.ndim != 2 or data.shape[1] != 7:
            raise UserError(f"{path} has shape {data.shape}: expected rows of 7 columns "
                             "[x, y, speed, heading, iy, steering, throttle]")
        drives[goal] = split_drives("intersection", data)
    return drives
