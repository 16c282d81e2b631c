"""The three training scripts and the library they train with (hri.fitting, train_args,
training_data, features, policy_files): each script runs end to end on tiny data in a
temporary folder, in this process (their `main(argv)`, the library's `Training`) where a property
is not about the command line; train_il.py also as a student runs it (a subprocess), and a
fresh process loads what each saved.

A subprocess costs a TensorFlow import (a few seconds), so the runs are shared between
tests through a module-scoped fixture.
"""
import argparse
import contextlib
import io
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

import train_coil
import train_il
import train_ildist
from hri import errors, fitting, policy_files, train_args
import utils
from conftest import run_main
from hri.policy_files import TRAIN_SCRIPTS

# Under pytest-xdist one worker builds the module's shared runs and runs every test that uses them.
pytestmark = pytest.mark.xdist_group("training")
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCRIPTS = {"IL": "train_il.py", "ILDIST": "train_ildist.py", "CoIL": "train_coil.py"}
MODULES = {"IL": train_il, "ILDIST": train_ildist, "CoIL": train_coil}
# Rows per goal file: more than one ILDIST batch (8192), so an epoch has several steps.
ROWS = 9000


def run_script(kind, *args, cwd, timeout=240):
    env = dict(os.environ, TF_CPP_MIN_LOG_LEVEL="3", PYTHONPATH=REPO)
    return subprocess.run([sys.executable, os.path.join(REPO, SCRIPTS[kind]), *map(str, args)],
                          cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


def write_intersection_data(folder, rows=ROWS, seed=0, action_scale=1.0):
    """Synthetic intersection demonstrations: plausible observations, smooth actions."""
    os.makedirs(folder, exist_ok=True)
    rng = np.random.default_rng(seed)
    for k, goal in enumerate(utils.goals["intersection"]):
        iy = rng.uniform(30, 90, rows)
        obs = np.stack([42.45 + rng.normal(0, 0.5, rows), rng.uniform(0, 110, rows),
                        rng.uniform(0, 10, rows), np.pi / 2 + rng.normal(0, 0.3, rows), iy], axis=1)
        steering = 0.3 * np.tanh((obs[:, 1] - iy) / 10) * (1 - k) - 0.5 * (obs[:, 3] - np.pi / 2)
        throttle = 0.5 * (8 - obs[:, 2]) + 0.05 * rng.normal(size=rows)
        actions = action_scale * np.stack([steering, throttle], axis=1)
        np.save(os.path.join(folder, f"intersection_{goal}.npy"), np.concatenate([obs, actions], axis=1))


def run_here(kind, *args):
    """The script's `main(argv)` in this process, as `python <script> *args` would run it
    (under errors.reported): a CompletedProcess with what it printed."""
    out, err, code = io.StringIO(), io.StringIO(), 0
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            with errors.reported():
                MODULES[kind].main([str(arg) for arg in args])
        except SystemExit as exit_:
            code = exit_.code
    import keras

    keras.backend.clear_session()
    return subprocess.CompletedProcess([SCRIPTS[kind], *args], code, out.getvalue(), err.getvalue())


def train_here(kind, folder, *extra, epochs=2, goal="left"):
    """train() in this process: the folder's data and policies."""
    goal_args = [] if kind == "CoIL" else ["--goal", goal]
    return run_here(kind, "--scenario", "intersection", *goal_args, "--epochs", epochs,
                    "--data-dir", os.path.join(folder, "data"),
                    "--policy-dir", os.path.join(folder, "policies"), *extra)


def policy_file(folder, kind, goal="left"):
    return policy_files.policy_path(os.path.join(folder, "policies"), "intersection", goal, kind)


def assert_clean_error(result, *phrases, code=None):
    """A failure with a one-line reason and no Python traceback."""
    assert result.returncode != 0, result.stdout + result.stderr
    if code is not None:
        assert result.returncode == code, result.stderr
    assert "Traceback" not in result.stderr, result.stderr
    for phrase in phrases:
        assert phrase in result.stderr, result.stderr


def sample_obs(n=64, seed=1):
    rng = np.random.default_rng(seed)
    return np.stack([42.45 + rng.normal(0, 0.5, n), rng.uniform(0, 110, n), rng.uniform(0, 10, n),
                     np.pi / 2 + rng.normal(0, 0.3, n), rng.uniform(30, 90, n)], axis=1).astype(np.float32)


def call(model, kind, obs, u=None):
    if kind == "CoIL":
        u = np.zeros(len(obs), np.int32) if u is None else np.asarray(u, np.int32)
        return model([obs, u]).numpy()
    return model(obs).numpy()


# ---- shared runs ------------------------------------------------------------------------
@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """For each kind: 2 epochs in one run of the script ("full": IL's as a subprocess, as
    a student runs it, the others in this process), and in this process 1 epoch ("first")
    then 1 restored ("restored") in another folder; and IL's 2 epochs with another seed
    ("other_seed"), in this process too. The subprocess runs while this process trains."""
    root = tmp_path_factory.mktemp("training")
    folders = {}
    for kind in SCRIPTS:
        for name in ("full", "split"):
            folders[kind, name] = root / kind / name
            write_intersection_data(folders[kind, name] / "data")
    folders["IL", "other_seed"] = root / "IL" / "other_seed"
    write_intersection_data(folders["IL", "other_seed"] / "data")
    env = dict(os.environ, TF_CPP_MIN_LOG_LEVEL="3", PYTHONPATH=REPO)
    command = [sys.executable, os.path.join(REPO, SCRIPTS["IL"]), "--scenario", "intersection",
               "--goal", "left", "--epochs", "2", "--data-dir", "data", "--policy-dir", "policies"]
    process = subprocess.Popen(command, cwd=folders["IL", "full"], env=env, text=True,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    results = {kind: {} for kind in SCRIPTS}
    for kind in ("ILDIST", "CoIL"):
        results[kind]["full"] = (folders[kind, "full"], train_here(kind, folders[kind, "full"]))
    for kind in SCRIPTS:
        results[kind]["first"] = (folders[kind, "split"], train_here(kind, folders[kind, "split"], epochs=1))
        results[kind]["restored"] = (folders[kind, "split"],
                                     train_here(kind, folders[kind, "split"], "--restore", epochs=1))
    results["IL"]["other_seed"] = (folders["IL", "other_seed"],
                                   train_here("IL", folders["IL", "other_seed"], "--seed", 1))
    out, err = process.communicate(timeout=240)
    results["IL"]["full"] = (folders["IL", "full"],
                             subprocess.CompletedProcess(process.args, process.returncode, out, err))
    return results


@pytest.mark.parametrize("kind", SCRIPTS)
@pytest.mark.slow  # an end-to-end run of the script
def test_script_trains_saves_and_logs(runs, kind):
    folder, result = runs[kind]["full"]
    assert result.returncode == 0, result.stderr
    assert "epoch 2/2" in result.stderr  # the progress bar, with the loss
    assert "loss" in result.stderr
    path = policy_file(folder, kind)
    assert os.path.exists(path)
    assert not [name for name in os.listdir(os.path.dirname(path)) if name.startswith(".")]  # no temp files left
    umask = os.umask(0)
    os.umask(umask)
    assert os.stat(path).st_mode & 0o777 == 0o666 & ~umask  # not mkstemp's private 0600
    log = pd.read_csv(policy_files.log_path(path))
    assert list(log["epoch"]) == [1, 2]
    assert {"epoch", "loss", "lr", "lr_half_life", "seconds"} <= set(log.columns)
    assert np.all(np.isfinite(log["loss"]))


@pytest.mark.slow  # an end-to-end run of the script
def test_saved_policies_load_in_a_fresh_process_and_give_the_same_outputs(runs, tmp_path):
    """Round trip: what a process that only imports keras gets from each saved file equals
    what load_policy gives here (no custom layers to register)."""
    obs = sample_obs()
    np.save(tmp_path / "obs.npy", obs)
    paths = [policy_file(runs[kind]["full"][0], kind) for kind in SCRIPTS]
    code = ("import sys, numpy as np, keras\n"
            "o = np.load(sys.argv[1])\n"
            "for k, path in enumerate(sys.argv[2:]):\n"
            "    m = keras.models.load_model(path, compile=False)\n"
            "    y = m([o, np.zeros(len(o), np.int32)]) if len(m.inputs) == 2 else m(o)\n"
            "    np.save(f'{sys.argv[1]}.{k}.npy', np.asarray(y))\n")
    env = dict(os.environ, TF_CPP_MIN_LOG_LEVEL="3")
    subprocess.run([sys.executable, "-c", code, str(tmp_path / "obs.npy"), *paths],
                   check=True, env=env, timeout=120)
    for k, (kind, width) in enumerate([("IL", 2), ("ILDIST", 6), ("CoIL", 2)]):
        here = call(policy_files.load_policy(paths[k]), kind, obs)
        assert here.shape == (len(obs), width)
        np.testing.assert_array_equal(np.load(f"{tmp_path / 'obs.npy'}.{k}.npy"), here, err_msg=kind)


@pytest.mark.parametrize("kind", SCRIPTS)
@pytest.mark.slow  # an end-to-end run of the script
def test_restore_continues_exactly(runs, kind):
    """Problem 1(iv): 1 epoch, then 1 more with --restore, ends where 2 epochs in one run end:
    Adam's moments and step count, the epoch count and the shuffling all continue."""
    full_folder, full = runs[kind]["full"]
    split_folder, first = runs[kind]["first"]
    _, restored = runs[kind]["restored"]
    for result in (full, first, restored):
        assert result.returncode == 0, result.stderr
    assert "epoch 2/2" in restored.stderr
    import keras

    one_run = keras.models.load_model(policy_file(full_folder, kind))
    two_runs = keras.models.load_model(policy_file(split_folder, kind))
    for a, b in zip(one_run.weights, two_runs.weights):
        np.testing.assert_allclose(b.numpy(), a.numpy(), rtol=0, atol=1e-7, err_msg=a.path)
    for a, b in zip(one_run.optimizer.variables, two_runs.optimizer.variables):
        np.testing.assert_allclose(b.numpy(), a.numpy(), rtol=0, atol=1e-7, err_msg=a.path)
    log_one = pd.read_csv(policy_files.log_path(policy_file(full_folder, kind)))
    log_two = pd.read_csv(policy_files.log_path(policy_file(split_folder, kind)))
    assert list(log_two["epoch"]) == [1, 2]
    np.testing.assert_allclose(log_two["loss"], log_one["loss"], rtol=1e-6)


@pytest.mark.slow  # an end-to-end run of the script
def test_the_seed_decides_the_policy(runs):
    """Same seed, same policy, across processes (the full and the split run's first epoch
    agree, see above); another seed gives other weights."""
    full_folder, _ = runs["IL"]["full"]
    other_folder, other = runs["IL"]["other_seed"]
    assert other.returncode == 0, other.stderr
    a = policy_files.load_policy(policy_file(full_folder, "IL")).get_weights()
    b = policy_files.load_policy(policy_file(other_folder, "IL")).get_weights()
    assert not np.allclose(a[-2], b[-2])


@pytest.mark.slow  # an end-to-end run of the script
def test_ildist_covariance_is_positive_definite(runs):
    folder, _ = runs["ILDIST"]["full"]
    model = policy_files.load_policy(policy_file(folder, "ILDIST"))
    obs = sample_obs(2000)
    obs[:500] *= np.float32(50.0)  # far outside the data, too
    cov = model(obs).numpy()[:, 2:].reshape(-1, 2, 2).astype(np.float64)
    np.testing.assert_allclose(cov[:, 0, 1], cov[:, 1, 0], rtol=1e-6)
    assert np.all(np.linalg.eigvalsh(cov) > 0)
    # The intersection's floor (a person's drives): no standard deviation below it.
    floor = train_ildist.KEYBOARD_MIN_STD ** 2
    assert np.all(np.diagonal(cov, axis1=1, axis2=2) >= floor * (1 - 1e-5))


def test_ildist_floor_is_the_smallest_covariance_the_network_can_give():
    """With the Cholesky factor's outputs driven to zero (softplus of a large negative),
    the covariance is the floor, min_std^2 I."""
    x = sample_obs(256)
    model = train_ildist.build_model(x, "intersection", "floored", min_std=0.2)
    layer = model.get_layer("cholesky")
    kernel, bias = layer.get_weights()
    layer.set_weights([np.zeros_like(kernel), np.array([-50.0, 0.0, -50.0], np.float32)])
    cov = model(x).numpy()[:, 2:]
    np.testing.assert_allclose(cov, np.tile([0.04, 0.0, 0.0, 0.04], (len(x), 1)), atol=1e-7)


@pytest.mark.slow  # an end-to-end run of the script
def test_coil_command_picks_the_head_row_by_row(runs):
    folder, _ = runs["CoIL"]["full"]
    model = policy_files.load_policy(policy_file(folder, "CoIL"))
    obs = sample_obs(30)
    per_goal = [call(model, "CoIL", obs, np.full(30, g)) for g in range(3)]
    assert not np.allclose(per_goal[0], per_goal[2])  # the heads differ
    mixed_u = np.arange(30) % 3
    mixed = call(model, "CoIL", obs, mixed_u)
    np.testing.assert_allclose(mixed, np.choose(mixed_u[:, None], per_goal), rtol=1e-6, atol=1e-7)


# ---- the NaN guard and Ctrl-C -----------------------------------------------------------
@pytest.mark.slow  # an end-to-end run of the script
def test_a_diverging_loss_stops_training_and_leaves_the_policy_untouched(runs, tmp_path):
    folder, _ = runs["IL"]["full"]
    shutil.copytree(folder / "policies", tmp_path / "policies")
    path = policy_file(tmp_path, "IL")
    before = open(path, "rb").read(), open(policy_files.log_path(path), "rb").read()
    write_intersection_data(tmp_path / "data", action_scale=1e30)  # finite data, infinite squared error
    result = train_here("IL", tmp_path, epochs=3)
    assert_clean_error(result, "diverged", code=1)
    assert (open(path, "rb").read(), open(policy_files.log_path(path), "rb").read()) == before
    assert sorted(os.listdir(tmp_path / "policies")) == sorted(os.listdir(folder / "policies"))  # no temp files


def tiny_fit(tmp_path, loss_fn=None, train_step=None, rows=64, epochs=3, **args):
    """The train scripts' loop (fitting.Training) on a 3-input linear model and random rows,
    saving to tmp_path/p.keras; the log's rows."""
    import keras

    inputs = keras.Input(shape=(3,))
    model = keras.Model(inputs, keras.layers.Dense(2)(inputs))
    args = argparse.Namespace(**{"lr": 1e-3, "lr_half_life": 75.0, "epochs": epochs, "seed": 0,
                                 "restore": False, "data_dir": str(tmp_path),
                                 "policy_file": str(tmp_path / "p.keras"), **args})
    rng = np.random.default_rng(0)
    x = rng.standard_normal((rows, 3)).astype(np.float32)
    y = rng.standard_normal((rows, 2)).astype(np.float32)
    with fitting.Training(model, x, y, args, batch_size=16) as training:
        train_epoch = training.compiled_epoch(train_step or train_il.train_step,
                                              loss_fn or (lambda t, p: keras.ops.mean((t - p) ** 2)))
        for epoch in training.epochs():
            training.log(epoch, train_epoch(training.shuffled(epoch)))
    return training.log_rows


def test_fit_raises_on_a_nan_loss_and_saves_nothing(tmp_path):
    with pytest.raises(errors.UserError, match="the loss became nan in epoch 1: training diverged") as err:
        tiny_fit(tmp_path, loss_fn=lambda t, p: np.float32("nan") * p[0, 0])
    assert err.value.code == 1
    assert not os.listdir(tmp_path)
    with pytest.raises(errors.UserError, match="no demonstrations to train on in") as err:
        tiny_fit(tmp_path, rows=0)
    assert err.value.code == 2


def test_the_train_step_runs_inside_the_compiled_epoch(tmp_path, capsys):
    """The compiled epoch calls the script's step while it traces its tf.function, never
    eagerly, with the batch's rows (16 here) and the optimizer it saves."""
    import tensorflow as tf

    calls = []

    def step(model, optimizer, loss_fn, inputs, targets):
        calls.append((tf.executing_eagerly(), inputs.shape[-1], targets.shape[-1]))
        return train_il.train_step(model, optimizer, loss_fn, inputs, targets)

    log = tiny_fit(tmp_path, train_step=step)
    assert calls and all(call == (False, 3, 2) for call in calls)
    assert len(calls) <= 2  # traced (once, maybe twice), not run per batch in Python
    assert [row["epoch"] for row in log] == [1, 2, 3] and "saved" in capsys.readouterr().out


@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_a_signal_stops_fit_after_the_epoch_saved(tmp_path, monkeypatch, stop):
    """Ctrl-C and SIGTERM during training: the epoch under way ends, the policy is saved with
    its optimizer state, and leaving the loop raises Stopped with 128 + the signal's number."""
    import keras

    real_bar = utils.progress_bar

    def signalling_bar(*args, **kwargs):  # the signal arrives as the first epoch ends
        bar = real_bar(*args, **kwargs)
        update = bar.update
        bar.update = lambda *a: (update(*a), os.kill(os.getpid(), stop))
        return bar

    monkeypatch.setattr(utils, "progress_bar", signalling_bar)
    with pytest.raises(errors.Stopped, match=r"interrupted: saved the policy after epoch 1 to "
                                             r".*p.keras \(continue with --restore\)") as err:
        tiny_fit(tmp_path, epochs=1000)
    assert err.value.code == 128 + stop
    saved = keras.models.load_model(tmp_path / "p.keras")
    assert int(saved.optimizer.iterations.numpy()) == 64 // 16
    assert len(pd.read_csv(tmp_path / "p.csv")) == 1


@contextlib.contextmanager
def training_past_epoch_1(folder, scenario):
    """train_il.py as a student runs it, for a million epochs on `folder`/data (its goal
    left) into `folder`/policies: (the process, its stderr so far) once the first epoch's
    line shows (the progress bar, redrawn with \\r): the second epoch is under way. Killed
    at the end."""
    env = dict(os.environ, TF_CPP_MIN_LOG_LEVEL="3", PYTHONPATH=REPO)
    process = subprocess.Popen(
        [sys.executable, os.path.join(REPO, "train_il.py"), "--scenario", scenario, "--goal",
         "left", "--epochs", "1000000", "--data-dir", "data", "--policy-dir", "policies"],
        cwd=folder, env=env, stderr=subprocess.PIPE, text=True)
    try:
        seen = ""
        while "epoch 1/" not in seen:
            seen += process.stderr.read(1)
            assert process.poll() is None and len(seen) < 20000, seen
        yield process, seen
    finally:
        process.kill()


@pytest.mark.slow  # an end-to-end run of the script
def test_ctrl_c_saves_the_epochs_done_and_exits(runs, tmp_path):
    """Ctrl-C (the script as a student runs it) saves the epochs done, atomically, and
    exits with 130 (128 + SIGINT); SIGTERM's 143 comes the same way (the test above)."""
    stop = signal.SIGINT
    folder, _ = runs["IL"]["full"]
    shutil.copytree(folder / "data", tmp_path / "data")
    with training_past_epoch_1(tmp_path, "intersection") as (process, seen):
        watched_from = time.monotonic()
        while time.monotonic() - watched_from < 1.5:  # the bar moves at least twice a second
            seen += process.stderr.read(1)
        redraws = len(re.findall(r"epoch (\d+)/", seen.split("epoch 1/", 1)[1]))
        assert redraws >= 3, seen
        process.send_signal(stop)
        rest = process.communicate(timeout=60)[1]
    assert process.returncode == 128 + stop, rest
    assert "interrupted: saved" in rest and "Traceback" not in rest, rest
    path = policy_file(tmp_path, "IL")
    log = pd.read_csv(policy_files.log_path(path))
    import keras

    saved = keras.models.load_model(path)
    steps_per_epoch = math.ceil(ROWS / 4096)
    assert int(saved.optimizer.iterations.numpy()) == steps_per_epoch * len(log) > 0


@pytest.mark.slow  # an end-to-end run of the script
def test_ctrl_c_twice_quits_at_once_without_saving(tmp_path):
    """Two Ctrl-C 0.3 s apart, both while TensorFlow runs an epoch (of 2 million rows: a
    second or so): the process ends at the second, with 130 and no traceback, and writes no
    policy file, not even a half-written one."""
    rng = np.random.default_rng(0)
    (tmp_path / "data").mkdir()
    rows = rng.standard_normal((2_000_000, utils.obs_sizes["lanechange"] + 2), dtype=np.float32)
    np.save(tmp_path / "data" / "lanechange_left.npy", 0.1 * rows)
    with training_past_epoch_1(tmp_path, "lanechange") as (process, _):
        time.sleep(0.2)  # past the Python between two epochs (the shuffling), into TensorFlow's
        process.send_signal(signal.SIGINT)
        time.sleep(0.3)
        process.send_signal(signal.SIGINT)
        rest = process.communicate(timeout=60)[1]
    assert process.returncode == 128 + signal.SIGINT, rest
    assert "Ctrl-C again: quitting without saving" in rest, rest
    assert "Traceback" not in rest and "interrupted: saved" not in rest, rest
    assert not (tmp_path / "policies").exists(), os.listdir(tmp_path / "policies")


# ---- bad input ----------------------------------------------------------------------------
BAD_ARGUMENTS = [
    ("IL", ["--scenario", "intersection", "--goal", "up"], ["invalid choice: 'up'", "left, straight, right, all"]),
    ("ILDIST", ["--scenario", "lanechange", "--goal", "straight"], ["invalid choice: 'straight'", "left, right, all"]),
    ("CoIL", ["--scenario", "highway"], ["invalid choice: 'highway'", "intersection"]),
    ("IL", ["--scenario", "intersection", "--goal", "left", "--lr", "-1"], ["--lr"]),
    ("ILDIST", ["--scenario", "intersection", "--goal", "left", "--min-std", "0"], ["--min-std", "positive"]),
    ("IL", ["--scenario", "intersection", "--goal", "left", "--restore", "--policy-dir", "nowhere"],
     ["no saved policy at nowhere", "without --restore"]),
    ("CoIL", ["--scenario", "intersection", "--data-dir", "nowhere"], ["no demonstrations at nowhere", "collect_data.py"]),
]


@pytest.mark.parametrize("kind, args, phrases", BAD_ARGUMENTS)
def test_bad_arguments_are_clear_errors(tmp_path, monkeypatch, kind, args, phrases):
    """Each error comes before anything that loads TensorFlow (seeding, the network)."""
    def loads_tensorflow(*args, **kwargs):
        raise AssertionError("the error should come before TensorFlow loads")

    monkeypatch.setattr(fitting, "seed_everything", loads_tensorflow)
    monkeypatch.setattr(MODULES[kind], "build_model", loads_tensorflow)
    monkeypatch.chdir(tmp_path)
    assert_clean_error(run_here(kind, *args), *phrases, code=2)


@pytest.mark.parametrize("kind", [*SCRIPTS, "DAgger"])
@pytest.mark.parametrize("unwritable", ["under a file", "read-only"])
def test_an_unwritable_policy_dir_is_said_before_the_data_load(tmp_path, monkeypatch, kind,
                                                                unwritable):
    """Every train script says in one line that it cannot write its policy, before it reads
    the data or starts TensorFlow (which would train to the end, then lose the run)."""
    if unwritable == "under a file":
        folder = tmp_path / "a_file" / "policies"  # nobody, root included, can make it
        (tmp_path / "a_file").write_text("")
        reason = "Not a directory"
    else:
        if os.geteuid() == 0:
            pytest.skip("root writes in a read-only folder all the same")
        folder = tmp_path / "read_only"
        folder.mkdir(mode=0o555)
        reason = "Permission denied"

    def too_late(*args, **kwargs):
        raise AssertionError("the policy folder should be checked first")

    for module, name in ((utils, "load_data"), (fitting, "seed_everything")):
        monkeypatch.setattr(module, name, too_late)
    script = TRAIN_SCRIPTS[kind]
    goal = [] if kind == "CoIL" else ["--goal", "left"]
    result = run_main(script, "--scenario", "intersection", *goal, "--policy-dir", folder, cwd=tmp_path)
    assert_clean_error(result, code=2)
    assert result.stderr.splitlines() == [f"{script}: error: cannot write policies to {folder} "
                                          f"({reason}): choose a writable --policy-dir"]
    assert not (tmp_path / "a_file").is_dir()


@pytest.mark.parametrize("kind, args, phrases", [BAD_ARGUMENTS[0], BAD_ARGUMENTS[4], BAD_ARGUMENTS[6]],
                         ids=list(SCRIPTS))
def test_the_scripts_report_bad_input_at_once(tmp_path, kind, args, phrases):
    started = time.perf_counter()
    result = run_script(kind, *args, cwd=tmp_path)
    assert_clean_error(result, *phrases, code=2)
    assert time.perf_counter() - started < 20  # reported before TensorFlow is imported


@pytest.mark.slow  # an end-to-end run of the script
def test_restore_into_a_different_network_is_a_clear_error(runs, tmp_path):
    import keras

    folder, _ = runs["IL"]["full"]
    shutil.copytree(folder / "data", tmp_path / "data")
    os.makedirs(tmp_path / "policies")
    obs = keras.Input((5,))
    other = keras.Model(obs, keras.layers.Dense(2)(keras.layers.Dense(7)(obs)))
    other.compile(optimizer="adam")
    other.save(policy_file(tmp_path, "IL"))
    result = train_here("IL", tmp_path, "--restore", epochs=1)
    assert_clean_error(result, "does not fit", "without --restore", code=2)


def test_load_policy_errors_name_the_train_command(tmp_path):
    missing = policy_files.policy_path(str(tmp_path), "lanechange", "right", "ILDIST")
    with pytest.raises(FileNotFoundError, match="python train_ildist.py --scenario lanechange --goal right"):
        policy_files.load_policy(missing)
    coil = policy_files.policy_path(str(tmp_path), "intersection", "left", "CoIL")
    assert coil.endswith("intersection_all_CoIL.keras")
    with pytest.raises(FileNotFoundError, match=r"python train_coil.py --scenario intersection( |`)"):
        policy_files.load_policy(coil)
    broken = policy_files.policy_path(str(tmp_path), "intersection", "left", "IL")
    with open(broken, "wb") as handle:
        handle.write(b"not a keras file")
    with pytest.raises(ValueError, match="cannot read the policy file"):
        policy_files.load_policy(broken)
    with pytest.raises(ValueError, match="IL, ILDIST, CoIL"):
        policy_files.policy_path("policies", "intersection", "left", "GAIL")


def rewritten_keras_file(path, target, version, extra_argument):
    """A copy of the .keras file at `path` at `target`, its metadata saying Keras `version`
    saved it and its Dense layers given an argument this Keras does not know (as Keras 3.13
    gave them quantization_config, which 3.12 cannot read)."""
    import json
    import zipfile

    with zipfile.ZipFile(path) as source, zipfile.ZipFile(target, "w") as copy:
        for name in source.namelist():
            content = json.loads(source.read(name)) if name.endswith(".json") else source.read(name)
            if name == "metadata.json":
                content["keras_version"] = version
            if name == "config.json":
                for layer in content["config"]["layers"]:
                    if layer["class_name"] == "Dense":
                        layer["config"][extra_argument] = None
            copy.writestr(name, json.dumps(content) if name.endswith(".json") else content)


def test_an_unreadable_policy_file_is_called_what_it_is(tmp_path):
    """Garbage, a zip cut short, a file of a newer Keras: each said as such in one line with
    the command that trains it again, never Keras's 'File not found'; --restore says the same."""
    import keras

    inputs = keras.Input((5,))
    model = keras.Model(inputs, keras.layers.Dense(2)(inputs))
    model.compile(optimizer="adam")
    whole = tmp_path / "whole.keras"
    model.save(whole)
    retrain = "train it with `python train_il.py --scenario intersection --goal left --policy-dir "
    cases = {"garbage": ("it is not a Keras file (a .keras file is a zip archive; this one "
                         "begins b'not a keras file')"),
             "truncated": "it is truncated, a zip archive cut short (",
             "newer": (f"it was saved by Keras 99.0.0, newer than this Keras {keras.__version__}, "
                       "which fails on it (TypeError: Unrecognized keyword arguments passed to "
                       "Dense: {'new_in_99': None}); upgrade Keras (`pip install -U keras`) or "),
             "foreign": "cannot read the policy file"}
    for case, expected in cases.items():
        folder = tmp_path / case
        folder.mkdir()
        path = policy_files.policy_path(str(folder), "intersection", "left", "IL")
        if case == "garbage":
            (folder / os.path.basename(path)).write_bytes(b"not a keras file")
        elif case == "truncated":
            (folder / os.path.basename(path)).write_bytes(whole.read_bytes()[:5000])
        else:  # a Keras file this Keras fails on, said to be of a newer one or not
            rewritten_keras_file(whole, path, "99.0.0" if case == "newer" else "3.0.0", "new_in_99")
        with pytest.raises(policy_files.TrainingError) as err:
            policy_files.load_policy(path)
        message = str(err.value)
        assert expected in message and retrain + f"{folder}`" in message, message
        assert "File not found" not in message and "\n" not in message, message
        if case == "foreign":
            assert "newer" not in message and "Unrecognized keyword arguments" in message, message
    with pytest.raises(errors.UserError, match=r"--restore: cannot read the policy file .*p.keras: "
                                               r"it is not a Keras file \(") as err:
        (tmp_path / "p.keras").write_bytes(b"not a keras file")
        tiny_fit(tmp_path, restore=True)
    assert "train it with train_il.py, train_ildist.py or train_coil.py" in str(err.value)


# ---- the Gaussian ---------------------------------------------------------------------------
def random_gaussians(n, seed=0):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n, 2, 2)) * rng.uniform(0.01, 1.0, size=(n, 1, 1))
    cov = a @ np.swapaxes(a, 1, 2) + 1e-3 * np.eye(2)
    return rng.normal(size=(n, 2)), rng.normal(size=(n, 2)), cov


