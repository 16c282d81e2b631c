"""DAgger: dagger.py's labelled rollouts on scripted policies and its in-process runs of a
train script, and train_dagger.py end to end on a few rounds of tiny training in a temporary
folder (in this process; Ctrl-C in a process of its own, as a student presses it), then
test_il.py --kind DAgger on its policy."""
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

import train_dagger
from hri import dagger
from hri import errors, policy_files
import utils
from carlo.experts import intersection_expert
from conftest import run_main

# Under pytest-xdist one worker builds the module's shared runs and runs every test that uses them.
pytestmark = pytest.mark.xdist_group("dagger")
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.path.join(REPO, "data")
STRAIGHT = utils.goals["intersection"].index("straight")


def script(name, *args, cwd, timeout=180):
    env = dict(os.environ, TF_CPP_MIN_LOG_LEVEL="3", PYTHONPATH=REPO)
    return subprocess.run([sys.executable, os.path.join(REPO, name), *map(str, args)], cwd=cwd,
                          env=env, capture_output=True, text=True, timeout=timeout)


def assert_clean_error(result, *phrases):
    assert result.returncode == 2, result.stdout + result.stderr
    assert "Traceback" not in result.stderr, result.stderr
    for phrase in phrases:
        assert phrase in result.stderr, result.stderr


def veering(obs):
    """A poor policy: the expert's action with a steady pull to the left, which leaves the lane."""
    return intersection_expert(obs, STRAIGHT, noise=False) + np.array([0.5, 0.0])


# ---- dagger.py --------------------------------------------------------------------------
def test_labels_are_the_experts_on_the_states_the_policy_visits():
    labelled = dagger.label_rollouts("intersection", "straight", veering, 300, seed=(0, 1))
    rows = labelled["rows"]
    assert len(rows) >= 300 and rows.shape[1] == utils.obs_sizes["intersection"] + 2
    np.testing.assert_allclose(rows[:, 5:], intersection_expert(rows[:, :5], STRAIGHT, noise=False))
    drives = utils.split_drives("intersection", rows)
    assert len(drives) == labelled["drives"]
    # The veering policy leaves the lane: its states are not the expert's lane-keeping ones.
    assert labelled["success"] == 0.0 and np.abs(rows[:, 0] - 42.45).max() > 5.0
    again = dagger.label_rollouts("intersection", "straight", veering, 300, seed=(0, 1))
    np.testing.assert_array_equal(rows, again["rows"])  # seeded: the same labels again
    other = dagger.label_rollouts("intersection", "straight", veering, 300, seed=(0, 2))
    assert not np.array_equal(rows[:50], other["rows"][:50])


def test_beta_one_drives_with_the_expert():
    expert_driven = dagger.label_rollouts("intersection", "straight", veering, 300, (0, 1), beta=1.0)
    assert expert_driven["success"] == 1.0
    assert np.abs(expert_driven["rows"][:, 0] - 42.45).max() < 1.0  # it keeps its lane
    assert dagger.beta_schedule(0.5, 3) == [0.5, 0.25, 0.125]
    assert dagger.beta_schedule(0.0, 2) == [0.0, 0.0]


def test_unknown_labeller_is_refused():
    with pytest.raises(ValueError, match="unknown labeller 'human': choose one of expert"):
        dagger.label_rollouts("intersection", "straight", veering, 10, 0, labeller="human")


# ---- train_dagger.py and test_il.py --kind DAgger ---------------------------------------
TINY = ["--scenario", "intersection", "--goal", "straight", "--data-dir", DATA, "--drives", 3,
        "--labels", 200, "--epochs", 2, "--episodes", 10]


@pytest.fixture(scope="module")
def dagger_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("dagger")
    result = run_main("train_dagger.py", *TINY, "--rounds", 2, "--policy-dir", "policies", cwd=folder)
    assert result.returncode == 0, result.stdout + result.stderr
    return folder, result


@pytest.mark.slow  # an end-to-end run of the script
def test_train_dagger_saves_the_policy_the_log_and_the_data(dagger_run):
    folder, result = dagger_run
    policy = folder / "policies" / "intersection_straight_DAgger.keras"
    log = pd.read_csv(folder / "policies" / "intersection_straight_DAgger.csv")
    assert policy.exists()
    assert list(log["round"]) == [0, 1, 2]
    assert list(log["beta"]) == [0.0, 0.5, 0.25]
    assert log["success"].between(0, 1).all() and (log["low"] <= log["success"]).all()
    assert log["labelled_states"].iloc[0] == 0 and (log["labelled_states"].iloc[1:] >= [200, 400]).all()
    human_rows = sum(len(d) for d in utils.split_drives(
        "intersection", np.load(os.path.join(DATA, "intersection_straight.npy")))[:3])
    assert (log["rows"] == human_rows + log["labelled_states"]).all()
    data = np.load(folder / "policies" / "DAgger_data" / "intersection_straight.npy")
    assert len(data) == log["rows"].iloc[-1]
    assert "round 2/2" in result.stdout and "Success Rate = " in result.stdout
    assert not [name for name in os.listdir(folder / "policies") if name.startswith(".")]  # no temp files
    model = policy_files.load_policy(str(policy))
    assert model.outputs[0].shape[-1] == 2


