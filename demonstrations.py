"""Making a person's keyboard drives fit to imitate (the intersection's demonstrations).

Behaviour cloning on people's drives fails in two known ways, measured on the course's
human files and on our simulated keyboard human (docs/answers.md, Problem 2):

- the car stops for no reason: it copies waiting and braking whose reasons (a doubt, a
  look at the pedestrians) no observation shows;
- it drifts sideways and crashes or misses its target: people let the car wander within
  the lane and correct it only now and then, so the demonstrations hardly show what to do
  once the heading is off; a policy that is a little off drifts into states the data never
  visited and steers on from there as if it were already turning.

`learnable_drives` is what fixes them, within behaviour cloning (data handling only; the
networks and losses stay the assignment's): drop what no observation explains, mirror what
is symmetric, and add recovery examples for the states a policy drifts into.
"""
from __future__ import annotations

import numpy as np

import utils
from carlo.experts import HALF_WHEELBASE
from carlo.scenarios.base import KEYBOARD_THROTTLE_LIMIT
from carlo.scenarios.intersection import RIGHT_LANE_X, IntersectionScenario

STOP_SPEED = 0.5  # m/s: a drive this slow after its first second stopped on purpose
FIRST_SECOND = 10  # steps
KEY_LEVELS = np.array([utils.steering_lims["intersection"], KEYBOARD_THROTTLE_LIMIT])  # 0.5, 1.5
# More than this far before the crossing (y - iy < -25 m) people only keep their lane,
# whatever their goal: the braking and the set-up of a turn (a right turn's swing out, the
# first taps) come later.
FAR_BEFORE_CROSSING = 25.0
# Recovery examples: a copy of a lane-keeping row with the heading turned by up to
# RECOVERY_HEADING (about 9 degrees) either way, labelled with the person's steering plus
# the steering that turns the car back within RECOVERY_TIME (as NVIDIA's PilotNet labels
# its shifted and rotated camera views). RECOVERY_SHARE of those rows get one.
RECOVERY_HEADING = 0.15  # rad
RECOVERY_TIME = 1.0  # s
RECOVERY_SHARE = 0.5
RECOVERY_MIN_SPEED = 1.0  # m/s: below it the label is that of 1 m/s (and clipped)
# The rows' columns: the observation's (carlo's names), then the action.
X, Y, SPEED, HEADING, INTERSECTION_Y = (IntersectionScenario.column(name) for name in
                                        ("x", "y", "speed", "heading", "intersection_y"))
STEERING, THROTTLE = IntersectionScenario.observation_size + np.arange(2)
# The recipe's parts, each of which an ablation may leave out (`--without`).
PARTS = ("stops", "waiting", "mirror", "recovery")


def learnable_drives(x_train: np.ndarray, y_train: np.ndarray, goal: str,
                     rng: np.random.Generator, without=()):
    """One goal's intersection demonstrations made fit to imitate: returns
    ({"x_train", "y_train"}, a one-line note of what was done). `without` names PARTS to
    leave out, for ablations ("stops", "waiting", "mirror", "recovery", in the order below);
    the random draws stay the same either way.

    - Drives that come almost to a stop after their first second (and then go on) are
      left out: the person waited for a reason no observation shows, and a policy that
      copies it may stand still for ever.
    - The rows before a drive's first key press are left out: the person was still
      finding the keys.
    - Lane keeping (all of a straight drive, and every row far before the crossing) is
      the same task mirrored about the line the drives keep (their median x there; the
      lane's centre for people): half of those rows, drawn at random, are learnt mirrored
      (x and heading reflected, steering negated), which leaves no side to drift to.
    - Recovery copies of RECOVERY_SHARE of the lane-keeping rows: the heading turned, the
      steering that turns it back added to the label.
    """
    rows = np.concatenate([x_train, y_train], axis=1).astype(np.float64)
    drives = utils.split_drives("intersection", rows)
    kept, stopped = [], 0
    unknown = sorted(set(without) - set(PARTS))
    if unknown:
        raise ValueError(f"unknown part(s) {', '.join(unknown)} of the recipe: choose from {', '.join(PARTS)}")
    for drive in drives:
        if "stops" not in without and np.any(drive[FIRST_SECOND:, SPEED] < STOP_SPEED):
            stopped += 1
            continue
        pressed = np.flatnonzero(np.any(np.abs(drive[:, STEERING:]) > KEY_LEVELS / 2, axis=1))
        if "waiting" not in without:
            drive = drive[pressed[0]:] if len(pressed) else drive[:0]
        kept.append(drive)
    waiting = sum(len(d) for d in drives) - sum(len(d) for d in kept)
    rows = np.concatenate(kept) if kept else rows[:0]
    lane_keeping = (rows[:, Y] - rows[:, INTERSECTION_Y] < -FAR_BEFORE_CROSSING) | (goal == "straight")
    # The axis is the line the demonstrator keeps there: the lane's centre for people; our
    # path tracker keeps 1 m left of it before a right turn.
    centre = float(np.median(rows[lane_keeping, X])) if lane_keeping.any() else RIGHT_LANE_X
    flipped = lane_keeping & (rng.random(len(rows)) < 0.5) & ("mirror" not in without)
    rows[flipped] = mirror(rows[flipped], centre)
    recoveries = recovery(rows[lane_keeping & (rng.random(len(rows)) < RECOVERY_SHARE)], rng)
    if "recovery" in without:
        recoveries = recoveries[:0]
    rows = np.concatenate([rows, recoveries])
    note = (f"{len(kept)} of {len(drives)} drives ({stopped} that stop on the way left out), "
            f"{waiting} rows before the first key or of stopping drives left out, "
            f"{int(flipped.sum())} rows mirrored, {len(recoveries)} recovery rows added")
    n_obs = x_train.shape[1]
    return {"x_train": rows[:, :n_obs].astype(np.float32),
            "y_train": rows[:, n_obs:].astype(np.float32)}, note


def mirror(rows: np.ndarray, centre: float = RIGHT_LANE_X) -> np.ndarray:
    """The rows reflected about the line x = centre (default: the northbound lane's centre):
    x and heading mirrored, steering negated (throttle, speed and the crossing stay)."""
    mirrored = rows.copy()
    mirrored[:, X] = 2 * centre - rows[:, X]
    mirrored[:, HEADING] = np.mod(np.pi - rows[:, HEADING], 2 * np.pi)
    mirrored[:, STEERING] = -rows[:, STEERING]
    return mirrored


def recovery(rows: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Copies of the rows with the heading turned by e ~ U(-RECOVERY_HEADING,
    RECOVERY_HEADING) and the steering label changed by the amount that turns the car back
    by e within RECOVERY_TIME: the bicycle model turns at speed / lr * sin(beta), with
    tan(beta) = tan(steering) / 2, about speed * steering / (2 lr) for small angles."""
    turned = rows.copy()
    error = rng.uniform(-RECOVERY_HEADING, RECOVERY_HEADING, len(rows))
    turned[:, HEADING] = np.mod(rows[:, HEADING] + error, 2 * np.pi)
    speed = np.maximum(rows[:, SPEED], RECOVERY_MIN_SPEED)
    correction = 2 * HALF_WHEELBASE * error / (speed * RECOVERY_TIME)
    turned[:, STEERING] = np.clip(rows[:, STEERING] - correction, -KEY_LEVELS[0], KEY_LEVELS[0])
    return turned
