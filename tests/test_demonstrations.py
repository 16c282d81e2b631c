"""demonstrations.learnable_drives: what the recipe does to a person's drives, on drives
made by hand."""
import numpy as np

import demonstrations as demos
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


def run(drives, goal="straight", seed=0):
    rows = np.concatenate(drives)
    data, note = demos.learnable_drives(rows[:, :5], rows[:, 5:], goal, np.random.default_rng(seed))
    return np.concatenate([data["x_train"], data["y_train"]], axis=1).astype(np.float64), note


def test_stopping_drives_and_the_wait_for_the_first_key_are_left_out():
    kept = straight_drive(60.0, 0.0, 40, wait=3)
    stopping = straight_drive(40.0, 50.0, 40, stop_at=20)  # the positions jump: a new drive
    rows, note = run([kept, stopping], goal="left")  # far rows only: y - iy < -25
    assert note.startswith("1 of 2 drives (1 that stop on the way left out), 43 rows")
    far = kept[3:][kept[3:, 1] - kept[3:, 4] < -demos.FAR_BEFORE_CROSSING]
    originals = len(kept) - 3
    assert originals <= len(rows) <= originals + len(far)
    # every kept row is the kept drive's (some mirrored), or a recovery copy of one
    assert np.all(np.abs(rows[:, 4] - 60.0) < 1e-4)


def test_mirror_is_a_reflection_about_the_lane_centre():
    rows = straight_drive(60.0, 0.0, 5)
    rows[:, 0] += np.linspace(-1, 1, 5)
    rows[:, 3] += np.linspace(-0.1, 0.1, 5)
    rows[:, 5] = np.linspace(-0.4, 0.4, 5)
    mirrored = demos.mirror(rows)
    assert np.allclose(mirrored[:, 0] - RIGHT_LANE_X, -(rows[:, 0] - RIGHT_LANE_X))
    assert np.allclose(mirrored[:, 3] - np.pi / 2, -(rows[:, 3] - np.pi / 2))
    assert np.allclose(mirrored[:, 5], -rows[:, 5])
    assert np.allclose(mirrored[:, [1, 2, 4, 6]], rows[:, [1, 2, 4, 6]])
    assert np.allclose(demos.mirror(mirrored), rows)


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
        data, _ = demos.learnable_drives(rows[:, :5], rows[:, 5:], "straight",
                                         np.random.default_rng(0), without)
        return np.concatenate([data["x_train"], data["y_train"]], axis=1).astype(np.float64)

    everything = learnt(())
    plain = learnt(demos.PARTS)  # nothing done: the file's rows as they are
    np.testing.assert_allclose(plain, rows, atol=1e-5)
    no_copies = learnt(("mirror", "recovery"))  # the kept rows only, none reflected
    np.testing.assert_allclose(no_copies, kept[3:], atol=1e-5)
    # leaving out the recovery copies leaves the mirrored rows as they were (same draws)
    np.testing.assert_allclose(learnt(("recovery",)), everything[:len(kept) - 3], atol=1e-6)
    from_stopping_drive = lambda learnt_rows: np.abs(learnt_rows[:, 4] - 40.0) < 1e-4  # noqa: E731
    assert not from_stopping_drive(everything).any()
    assert from_stopping_drive(learnt(("stops",))).any()  # the stopping drive is back


def test_an_unknown_part_is_named():
    import pytest

    rows = straight_drive(60.0, 0.0, 10)
    with pytest.raises(ValueError, match="unknown part.*wobble.*choose from stops"):
        demos.learnable_drives(rows[:, :5], rows[:, 5:], "left", np.random.default_rng(0), ("wobble",))
