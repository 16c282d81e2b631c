"""demonstrations.Demonstrations: what the recipe's steps, as the train scripts run them,
do to a person's drives, on drives made by hand."""
import numpy as np

import utils
from hri import demonstrations as demos
from carlo.scenarios.intersection import RIGHT_LANE_X


def straight_drive(iy: float, y0: float, steps: int, speed: float = 5.0, wait: int = 0,
                   stop_at: int | None = None) -> np.ndarray:
    """Rows [x, y, speed, heading, iy, steering, throttle] of a drive up the lane: `wait`
    rows with no key, then Up held; with `stop_at`, the speed drops to 0.1 there."""
    rows = np.zeros((steps, 7))
    rows[:, 0] = RIGHT_LANE_X + 0.3
    rows[:, 1] = y0 + 0.5 * np.arange(steps)
    rows[:, 2] = speed
    rows[:, 3] = np.pi / 2
    rows[:, 4] = iy
    rows[wait:, 6] = 1.5
    if stop_at is not None:
        rows[stop_at, 2] = 0.1
    return rows


def run(drives, goal="straight", seed=0, without=()):
    """The train scripts' steps on one goal's file of `drives` (split again, as
    training_data.load splits a file): (the rows to train on, the note)."""
    split = utils.split_drives("intersection", np.concatenate(drives))
    learnt = (demos.Demonstrations("intersection", {goal: split}, without=without)
              .without_stopping_drives().from_first_key().with_recovery_rows(seed))
    rows = np.concatenate([learnt.observations(), learnt.actions()], axis=1).astype(np.float64)
    return rows, learnt.summary().removeprefix(f"{goal}: ")


def test_stopping_drives_and_the_wait_for_the_first_key_are_left_out():
    kept = straight_drive(60.0, 0.0, 40, wait=3)
    stopping = straight_drive(40.0, 50.0, 40, stop_at=20)  # the positions jump: a new drive
    rows, note = run([kept, stopping], goal="left")  # far rows only: y - iy < -25
    assert note.startswith("1 of 2 drives (1 that stop on the way left out), 43 rows")
    far = kept[3:][kept[3:, 1] - kept[3:, 4] < -demos.FAR_BEFORE_CROSSING]
    originals = len(kept) - 3
    assert originals <= len(rows) <= originals + len(far)
    # every kept row is the kept drive's, or a recovery copy of one
    assert np.all(np.abs(rows[:, 4] - 60.0) < 1e-4)


def test_a_turning_drive_gets_recovery_copies_only_while_it_heads_up_its_lane():
    drive = straight_drive(60.0, 40.0, 60)  # y - iy from -20 to +9.5, every row near the crossing
    drive[30:40, 3] = np.pi / 2 + 2 * demos.APPROACH_HEADING  # turning: y - iy -5 .. -0.5
    rows, _ = run([drive], goal="left")
    originals, copies = rows[:60], rows[60:]
    np.testing.assert_allclose(originals, drive, atol=1e-4)
    # copies only of the rows before the turn (y - iy < -5, heading north); none of the
    # turning rows, none past the crossing's middle
    assert len(copies) > 10
    assert np.all(copies[:, 1] - copies[:, 4] < -5.0 + 1e-4)


def test_a_slow_start_before_the_first_key_is_no_stop():
    # the car rolls slowly for 15 rows before the person finds Up: kept, less those rows
    slow_start = straight_drive(60.0, 0.0, 40, wait=15)
    slow_start[:15, 2] = 0.2
    rows, note = run([slow_start], goal="left")
    assert note.startswith("1 of 1 drives (0 that stop on the way left out), 15 rows")
    # ... but slowing down once it got going is a stop
    stopping = slow_start.copy()
    stopping[30, 2] = 0.2
    _, note = run([stopping], goal="left")
    assert note.startswith("0 of 1 drives (1 that stop on the way left out)")


