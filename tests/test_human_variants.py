"""bench/human_variants.py: each variant changes traits the keyboard human really has, the
change shows in its drives, and the simulator's own values come back afterwards."""
import numpy as np
import pytest

import carlo.drivers as drivers
from carlo.collection import collect
from conftest import bench_module
from utils import split_drives

variants = bench_module("human_variants")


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


def test_the_wanderer_lets_the_lane_be():
    """Its larger slack in the lane shows: fewer steering presses going straight."""
    def presses(traits):
        with variants.person(traits):
            data, _ = collect("intersection", "straight", 400, 0, verbose=False, driver="human")
        pressed = np.abs(data[:, 5]) > 0.3
        return int(np.sum(pressed[1:] & ~pressed[:-1]))

    assert presses(variants.VARIANTS["wanderer"][1]) < 0.5 * presses({})


def test_the_late_turner_begins_its_left_turns_later():
    """Looking closer into the turn shows: the first left press comes nearer the crossing."""
    def onset_median(traits):
        with variants.person(traits):
            data, _ = collect("intersection", "left", 400, 0, verbose=False, driver="human")
        onsets = []
        for drive in split_drives("intersection", data):
            pressed = np.flatnonzero(np.abs(drive[:, 5]) > 0.3)
            onsets.append(drive[pressed[0], 1] - drive[pressed[0], 4])
        return np.median(onsets)

    assert onset_median(variants.VARIANTS["late-turner"][1]) > onset_median({}) + 0.4
