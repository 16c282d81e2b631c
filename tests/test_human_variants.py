"""bench/human_variants.py: each variant changes traits the keyboard human really has, the
change shows in its drives, and the simulator's own values come back afterwards."""
import pytest

import carlo.drivers as drivers
from carlo.collection import collect
from conftest import bench_module
from utils import split_drives

variants = bench_module("human_variants")
human_statistics = bench_module("human_statistics")


@pytest.mark.parametrize("name", list(variants.VARIANTS))
def test_every_variant_names_real_traits_and_restores_them(name):
    _, traits = variants.VARIANTS[name]
    before = {trait: getattr(drivers, trait) for trait in traits}
    with variants.person(traits):
        assert all(getattr(drivers, trait) == value for trait, value in traits.items())
    assert {trait: getattr(drivers, trait) for trait in traits} == before


def test_an_unknown_trait_is_an_error():
    with pytest.raises(ValueError, match="no trait HUMAN_PATIENCE"):
        with variants.person({"HUMAN_PATIENCE": 1.0}):
            pass


def measured(traits: dict, goal: str, statistic: str) -> float:
    """bench/human_statistics.py's `statistic` on 400 drives to `goal` by the changed person."""
    with variants.person(traits):
        data, _ = collect("intersection", goal, 400, 0, verbose=False, driver="human")
    return human_statistics.measure({goal: split_drives("intersection", data)})[statistic, goal]


def test_the_wanderer_lets_the_lane_be():
    """Its larger slack in the lane shows: fewer steering presses going straight."""
    presses = "steering presses per drive"
    assert (measured(variants.VARIANTS["wanderer"][1], "straight", presses)
            < 0.5 * measured({}, "straight", presses))


def test_the_late_turner_begins_its_left_turns_later():
    """Looking closer into the turn shows: the first left press comes nearer the crossing."""
    onset = "turn onset y - iy, median"
    assert measured(variants.VARIANTS["late-turner"][1], "left", onset) > measured({}, "left", onset) + 0.4
