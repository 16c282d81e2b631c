"""The train scripts' default length: their default epochs, then the driving check
(hri.fitting.Training, hri.evaluation.DrivingCheck), on until the policy drives its
validation episodes at its bar, at most train_args.MAX_EPOCHS. `--epochs N` is exact."""
import argparse
import math

import numpy as np
import pandas as pd
import pytest

import train_il
from hri import evaluation, fitting, policy_files, targets, train_args
from utils import goals


def parsed(*argv, kind="IL"):
    return train_args.parse_args(kind, "x", epochs=240, lr=3e-3, lr_half_life=60,
                                 argv=["--scenario", "intersection", "--goal", "left", *argv])


def test_only_the_default_length_is_checked_by_driving():
    assert parsed().drive_check and parsed().epochs == 240
    assert not parsed("--epochs", "240").drive_check  # the course's flag: exactly N
    assert not parsed("--no-drive-check").drive_check and parsed("--no-drive-check").epochs == 240


class ScriptedCheck:
    """A driving check that fails its first `failures` calls, then passes."""
    bars = {"left": 0.98}

    def __init__(self, failures: int):
        self.failures, self.calls = failures, 0

    def __call__(self):
        self.calls += 1
        passed = self.calls > self.failures
        return passed, 1.0 if passed else 0.5, "left 50 of 100 (bar 0.98)"


def checked_fit(tmp_path, monkeypatch, failures: int, epochs: int = 4, restore: bool = False):
    """fitting.Training's loop on a linear model (as test_training's tiny_fit), its default
    length `epochs` under the scripted check; (the log's rows, the check, the rates)."""
    import keras

    check = ScriptedCheck(failures)
    monkeypatch.setattr(evaluation, "DrivingCheck", lambda *args, **kwargs: check)
    monkeypatch.setattr(fitting, "MAX_EPOCHS", 10)
    inputs = keras.Input(shape=(3,))
    model = keras.Model(inputs, keras.layers.Dense(2)(inputs))
    args = argparse.Namespace(lr=1e-3, lr_half_life=2.0, epochs=epochs, seed=0, restore=restore,
                              data_dir=str(tmp_path), policy_file=str(tmp_path / "p.keras"),
                              drive_check=True, kind="IL", scenario="intersection", goal="left")
    rng = np.random.default_rng(0)
    x, y = rng.standard_normal((64, 3)).astype(np.float32), rng.standard_normal((64, 2)).astype(np.float32)
    rates = []
    with fitting.Training(model, x, y, args, batch_size=16) as training:
        train_epoch = training.compiled_epoch(train_il.train_step, lambda t, p: keras.ops.mean((t - p) ** 2))
        for epoch in training.epochs():
            rates.append(float(training.optimizer.learning_rate.numpy()))
            training.log(epoch, train_epoch(training.shuffled(epoch)))
    return training.log_rows, check, rates


def checked_epochs(rows):
    return [row["epoch"] for row in rows if not math.isnan(row.get("validation", math.nan))]


def test_a_policy_that_drives_after_the_default_epochs_trains_no_more(tmp_path, monkeypatch, capsys):
    rows, check, rates = checked_fit(tmp_path, monkeypatch, failures=0)
    assert len(rows) == 4 and check.calls == 1 and checked_epochs(rows) == [4]
    assert rates == pytest.approx([1e-3 * 0.5 ** (e / 2) for e in range(4)])  # the default schedule
    assert "epoch 4, the driving check: left 50 of 100 (bar 0.98); it drives: done" in capsys.readouterr().out
    assert pd.read_csv(tmp_path / "p.csv")["validation"].dropna().tolist() == [1.0]


def test_a_policy_that_does_not_drive_yet_trains_on_at_a_constant_rate(tmp_path, monkeypatch, capsys):
    rows, check, rates = checked_fit(tmp_path, monkeypatch, failures=2)
    # checked after the default's 4 epochs, then every 2 (half of them), passing at the third
    assert len(rows) == 8 and check.calls == 3 and checked_epochs(rows) == [4, 6, 8]
    assert rates[4:] == pytest.approx([1e-3] * 4)  # the rate back at --lr, without halving
    out = capsys.readouterr().out
    assert "epoch 4, the driving check" in out and "training on at lr 0.001, checked every 2 epochs" in out