@pytest.mark.slow  # an end-to-end run of the script
def test_test_il_scores_the_dagger_policy(dagger_run):
    folder, _ = dagger_run
    result = run_main("test_il.py", "--scenario", "intersection", "--goal", "straight", "--kind", "DAgger",
                      "--episodes", 5, "--policy-dir", "policies", cwd=folder)
    assert result.returncode == 0, result.stderr
    assert "Success Rate = " in result.stdout
    missing = script("test_il.py", "--scenario", "intersection", "--goal", "left", "--kind", "DAgger",
                     "--policy-dir", "policies", cwd=folder)
    assert_clean_error(missing, "no trained policy at policies/intersection_left_DAgger.keras",
                       "python train_dagger.py --scenario intersection --goal left")


def in_process_error(capsys, argv):
    """What train_dagger.py prints and its exit code for `argv`, run in this process."""
    with pytest.raises(SystemExit) as exit_:
        with errors.reported():
            train_dagger.main([str(arg) for arg in argv])
    return subprocess.CompletedProcess(argv, exit_.value.code, *capsys.readouterr())


def test_bad_input_is_a_clear_error(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    bad_goal = in_process_error(capsys, ["--scenario", "intersection", "--goal", "north"])
    assert_clean_error(bad_goal, "invalid choice: 'north'", "left, straight, right")
    all_goals = in_process_error(capsys, ["--scenario", "intersection", "--goal", "all"])
    assert_clean_error(all_goals, "invalid choice: 'all'")
    lanechange = in_process_error(capsys, ["--scenario", "lanechange", "--goal", "left"])
    assert_clean_error(lanechange, "only the intersection's files can be split into drives")
    too_many = in_process_error(capsys, ["--scenario", "intersection", "--goal", "left",
                                         "--data-dir", DATA, "--drives", 100000])
    assert_clean_error(too_many, "--drives 100000", "holds only 400 drives")
    # As a student runs it: the error line and the exit code come from the script.
    no_data = script("train_dagger.py", "--scenario", "intersection", "--goal", "left", cwd=tmp_path)
    assert_clean_error(no_data, "no demonstrations at data/intersection_left.npy",
                       "python collect_data.py --scenario intersection --goal left --out data")
    assert not (tmp_path / "policies").exists()


def test_a_failed_round_says_what_the_train_script_would(tmp_path):
    """run_train_script: an error of the train script in this process is a ScriptExit with
    its exit code and what it printed, ending with the line the script prints."""
    argv = ["--scenario", "intersection", "--goal", "left", "--data-dir", tmp_path / "nowhere"]
    with pytest.raises(dagger.ScriptExit) as failed:
        dagger.run_train_script(train_dagger.TRAIN_IL, argv)
    assert failed.value.code == 2
    assert failed.value.output.endswith(
        f"train_il.py: error: no demonstrations at {tmp_path / 'nowhere' / 'intersection_left.npy'}: "
        f"make them with `python collect_data.py --scenario intersection --goal left "
        f"--out {tmp_path / 'nowhere'}`\n")
    with pytest.raises(dagger.ScriptExit) as usage:
        dagger.run_train_script(train_dagger.TRAIN_IL, ["--scenario", "intersection"])
    assert usage.value.code == 2 and "the following arguments are required: --goal" in usage.value.output


@pytest.mark.slow  # an end-to-end run of the script
def test_ctrl_c_keeps_the_rounds_done(tmp_path):
    env = dict(os.environ, TF_CPP_MIN_LOG_LEVEL="3", PYTHONPATH=REPO)
    command = [*TINY, "--rounds", 50, "--policy-dir", "policies"]
    process = subprocess.Popen([sys.executable, os.path.join(REPO, "train_dagger.py"), *map(str, command)],
                               cwd=tmp_path, env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    log = tmp_path / "policies" / "intersection_straight_DAgger.csv"
    deadline = time.monotonic() + 120
    while not log.exists() and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.1)
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=120)
    assert process.returncode == 130, out + err
    assert "interrupted: kept rounds 0.." in err
    rounds = pd.read_csv(log)["round"].tolist()
    assert rounds == list(range(len(rounds))) and len(rounds) < 51
    policy_files.load_policy(str(tmp_path / "policies" / "intersection_straight_DAgger.keras"))


@pytest.mark.slow  # an end-to-end run of the script
def test_the_same_seed_gives_the_same_rounds(dagger_run, tmp_path, monkeypatch, capsys):
    """The subprocess's rounds again, from train_dagger.main in this process."""
    folder, _ = dagger_run
    monkeypatch.chdir(tmp_path)
    assert train_dagger.main([str(arg) for arg in [*TINY, "--rounds", 1, "--policy-dir", "policies"]]) == 0
    assert "round 1/1" in capsys.readouterr().out
    columns = ["round", "beta", "labelled_drives", "labelled_states", "rows", "rollout_success", "success"]
    first = pd.read_csv(folder / "policies" / "intersection_straight_DAgger.csv")[columns].iloc[:2]
    second = pd.read_csv(tmp_path / "policies" / "intersection_straight_DAgger.csv")[columns]
    pd.testing.assert_frame_equal(first, second)