def reference_log_density(y, mean, cov):
    """Textbook formula with NumPy's inverse and determinant."""
    d = y - mean
    quadratic = np.einsum("ni,nij,nj->n", d, np.linalg.inv(cov), d)
    return -0.5 * quadratic - 0.5 * np.log(np.linalg.det(cov)) - np.log(2 * np.pi)


def test_tensorflow_gaussian_nll_matches_numpy_reference():
    import tensorflow as tf

    y, mean, cov = random_gaussians(500)
    nll = train_ildist.gaussian_nll(tf.constant(y), tf.constant(mean), tf.constant(cov)).numpy()
    np.testing.assert_allclose(nll, -reference_log_density(y, mean, cov), rtol=1e-9, atol=1e-9)
    nll32 = train_ildist.gaussian_nll(*(tf.constant(v, tf.float32) for v in (y, mean, cov))).numpy()
    np.testing.assert_allclose(nll32, nll, rtol=1e-3, atol=1e-3)


def test_carlo_does_not_import_tensorflow():
    code = "import sys, carlo, carlo.experts; print('tensorflow' in sys.modules or 'keras' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_a_long_run_saves_a_checkpoint_while_it_trains(tmp_path, monkeypatch):
    """Every CHECKPOINT_SECONDS the policy is saved (atomically) as well as at the end, so
    that even kill -9 loses little; with the interval at 0 every epoch is saved."""
    monkeypatch.setattr(fitting, "CHECKPOINT_SECONDS", 0.0)
    saved_after = []
    real_save = fitting._save
    monkeypatch.setattr(fitting, "_save", lambda model, path, rows: (
        saved_after.append(len(rows)), real_save(model, path, rows)))
    tiny_fit(tmp_path)
    assert saved_after == [1, 2, 3]
    assert (tmp_path / "p.keras").exists() and len(pd.read_csv(tmp_path / "p.csv")) == 3


