"""The people who drive the intersection: the project's keyboard human and others.

The course's intersection demonstrations were one person's drives; the people who then read
intent from the networks were others, the students at the keyboard. A person here is an
`IntersectionHumanTraits`: the ranges the keyboard human draws its traits from, once per
drive. `OURS` is the project's person (its drives are data/intersection_<goal>.npy, the
statistics of docs/human_driving.md); each of `VARIANTS` changes a few of its traits, each a
way in which people are known to differ, chosen in the direction in which the course's drives
differ from ours or towards the known failure modes of cloning (stopping, drifting).

`TRAINING_PEOPLE`, ours and the variants, drive the intersection's Gaussian policies'
demonstrations (`collect_people`; data/people, `python collect_data.py --scenario
intersection --driver people`). `HELD_OUT` are people no shipped network, default or bench
setting was tuned on: each draws a trait from a range that no training person covers, and
intent inference is reported on them apart (`python -m bench.intent_people`).
"""
from __future__ import annotations

import dataclasses
import os
from typing import NamedTuple

import numpy as np

from carlo.collection import collect
from carlo.drivers import IntersectionHumanTraits, PerGoal


class Variant(NamedTuple):
    who: str  # who this person is, in words
    traits: IntersectionHumanTraits


OURS = IntersectionHumanTraits()


def changed_traits(traits: IntersectionHumanTraits) -> dict:
    """{trait: value} for the traits that differ from the project's person."""
    return {field.name: getattr(traits, field.name) for field in dataclasses.fields(traits)
            if getattr(traits, field.name) != getattr(OURS, field.name)}


_slow = dataclasses.replace(OURS, reaction=(0.3, 0.6), lapse_interval=4.0)
VARIANTS = {
    "wanderer": Variant("lets the car drift further in its lane before correcting (the course's "
                        "straight drives steer less: 0.09 presses per drive, ours 0.25)",
                        dataclasses.replace(OURS, lane_tolerance=(1.2, 2.0))),
    "brake-tapper": Variant("brakes earlier, in shorter taps (the course's left drives: more brake "
                            "presses; its right drives brake earlier)",
                            dataclasses.replace(OURS, brake_tap=(0.15, 0.5), brake_from=(-30.0, -12.0))),
    "hesitant": Variant("stops almost dead before the crossing in a quarter of the drives, three "
                        "times as often (the failure mode: a clone that stops)",
                        dataclasses.replace(OURS, hesitation_chance=0.25)),
    "slow": Variant("reacts in 0.3-0.6 s, not 0.2-0.4 s, and glances away twice as often", _slow),
    "late-turner": Variant("looks closer into a turn, 0.2-0.4 of its radius ahead, not 0.3-0.55, so "
                           "left turns begin later (the course's onset: median 5.2 m before the "
                           "crossing, ours 6.5; the late start is what intent inference misreads)",
                           dataclasses.replace(OURS, turn_look=(0.2, 0.4))),
    "slow-late-turner": Variant("the slow driver who also turns late: the two people intent "
                                "inference misreads most, in one",
                                dataclasses.replace(_slow, turn_look=(0.2, 0.4))),
    "hurried": Variant("drives faster, as the course's fastest did (its straight drives: 5% above "
                       "12.4 m/s, up to 17.3; a tenth crossing above 8.5), and going straight keeps "
                       "Up down through the crossing: cruising straight at 10-14 m/s, crossing at 8-13",
                       dataclasses.replace(OURS,
                                           cruise_speed=PerGoal(left=(6.0, 10.0), straight=(10.0, 14.0),
                                                                right=(5.5, 9.0)),
                                           crossing_speed=PerGoal(left=(6.0, 9.5), straight=(8.0, 13.0),
                                                                  right=(5.0, 8.0)))),
}
TRAINING_PEOPLE = {"ours": OURS, **{name: variant.traits for name, variant in VARIANTS.items()}}

