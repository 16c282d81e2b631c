"""carlo.people: the training people drive data/people in equal shares, each by collect()'s
rule from its own seeds; each held-out person reaches outside the training people's ranges;
collect_data.py --driver people writes data/people."""
import dataclasses
import os

import numpy as np
import pandas as pd
import pytest

from carlo.collection import collect
from carlo.drivers import IntersectionHumanTraits, PerGoal
from carlo.people import (HELD_OUT, OURS, PEOPLE_DATA_DIR, PEOPLE_DATA_SEED, PERSON_SEED_STRIDE,
                          TRAINING_PEOPLE, VARIANTS, changed_traits, collect_people, people_command)
from bench import intent_people
from conftest import run_main
import collect_data
import utils

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_people_drive_in_equal_shares_each_from_its_own_seeds():
    people = {"ours": OURS, "slow": VARIANTS["slow"].traits}
    data, info = collect_people("left", 5, 7, people, verbose=False)
    assert info["people"] == {"ours": 3, "slow": 2}  # the first one more where 2 does not divide 5
    ours, _ = collect("intersection", "left", 3, 7, verbose=False, driver="human", traits=OURS)
    slow, _ = collect("intersection", "left", 2, 7 + PERSON_SEED_STRIDE, verbose=False, driver="human",
                      traits=people["slow"])
    np.testing.assert_array_equal(data, np.concatenate([ours, slow]))
    assert len(info["lengths"]) == 5 and sum(info["lengths"]) == len(data)


def test_the_training_people_are_ours_and_the_variants():
    assert list(TRAINING_PEOPLE) == ["ours", *VARIANTS]
    assert TRAINING_PEOPLE["ours"] == IntersectionHumanTraits()
    assert not set(HELD_OUT) & set(TRAINING_PEOPLE)


def _ranges(value) -> list[tuple[str, tuple]]:
    """[(part, (low, high))] of a trait's value: a float is its own range, a PerGoal a range
    per goal that has one."""
    if isinstance(value, PerGoal):
        return [(goal, range_) for goal, range_ in dataclasses.asdict(value).items() if range_ is not None]
    if isinstance(value, tuple):
        return [("", value)]
    return [("", (value, value))]


def reaches_outside(trait: str, value) -> bool:
    """Whether `value` of `trait` reaches below or above every training person's range of it."""
    for part, (low, high) in _ranges(value):
        theirs = [r for person in TRAINING_PEOPLE.values()
                  for p, r in _ranges(getattr(person, trait)) if p == part]
        if low < min(r[0] for r in theirs) or high > max(r[1] for r in theirs):
            return True
    return False


@pytest.mark.parametrize("name", list(HELD_OUT))
def test_every_held_out_person_reaches_outside_the_training_people(name):
    changed = changed_traits(HELD_OUT[name].traits)
    assert changed and any(reaches_outside(trait, value) for trait, value in changed.items())


def test_a_person_inside_the_training_ranges_does_not_count_as_outside():
    assert not reaches_outside("turn_look", (0.25, 0.5))
    assert not reaches_outside("cruise_speed", PerGoal(left=(5.5, 8.0)))
    assert reaches_outside("cruise_speed", PerGoal(left=(5.5, 10.5)))


def test_the_shipped_people_data_is_what_its_command_makes():
    """data/people/intersection_left.npy is `collect_data.py --driver people --seed 100000`'s."""
    data, info = collect_people("left", 400, PEOPLE_DATA_SEED, verbose=False)
    share, extra = divmod(400, len(TRAINING_PEOPLE))
    assert info["people"] == {name: share + (i < extra) for i, name in enumerate(TRAINING_PEOPLE)}
    np.testing.assert_array_equal(data, np.load(os.path.join(ROOT, PEOPLE_DATA_DIR, "intersection_left.npy")))


def test_collect_data_writes_the_people_s_drives_to_data_people(tmp_path):
    result = run_main("collect_data.py", "--scenario", "intersection", "--goal", "right", "--driver", "people",
                      "--episodes", "7", "--seed", "3", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    expected, _ = collect_people("right", 7, 3, verbose=False)
    np.testing.assert_array_equal(np.load(tmp_path / PEOPLE_DATA_DIR / "intersection_right.npy"), expected)


@pytest.mark.parametrize("argv, message", [
    (["--scenario", "lanechange", "--driver", "people"], "drives the intersection only"),
    (["--driver", "people"], "drives the intersection only"),
    (["--scenario", "intersection", "--driver", "people", "--evaluate"], "--driver human"),
])
def test_collect_data_says_where_people_cannot_drive(argv, message, capsys):
    with pytest.raises(SystemExit) as exited:
        collect_data.parse_args(argv)
    assert exited.value.code == 2 and message in capsys.readouterr().err


def test_the_default_out_is_data_unless_people_drive():
    assert collect_data.parse_args(["--scenario", "intersection"]).out == "data"
    assert collect_data.parse_args(["--scenario", "intersection", "--driver", "people"]).out == PEOPLE_DATA_DIR
    assert collect_data.parse_args(["--scenario", "intersection", "--driver", "people",
                                    "--out", "x"]).out == "x"


def test_missing_people_files_name_the_command_that_makes_them(tmp_path):
    with pytest.raises(FileNotFoundError) as err:
        utils.load_data("intersection", "left", str(tmp_path / "people"))
    assert people_command(str(tmp_path / "people")) in str(err.value)
    assert people_command() == "python collect_data.py --scenario intersection --driver people --seed 100000"


def test_the_people_bench_writes_a_row_per_person_and_rule_and_the_lowest(tmp_path):
    path = tmp_path / "people.csv"
    assert intent_people.main(["--people", "ours", "quick", "--drives", "3", "--csv", str(path)]) == 0
    rows = pd.read_csv(path)
    assert list(zip(rows.person, rows.rule)) == [("ours", "posterior"), ("ours", "loglik"),
                                                 ("quick", "posterior"), ("quick", "loglik"),
                                                 ("lowest", "posterior"), ("lowest", "loglik")]
    assert list(rows.group) == ["training"] * 2 + ["held out"] * 2 + ["all"] * 2
    for rule in ("posterior", "loglik"):
        mine = rows[rows.rule == rule]
        assert mine.accuracy.iloc[-1] == mine.accuracy.iloc[:-1].min()
        assert (mine.read_right_left.iloc[:-1] <= 3).all() and (mine.drives_per_goal == 3).all()
