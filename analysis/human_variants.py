"""Other people than the project's keyboard human: a few of its traits drawn from other
ranges, each a way in which people are known to differ, chosen in the direction in which
the course's drives differ from ours or towards the known failure modes of cloning
(stopping, drifting). `python -m bench.human_variants` checks the recipe and intent
inference on their drives; the tests check that each variant's trait shows in its drives.
"""
from __future__ import annotations

import dataclasses
import os
from typing import NamedTuple

from carlo.collection import collect
from carlo.drivers import IntersectionHumanTraits
from carlo.files import save_array

SCENARIO, GOALS, DRIVES = "intersection", ("left", "straight", "right"), 400
OURS = IntersectionHumanTraits()


class Variant(NamedTuple):
    who: str  # who this person is, in words
    traits: IntersectionHumanTraits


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
}


def collect_variant(traits: IntersectionHumanTraits, data_dir: str, seed: int) -> dict:
    """DRIVES successful drives per goal by the person with `traits` into
    data_dir/intersection_<goal>.npy (collect_data.py's rule); the person's success rate
    per goal."""
    rates = {}
    for goal in GOALS:
        data, info = collect(SCENARIO, goal, DRIVES, seed, verbose=False, driver="human", traits=traits)
        save_array(os.path.join(data_dir, f"{SCENARIO}_{goal}.npy"), data)
        rates[goal] = DRIVES / info["seeds_tried"]
    return rates
