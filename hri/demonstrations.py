"""Making a person's keyboard drives fit to imitate (the intersection's demonstrations).

Behaviour cloning on people's drives fails in two known ways, measured on the course's
human files and on our simulated keyboard human (docs/answers.md, Problem 2):

- the car stops for no reason: it copies waiting and braking whose reasons (a doubt, a
  look at the pedestrians) no observation shows;
- it drifts sideways and crashes or misses its target: people let the car wander within
  the lane and correct it only now and then, so the demonstrations hardly show what to do
  once the heading is off; a policy that is a little off drifts into states the data never
  visited and steers on from there as if it were already turning.

`Demonstrations`' steps are what fixes them, within behaviour cloning (data handling only;
the networks and losses stay the assignment's): drop what no observation explains
(`without_stopping_drives`, `from_first_key`), and add recovery examples for the states a
policy drifts into, turned off course and moved sideways (`with_recovery_rows`). The train
scripts call them one by one.
"""
from __future__ import annotations

import copy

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


class Demonstrations:
    """Each goal's demonstrations, drive by drive, as a train script learns from them.

    `drives` maps each goal (in utils.goals order) to its drives, each (steps, obs_size + 2)
    float64 rows: the observation, then [steering, throttle]. Outside the intersection a
    file cannot be split into drives and is one piece. The recipe's steps below each return
    new Demonstrations, in this order: `without_stopping_drives`, `from_first_key`,
    `with_recovery_rows`; a step whose part `without` names (PARTS, for ablations) leaves
    them as they are, and the random draws of the others stay the same either way.
    `summary()` says what the steps did, a line per file; `observations()`, `actions()`
    and `goal_indices()` are the rows to train on, goal after goal, each goal's recovery
    rows after its drives.
    """

    def __init__(self, scenario: str, drives: dict, files: dict | None = None, without=()):
        unknown = sorted(set(without) - set(PARTS))
        if unknown:
            raise ValueError(f"unknown part(s) {', '.join(unknown)} of the recipe: choose from "
                             f"{', '.join(PARTS)}")
        self.scenario, self.without = scenario, tuple(without)
        self.obs_size = utils.obs_sizes[scenario]
        self.drives = {goal: [np.asarray(d, dtype=np.float64) for d in pieces]
                       for goal, pieces in drives.items()}
        self.files = files or {goal: goal for goal in drives}  # what summary() names each by
        self.recovery = {goal: self._rows(goal)[:0] for goal in drives}
        self.found = {goal: (len(pieces), sum(len(d) for d in pieces)) for goal, pieces in drives.items()}
        self.stopped = dict.fromkeys(drives, 0)

    def _with(self, **changes) -> "Demonstrations":
        new = copy.copy(self)
        new.__dict__.update(changes)
        return new

    def _rows(self, goal: str) -> np.ndarray:
        pieces = self.drives[goal]
        return np.concatenate(pieces) if pieces else np.zeros((0, self.obs_size + 2))

    def without_stopping_drives(self) -> "Demonstrations":
        """Leaves out the drives that come almost to a stop after they got going (a second
        after their first key; then go on): the person waited for a reason no observation
        shows, and a policy that copies it may stand still for ever. A slow start is no
        stop. Part "stops"."""
        if "stops" in self.without:
            return self
        kept = {goal: [d for d in pieces if not stops_on_the_way(d)] for goal, pieces in self.drives.items()}
        stopped = {goal: self.stopped[goal] + len(self.drives[goal]) - len(kept[goal]) for goal in kept}
        return self._with(drives=kept, stopped=stopped)

    def from_first_key(self) -> "Demonstrations":
        """Leaves out each drive's rows before its first key press (all of a drive without
        one): the person was still finding the keys. Part "waiting"."""
        if "waiting" in self.without:
            return self
        return self._with(drives={goal: [d[first_key(d):] for d in pieces]
                                  for goal, pieces in self.drives.items()})

    def with_recovery_rows(self, seed: int) -> "Demonstrations":
        """Adds recovery copies of each goal's lane-keeping rows (recovery_rows), drawn
        from a generator seeded by (seed, the goal's place among these goals): parts
        "recovery" (all the copies) and "shift" (the second set moved sideways too)."""
        if "recovery" in self.without:
            return self
        return self._with(recovery={
            goal: recovery_rows(self._rows(goal), goal, np.random.default_rng([seed, place]),
                                shift="shift" not in self.without)
            for place, goal in enumerate(self.drives)})

    def summary(self) -> str:
        """What the recipe's steps did, a line per file."""
        lines = []
        for goal, pieces in self.drives.items():
            drives, rows = self.found[goal]
            left_out = rows - sum(len(d) for d in pieces)
            lines.append(f"{self.files[goal]}: {drives - self.stopped[goal]} of {drives} drives "
                         f"({self.stopped[goal]} that stop on the way left out), {left_out} rows "
                         f"before the first key or of stopping drives left out, "
                         f"{len(self.recovery[goal])} recovery rows added")
        return "\n".join(lines)

    def _stacked(self) -> np.ndarray:
        return np.concatenate([np.concatenate([self._rows(goal), self.recovery[goal]])
                               for goal in self.drives])

    def observations(self) -> np.ndarray:
        """(N, obs_size) float32: every goal's observations, goal after goal."""
        return self._stacked()[:, :self.obs_size].astype(np.float32)

    def actions(self) -> np.ndarray:
        """(N, 2) float32 [steering, throttle], row for row with observations()."""
        return self._stacked()[:, self.obs_size:].astype(np.float32)

    def goal_indices(self) -> np.ndarray:
        """(N,) int32: each row's goal, its index in utils.goals[scenario] (CoIL's command)."""
        names = list(utils.goals[self.scenario])
        return np.concatenate([np.full(len(self._rows(goal)) + len(self.recovery[goal]),
                                       names.index(goal), dtype=np.int32) for goal in self.drives])


