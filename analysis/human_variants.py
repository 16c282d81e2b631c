"""The drives of other people than the project's keyboard human (`carlo.people.VARIANTS`),
as `python -m bench.human_variants` collects them to check the recipe and intent inference
on them; the tests check that each variant's trait shows in its drives.
"""
from __future__ import annotations

import os

from carlo.collection import collect
from carlo.drivers import IntersectionHumanTraits
from carlo.files import save_array

SCENARIO, GOALS, DRIVES = "intersection", ("left", "straight", "right"), 400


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
