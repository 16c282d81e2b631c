"""analysis.human_variants: each variant is a person whose traits differ from ours in real
traits, the change shows in its drives, and our person stays as it is."""
import dataclasses

import pytest

from carlo.collection import collect
from carlo.drivers import IntersectionHumanTraits
from analysis.human_statistics import measure
from carlo.people import OURS, VARIANTS, changed_traits
from utils import split_drives


@pytest.mark.parametrize("name", list(VARIANTS))
def test_every_variant_is_a_person_with_changed_traits(name):
    traits = VARIANTS[name].traits
    assert isinstance(traits, IntersectionHumanTraits)
    assert changed_traits(traits)  # it differs from ours somewhere
    assert OURS == IntersectionHumanTraits()  # making it left our person as it is


def test_an_unknown_trait_is_an_error():
    with pytest.raises(TypeError, match="patience"):
        dataclasses.replace(OURS, patience=1.0)


def test_the_slow_late_turner_is_both():
    both = changed_traits(VARIANTS["slow-late-turner"].traits)
    assert both == {**changed_traits(VARIANTS["slow"].traits), **changed_traits(VARIANTS["late-turner"].traits)}


def measured(traits: IntersectionHumanTraits, goal: str, statistic: str) -> float:
    """The statistic `statistic` on 400 drives to `goal` by the person with `traits`."""
    data, _ = collect("intersection", goal, 400, 0, verbose=False, driver="human", traits=traits)
    return measure({goal: split_drives("intersection", data)})[statistic, goal]


def test_the_wanderer_lets_the_lane_be():
    """Its larger slack in the lane shows: fewer steering presses going straight."""
    presses = "steering presses per drive"
    assert (measured(VARIANTS["wanderer"].traits, "straight", presses)
            < 0.5 * measured(OURS, "straight", presses))


def test_the_late_turner_begins_its_left_turns_later():
    """Looking closer into the turn shows: the first left press comes nearer the crossing."""
    onset = "turn onset y - iy, median"
    assert measured(VARIANTS["late-turner"].traits, "left", onset) > measured(OURS, "left", onset) + 0.4


def test_the_hurried_person_crosses_faster_going_straight():
    """Up held through the crossing shows: the straight drives' crossing speed is higher."""
    at_crossing = "speed at the crossing, median"
    assert (measured(VARIANTS["hurried"].traits, "straight", at_crossing)
            > measured(OURS, "straight", at_crossing) + 2.0)