def first_key(drive: np.ndarray) -> int:
    """The row of a drive's first key press (its length if it has none)."""
    pressed = np.flatnonzero(np.any(np.abs(drive[:, STEERING:]) > KEY_LEVELS / 2, axis=1))
    return int(pressed[0]) if len(pressed) else len(drive)


def stops_on_the_way(drive: np.ndarray) -> bool:
    """Whether the drive slows below STOP_SPEED from FIRST_SECOND after its first key on
    (from the start where it has no key press)."""
    key = first_key(drive)
    moving_from = (key if key < len(drive) else 0) + FIRST_SECOND
    return bool(np.any(drive[moving_from:, SPEED] < STOP_SPEED))


def lane_keeping(rows: np.ndarray, goal: str) -> np.ndarray:
    """Which rows keep their lane: all of a straight drive, every row far before the
    crossing, and a turning drive's rows before the crossing's middle while it heads up
    the lane."""
    y_rel = rows[:, Y] - rows[:, INTERSECTION_Y]
    heading_off_north = np.abs(wrap_angle(rows[:, HEADING] - np.pi / 2))
    return ((y_rel < -FAR_BEFORE_CROSSING) | (goal == "straight")
            | ((y_rel < 0) & (heading_off_north < APPROACH_HEADING)))


def recovery_rows(rows: np.ndarray, goal: str, rng: np.random.Generator,
                  shift: bool = True) -> np.ndarray:
    """Two sets of copies, each of a random RECOVERY_SHARE of the lane-keeping rows: one
    turned (`recovery`), one turned and moved sideways (`shifted`; only turned without
    `shift`), for a drifting car is off in heading and position at once. The steering
    that brings the car back is added to the label."""
    keeping = lane_keeping(rows, goal)
    turned = recovery(rows[keeping & (rng.random(len(rows)) < RECOVERY_SHARE)], rng)
    turned_too = recovery(rows[keeping & (rng.random(len(rows)) < RECOVERY_SHARE)], rng)
    return np.concatenate([turned, shifted(turned_too, rng) if shift else turned_too])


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
