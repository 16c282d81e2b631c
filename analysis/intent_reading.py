"""The drives of one simulated person, and what a set of Gaussian policies makes of them.

The benches that read people's intent (`bench.intent_diagnosis`, `bench.intent_people`)
collect each person's drives here, by `carlo.collection.collect`'s rule, with the traits each
drive drew; `Person` holds the counted steps (the approach to the crossing, y - iy in
(-11.65, 0.25), as `intent_inference.py --demonstrations` counts them) and the networks'
Gaussians there; `reading` scores them by both rules, and `settle_metres` says where each
drive's running prediction settles on its goal.
"""
from __future__ import annotations

import numpy as np

from analysis.human_variants import DRIVES, GOALS, SCENARIO
from carlo.collection import MAX_ATTEMPTS_FACTOR, run_first_episodes
from carlo.drivers import CROSSING_EDGE, make_driver
from carlo.scenarios.base import DT
from carlo.scenarios.intersection import IntersectionScenario
from hri import intent
from hri.parts import assignment_part
from utils import obs_sizes

N_OBS = obs_sizes[SCENARIO]  # [x, y, speed, heading, iy], then [steering, throttle]
PRESS = 0.3  # |steering| above this is a key held (the course's band edge)
TURN_SIGN = np.array([1.0, 0.0, -1.0])  # steering towards each goal: left +, right -
TRAITS = {"reaction_s": ("reaction", DT), "turn_look": ("turn_look", 1.0),
          "turn_radius_m": ("radius", 1.0), "cruise_speed": ("cruise_speed", 1.0),
          "crossing_speed": ("crossing_speed", 1.0), "lane_tolerance_m": ("lane_tolerance", 1.0)}


def collect_person(traits, drives: int, seed: int):
    """`drives` successful drives per goal by the person with `traits`, by collect()'s rule
    (the same rounds, seeds and generators), and each kept drive's traits.
    Returns (rows (N, 7), drive (N,), goals (D,), {trait: (D,)})."""
    parts, goal_of, drawn = [], [], {name: [] for name in TRAITS}
    for g in range(len(GOALS)):
        kept, tried, round_index = 0, 0, 0
        while kept < drives:
            if tried >= MAX_ATTEMPTS_FACTOR * drives:
                raise RuntimeError(f"{GOALS[g]}: only {kept} of {tried} drives succeeded")
            missing = drives - kept
            episodes, success = run_first_episodes(
                SCENARIO, g, seed + tried, missing, np.random.default_rng([seed, round_index]),
                driver_name="human", traits=traits)
            # the same generator state gives the same per-drive draws as the round's driver
            driver = make_driver("human", SCENARIO, np.full(missing, g),
                                 np.random.default_rng([seed, round_index]), traits=traits)
            for i in np.flatnonzero(success):
                parts.append(episodes[i])
                goal_of.append(g)
                for name, (attribute, unit) in TRAITS.items():
                    drawn[name].append(getattr(driver, attribute)[i] * unit)
            kept += int(success.sum())
            tried += missing
            round_index += 1
    drive = np.concatenate([np.full(len(p), d) for d, p in enumerate(parts)])
    return (np.concatenate(parts), drive, np.array(goal_of),
            {name: np.array(values) for name, values in drawn.items()})


class Person:
    """One person's counted steps and what the networks predict there."""

    def __init__(self, name, rows, drive, goals, traits, policies):
        self.name, self.goals, self.traits = name, goals, traits
        counted = intent.scored_steps(SCENARIO, rows[:, :N_OBS])
        self.obs, self.actions = rows[counted, :N_OBS], rows[counted, N_OBS:]
        self.drive = drive[counted]
        self.offset = intent.crossing_offsets(SCENARIO, self.obs)  # y - iy
        self.means, self.covariances = policies.gaussians(self.obs)
        self.step_goal = goals[self.drive]
        # the turn's first press inside the counted stretch (the end of the stretch if none)
        towards = self.actions[:, 0] * TURN_SIGN[self.step_goal] > PRESS
        onset = np.full(len(goals), np.inf)
        np.minimum.at(onset, self.drive[towards], self.offset[towards])
        self.onset = np.where(goals == 1, np.nan, onset)
        self.speed = IntersectionScenario.entries(self.obs, "speed")[0]

    def phases(self) -> dict:
        """{phase: (M,) bool mask of the counted steps}."""
        turning = self.step_goal != 1
        before = np.where(turning, self.offset < self.onset[self.drive], self.offset < CROSSING_EDGE)
        down = np.abs(self.actions[:, 0]) > PRESS
        return {"approach": before, "turn, key down": turning & ~before & down,
                "turn, key up": turning & ~before & ~down, "crossing": ~turning & ~before}


def reading(person: Person, covariances=None, means=None, dims=(0, 1)):
    """Both rules on the person's counted steps, with these covariances and means (default
    the networks'), on the action dimensions `dims`: {rule: (step scores (M, G),
    predictions (D,))}."""
    means = person.means if means is None else means
    covariances = person.covariances if covariances is None else covariances
    actions = person.actions
    if dims != (0, 1):  # one action's marginal: the other dimension made uninformative
        k = dims[0]
        other = 1 - k
        actions, means = actions.copy(), means.copy()
        actions[:, other] = 0.0
        means[..., other] = 0.0
        covariances = covariances.copy()
        covariances[..., 0, 1] = covariances[..., 1, 0] = 0.0
        covariances[..., other, other] = 1.0
    result = {}
    for rule in intent.RULES:
        steps = intent.step_scores(actions, means, covariances, rule,
                                   assignment_part("goal_posterior"), assignment_part("gaussian_nll"))
        result[rule] = (steps, intent.drive_scores(steps, person.drive, None, len(person.goals))[1])
    return result


def settle_metres(person: Person, steps) -> np.ndarray:
    """(D,) metres before the crossing where each drive's running prediction settles on its
    goal (-inf where it never does)."""
    where = intent.knowing_positions(steps, person.drive, person.goals, person.offset)
    return np.where(np.isnan(where), -np.inf, -where)


def add_reading_arguments(parser, people: dict, flag: str):
    """The command-line options of a bench that reads people: who (`flag`, among `people`),
    how many drives per goal, the collection seed, the networks."""
    parser.add_argument(flag, nargs="+", choices=list(people), default=list(people),
                        metavar="PERSON", help="who drives: " + ", ".join(people) + " (default all)")
    parser.add_argument("--drives", type=int, default=DRIVES, help=f"drives per goal (default {DRIVES})")
    parser.add_argument("--data-seed", type=int, default=0, help="collection seed (default 0)")
    parser.add_argument("--policy-dir", default="policies", help="the Gaussian policies read (default policies)")