def test_a_shifted_copy_steers_back_towards_the_persons_path():
    rows = straight_drive(60.0, 0.0, 2000, speed=8.0)
    moved = demos.shifted(rows, np.random.default_rng(1))
    shift = moved[:, 0] - rows[:, 0]
    assert np.all(np.abs(shift) <= demos.RECOVERY_SHIFT + 1e-12) and np.std(shift) > 0.2
    # moved east (+x) while heading north: steer left (+) by what turns the car, within
    # RECOVERY_TIME, towards the path's point SHIFT_LOOKAHEAD seconds ahead
    aim = np.arctan2(shift, 8.0 * demos.SHIFT_LOOKAHEAD)
    assert np.allclose(moved[:, 5], 4.0 * aim / (8.0 * demos.RECOVERY_TIME))
    assert np.all(np.sign(moved[:, 5]) == np.sign(shift))
    np.testing.assert_array_equal(moved[:, 1:5], rows[:, 1:5])  # only x and the label change


def test_a_recovery_steers_back_by_what_turns_the_car_back_in_a_second():
    rows = straight_drive(60.0, 0.0, 2000, speed=8.0)
    turned = demos.recovery(rows, np.random.default_rng(1))
    error = np.angle(np.exp(1j * (turned[:, 3] - rows[:, 3])))
    assert np.all(np.abs(error) <= demos.RECOVERY_HEADING + 1e-12) and np.std(error) > 0.05
    # heading turned left (error > 0): steer right, by 4 error / (speed * 1 s)
    assert np.allclose(turned[:, 5], -4.0 * error / 8.0)
    # the car with that steering turns the error back in about RECOVERY_TIME
    beta = np.arctan(0.5 * np.tan(turned[:, 5]))
    yaw_rate = 8.0 / 2.0 * np.sin(beta)
    assert np.allclose(yaw_rate * demos.RECOVERY_TIME, -error, rtol=0.02, atol=1e-4)


def test_the_same_seed_gives_the_same_rows():
    drives = [straight_drive(60.0, 0.0, 60), straight_drive(80.0, 10.0, 80)]
    first, _ = run(drives, seed=3)
    again, _ = run(drives, seed=3)
    other, _ = run(drives, seed=4)
    assert np.array_equal(first, again) and not np.array_equal(first, other)


def test_an_ablation_leaves_out_exactly_the_parts_it_names():
    kept = straight_drive(60.0, 0.0, 40, wait=3)
    stopping = straight_drive(40.0, 50.0, 40, stop_at=20)
    rows = np.concatenate([kept, stopping])

    def learnt(without):
        return run([kept, stopping], "straight", 0, without)[0]

    everything = learnt(())
    plain = learnt(demos.PARTS)  # nothing done: the file's rows as they are
    np.testing.assert_allclose(plain, rows, atol=1e-5)
    no_copies = learnt(("recovery",))  # the kept rows only
    np.testing.assert_allclose(no_copies, kept[3:], atol=1e-5)
    # without the shift the same copies are only turned: the second set's x and steering
    # differ, nothing else
    turned_only = learnt(("shift",))
    assert turned_only.shape == everything.shape
    same = [1, 2, 3, 4, 6]
    np.testing.assert_allclose(turned_only[:, same], everything[:, same], atol=1e-5)
    moved = np.flatnonzero(~np.isclose(turned_only[:, 0], everything[:, 0], atol=1e-5))
    assert len(moved) > 0 and moved[0] > len(kept) - 3
    np.testing.assert_array_equal(moved, np.arange(moved[0], len(everything)))  # one tail block
    from_stopping_drive = lambda learnt_rows: np.abs(learnt_rows[:, 4] - 40.0) < 1e-4  # noqa: E731
    assert not from_stopping_drive(everything).any()
    assert from_stopping_drive(learnt(("stops",))).any()  # the stopping drive is back


def test_an_unknown_part_is_named():
    import pytest

    rows = straight_drive(60.0, 0.0, 10)
    with pytest.raises(ValueError, match="unknown part.*wobble.*choose from stops"):
        demos.Demonstrations("intersection", {"left": [rows]}, without=("wobble",))
