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
networks and losses stay the assignment's): drop what no observation explains, and add
recovery examples for the states a policy drifts into (turned off course, moved sideways).
"""
from __future__ import annotations

import numpy as np

import utils
from carlo.experts import HALF_WHEELBASE, wrap_angle
from carlo.scenarios.base import KEYBOARD_THROTTLE_LIMIT
from carlo.scenarios.intersection import IntersectionScenario

STOP_SPEED = 0.5  # m/s: a drive this slow a second after its first key stopped on purpose
FIRST_SECOND = 10  # steps: the car's pick-up after the first key
KEY_LEVELS = np.array([utils.steering_lims["intersection"], KEYBOARD_THROTTLE_LIMIT])  # 0.5, 1.5
# More than this far before the crossing (y - iy < -25 m) people only keep their lane,
# whatever their goal: the braking and the set-up of a turn (a right turn's swing out, the
# first taps) come later.
FAR_BEFORE_CROSSING = 25.0
# Nearer, up to the crossing's middle, a turning drive still heads up its lane until the
# turn is under way (within APPROACH_HEADING of north). A policy that begins its turn a
# little early is off the person's path there, and copies of those rows teach it to get
# back onto the path instead of cutting the corner (into the corner pedestrian, going right).
APPROACH_HEADING = 0.3  # rad, about 17 degrees
# Recovery examples: a copy of a lane-keeping row with the heading turned by up to
# RECOVERY_HEADING (about 9 degrees) either way and the car moved sideways by up to
# RECOVERY_SHIFT, labelled with the person's steering plus the steering that turns the car
# back within RECOVERY_TIME and heads it back to the person's path SHIFT_LOOKAHEAD seconds
# ahead (as NVIDIA's PilotNet labels its shifted and rotated camera views). People's
# straight drives hardly steer (the course's person: 0.09 presses per drive), so their
# own rows say nothing of how to get back. Two sets of copies: RECOVERY_SHARE of the rows
# get one turned, another RECOVERY_SHARE one turned and moved.
RECOVERY_HEADING = 0.15  # rad
RECOVERY_SHIFT = 1.5  # m: a drifting car may be anywhere in its lane (its centre within
# 1.2 m of the lane's centre) and a little beyond, wherever the person was
RECOVERY_TIME = 1.0  # s
SHIFT_LOOKAHEAD = 2.0  # s
RECOVERY_SHARE = 0.5
RECOVERY_MIN_SPEED = 1.0  # m/s: below it the label is that of 1 m/s (and clipped)
# The rows' columns: the observation's (carlo's names), then the action.
X, Y, SPEED, HEADING, INTERSECTION_Y = (IntersectionScenario.column(name) for name in
                                        ("x", "y", "speed", "heading", "intersection_y"))
STEERING, THROTTLE = IntersectionScenario.observation_size + np.arange(2)
# The recipe's parts, each of which an ablation may leave out (`--without`).
PARTS = ("stops", "waiting", "recovery", "shift")


def learnable_drives(x_train: np.ndarray, y_train: np.ndarray, goal: str,
                     rng: np.random.Generator, without=()):
    """One goal's intersection demonstrations made fit to imitate: returns
    ({"x_train", "y_train"}, a one-line note of what was done). `without` names PARTS to
    leave out, for ablations (PARTS, in the order below); the random draws stay the same
    either way.

    - Drives that come almost to a stop after they got going (a second after their first
      key; then go on) are left out: the person waited for a reason no observation shows,
      and a policy that copies it may stand still for ever. A slow start is no stop.
    - The rows before a drive's first key press are left out: the person was still
      finding the keys.
    - Recovery copies of the lane-keeping rows (all of a straight drive, every row far
      before the crossing, and a turning drive's rows before the crossing's middle while
      it heads up the lane), two sets of a random RECOVERY_SHARE each: the heading turned;
      the heading turned and the car moved sideways ("shift"). The steering that brings
      the car back is added to the label.
    """
    rows = np.concatenate([x_train, y_train], axis=1).astype(np.float64)
    drives = utils.split_drives("intersection", rows)
    kept, stopped = [], 0
    unknown = sorted(set(without) - set(PARTS))
    if unknown:
        raise ValueError(f"unknown part(s) {', '.join(unknown)} of the recipe: choose from {', '.join(PARTS)}")
    for drive in drives:
        pressed = np.flatnonzero(np.any(np.abs(drive[:, STEERING:]) > KEY_LEVELS / 2, axis=1))
        moving_from = (pressed[0] if len(pressed) else 0) + FIRST_SECOND
        if "stops" not in without and np.any(drive[moving_from:, SPEED] < STOP_SPEED):
            stopped += 1
            continue
        if "waiting" not in without:
            drive = drive[pressed[0]:] if len(pressed) else drive[:0]
        kept.append(drive)
    waiting = sum(len(d) for d in drives) - sum(len(d) for d in kept)
    rows = np.concatenate(kept) if kept else rows[:0]
    y_rel = rows[:, Y] - rows[:, INTERSECTION_Y]
    heading_off_north = np.abs(wrap_angle(rows[:, HEADING] - np.pi / 2))
    lane_keeping = ((y_rel < -FAR_BEFORE_CROSSING) | (goal == "straight")
                    | ((y_rel < 0) & (heading_off_north < APPROACH_HEADING)))
    # Two sets of copies, each of a random RECOVERY_SHARE of the lane-keeping rows: one
    # turned, one turned and moved (a drifting car is off in heading and position at once).
    turned = recovery(rows[lane_keeping & (rng.random(len(rows)) < RECOVERY_SHARE)], rng)
    turned_too = recovery(rows[lane_keeping & (rng.random(len(rows)) < RECOVERY_SHARE)], rng)
    moved = shifted(turned_too, rng)
    recoveries = np.concatenate([turned, turned_too if "shift" in without else moved])
    if "recovery" in without:
        recoveries = recoveries[:0]
    rows = np.concatenate([rows, recoveries])
    note = (f"{len(kept)} of {len(drives)} drives ({stopped} that stop on the way left out), "
            f"{waiting} rows before the first key or of stopping drives left out, "
            f"{len(recoveries)} recovery rows added")
    n_obs = x_train.shape[1]
    return {"x_train": rows[:, :n_obs].astype(np.float32),
            "y_train": rows[:, n_obs:].astype(np.float32)}, note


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


def shifted(rows: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Copies of the rows moved sideways by d ~ U(-RECOVERY_SHIFT, RECOVERY_SHIFT), labelled
    with the steering that turns the car, within RECOVERY_TIME, towards the point of the
    person's path SHIFT_LOOKAHEAD seconds ahead."""
    moved = rows.copy()
    shift = rng.uniform(-RECOVERY_SHIFT, RECOVERY_SHIFT, len(rows))
    moved[:, X] = rows[:, X] + shift
    speed = np.maximum(rows[:, SPEED], RECOVERY_MIN_SPEED)
    # Heading north, a car moved east (+x) turns left (+heading, +steering) to get back.
    turn = np.arctan2(shift, speed * SHIFT_LOOKAHEAD)
    correction = 2 * HALF_WHEELBASE * turn / (speed * RECOVERY_TIME)
    moved[:, STEERING] = np.clip(rows[:, STEERING] + correction, -KEY_LEVELS[0], KEY_LEVELS[0])
    return moved