def test_the_gaussian_policy_has_its_own_defaults_in_the_intersection():
    """train_ildist.py trains longer, with a wider floor under its standard deviations, on
    the intersection's people (docs/answers.md, Problems 2 and 4); elsewhere the defaults
    stay, and a flag given wins everywhere."""
    def parsed(*argv):
        return train_args.parse_args("ILDIST", "x", epochs=200, lr=3e-3, lr_half_life=50,
                                     argv=list(argv), min_std=0.01,
                                     intersection={"epochs": 400, "lr_half_life": 100, "min_std": 0.12,
                                                   "data_dir": "data/people"})

    there = parsed("--scenario", "intersection", "--goal", "left")
    assert (there.epochs, there.lr_half_life, there.min_std, there.data_dir) == (400, 100, 0.12, "data/people")
    elsewhere = parsed("--scenario", "lanechange", "--goal", "left")
    assert (elsewhere.epochs, elsewhere.lr_half_life, elsewhere.min_std, elsewhere.data_dir) == (200, 50, 0.01, "data")
    given = parsed("--scenario", "intersection", "--goal", "left", "--epochs", "3", "--lr-half-life", "7",
                   "--min-std", "0.05", "--data-dir", "mine")
    assert (given.epochs, given.lr_half_life, given.min_std, given.data_dir) == (3, 7, 0.05, "mine")
    # the script's own: the people's drives, at a quarter of a key's steering
    assert (train_ildist.KEYBOARD_MIN_STD, train_ildist.PEOPLE_DATA_DIR) == (0.12, "data/people")
    # The deterministic kinds have no floor to set.
    with pytest.raises(SystemExit):
        train_args.parse_args("IL", "x", epochs=1, lr=1e-3, lr_half_life=1,
                              argv=["--scenario", "intersection", "--goal", "left", "--min-std", "0.1"])
    with pytest.raises(SystemExit):
        parsed("--scenario", "intersection", "--goal", "left", "--epochs", "0")