def test_restore_trains_the_default_epochs_more_then_checks(tmp_path, monkeypatch):
    """--restore without --epochs continues the halving schedule for the default's epochs,
    as it always did (N + N restored epochs are 2N), and then checks."""
    checked_fit(tmp_path, monkeypatch, failures=0)
    rows, check, rates = checked_fit(tmp_path, monkeypatch, failures=0, restore=True)
    assert len(rows) == 8 and check.calls == 1 and checked_epochs(rows) == [4, 8]
    assert rates == pytest.approx([1e-3 * 0.5 ** (e / 2) for e in range(4, 8)])


def test_the_check_trains_at_most_max_epochs(tmp_path, monkeypatch, capsys):
    rows, check, _ = checked_fit(tmp_path, monkeypatch, failures=99)
    assert len(rows) == 10 and checked_epochs(rows) == [4, 6, 8, 10]  # MAX_EPOCHS, set to 10 here
    assert "below the bar after 10 epochs" in capsys.readouterr().out
    assert (tmp_path / "p.keras").exists()  # saved as it is


def test_the_driving_check_drives_the_policy_on_its_own_seeds():
    """A shipped policy passes its check; the same network with its output zeroed (it holds
    still) fails it. CoIL is held to every command's bar; a policy without a bar is not
    checked. The seeds are the check's own, not the test scripts' (0 on)."""
    model = policy_files.load_policy(policy_files.policy_path("policies", "intersection", "left", "IL"))
    passed, lowest, line = evaluation.DrivingCheck(model, "IL", "intersection", "left")()
    assert passed and lowest >= targets.find(targets.SUCCESS, "IL", "intersection", "left").bar
    assert "seeds 500000..500099" in line and evaluation.VALIDATION_SEED >= 100_000
    last = model.layers[-1]
    last.set_weights([np.zeros_like(w) for w in last.get_weights()])
    passed, lowest, line = evaluation.DrivingCheck(model, "IL", "intersection", "left", episodes=10)()
    assert not passed and lowest == 0.0 and "left 0 of 10 (bar 0.98)" in line
    coil = evaluation.DrivingCheck(None, "CoIL", "intersection", "all")
    assert coil.bars == {goal: 0.98 for goal in goals["intersection"]}
    assert evaluation.DrivingCheck(None, "IL", "lanechange", "left").bars == {}


def shipped_logs():
    """(folder, kind, scenario, goal) of every shipped policy trained by the default command."""
    logs = []
    for folder in ("policies", "policies/expert"):
        for kind, scenario, goal in [("IL", "intersection", g) for g in (*goals["intersection"], "all")] \
                + [("ILDIST", "intersection", g) for g in goals["intersection"]] \
                + [("CoIL", "intersection", "all")]:
            logs.append((folder, kind, scenario, goal))
    return logs


@pytest.mark.parametrize("folder, kind, scenario, goal", shipped_logs(),
                         ids=lambda value: str(value).replace("/", "-"))
def test_every_shipped_policy_passed_its_driving_check_after_the_default_epochs(folder, kind, scenario, goal):
    """The shipped policies are the default commands': each log ends with one driving
    check, passed, at the script's default epochs."""
    log = pd.read_csv(policy_files.log_path(policy_files.policy_path(folder, scenario, goal, kind)))
    checked = log.dropna(subset=["validation"])
    bar = min(targets.find(targets.SUCCESS, kind, scenario, name).bar
              for name in (goals[scenario] if kind == "CoIL" else [goal]))
    assert len(checked) == 1 and checked["epoch"].iloc[0] == log["epoch"].iloc[-1]
    assert checked["validation"].iloc[0] >= bar


# Trained on another CPU before the log had a `validation` column, so their bits are not
# this machine's retraining (README, Reproduce): their check is run here instead.
LOGGED_BEFORE_THE_CHECK = [("ILDIST", scenario, goal) for scenario in ("lanechange", "circularroad")
                           for goal in goals[scenario]]


@pytest.mark.slow  # four policies' validation episodes
@pytest.mark.parametrize("kind, scenario, goal", LOGGED_BEFORE_THE_CHECK)
def test_the_shipped_policies_logged_before_the_check_pass_it(kind, scenario, goal):
    path = policy_files.policy_path("policies", scenario, goal, kind)
    log = pd.read_csv(policy_files.log_path(path))
    assert "validation" not in log and len(log) == 200  # train_ildist.py's default epochs there
    passed, lowest, line = evaluation.DrivingCheck(policy_files.load_policy(path), kind, scenario, goal)()
    assert passed, line