# Each held-out person leaves the training people's ranges in one trait, in either direction
# (easier and harder to read), fixed before any was read.
HELD_OUT = {
    "early-turner": Variant("looks further into a turn, 0.55-0.8 of its radius ahead (the training "
                            "people: 0.2-0.55), so turns begin earlier",
                            dataclasses.replace(OURS, turn_look=(0.55, 0.8))),
    "very-late-turner": Variant("looks only 0.1-0.2 of its radius into a turn (the training "
                                "people: 0.2-0.55), so turns begin later still",
                                dataclasses.replace(OURS, turn_look=(0.1, 0.2))),
    "quick": Variant("reacts in 0.1-0.2 s (the training people: 0.2-0.6 s)",
                     dataclasses.replace(OURS, reaction=(0.1, 0.2))),
    "cautious": Variant("drives slower everywhere, cruising at 3.5-6.5 m/s (the training people: "
                        "4.5-11) and crossing at 2.5-5",
                        dataclasses.replace(OURS,
                                            cruise_speed=PerGoal(left=(4.0, 6.0), straight=(4.5, 6.5),
                                                                 right=(3.5, 5.0)),
                                            crossing_speed=PerGoal(left=(3.5, 5.0), straight=(2.5, 4.5),
                                                                   right=(3.0, 4.5)))),
    "distracted": Variant("glances away every 2.5 s on average, for 0.5-1.2 s (the training people: "
                          "every 4-8 s, for 0.2-0.8 s)",
                          dataclasses.replace(OURS, lapse_interval=2.5, lapse_duration=(0.5, 1.2))),
}

PERSON_SEED_STRIDE = 1000  # person i of a group drives from seed + i * PERSON_SEED_STRIDE
# The shipped training people's drives: where they are, and the first seed, away from the
# seeds whose drives the benches read (0 on).
PEOPLE_DATA_DIR = "data/people"
PEOPLE_DATA_SEED = 100000


def people_command(data_dir: str = PEOPLE_DATA_DIR) -> str:
    """The command that makes the training people's drives in `data_dir`."""
    out = "" if os.path.normpath(data_dir) == os.path.normpath(PEOPLE_DATA_DIR) else f" --out {data_dir}"
    return f"python collect_data.py --scenario intersection --driver people --seed {PEOPLE_DATA_SEED}{out}"


def collect_people(goal: str, episodes: int, seed: int, people=None, verbose: bool = True,
                   progress=None):
    """`episodes` successful intersection drives to `goal` by `people` (default
    TRAINING_PEOPLE; {name: traits}) in equal shares, the first people one more where it does
    not divide: person i's by `carlo.collection.collect`'s rule from seed + i *
    PERSON_SEED_STRIDE, the people one after another. Returns (data, info) as collect does,
    with info["people"] = {name: drives}."""
    people = TRAINING_PEOPLE if people is None else people
    share, extra = divmod(episodes, len(people))
    parts, dropped, tried, lengths, shares = [], 0, 0, [], {}
    for i, (name, traits) in enumerate(people.items()):
        count = share + (i < extra)
        if count == 0:
            continue
        done_before = sum(shares.values())
        data, info = collect("intersection", goal, count, seed + i * PERSON_SEED_STRIDE, verbose=False,
                             driver="human", traits=traits,
                             progress=None if progress is None else lambda n: progress(done_before + n))
        parts.append(data)
        dropped, tried = dropped + info["dropped"], tried + info["seeds_tried"]
        lengths.append(info["lengths"])
        shares[name] = count
    data = np.concatenate(parts, axis=0)
    if verbose:
        print(f"intersection {goal}: {episodes} drives by {len(shares)} people, {len(data)} rows; "
              f"dropped {dropped} failed episodes of the {tried} seeds tried")
    return data, {"dropped": dropped, "seeds_tried": tried, "lengths": np.concatenate(lengths),
                  "people": shares}
