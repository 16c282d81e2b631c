"""evaluation.py and the three test scripts: the batched rollout against scalar envs, the
Wilson interval against hand-computed values, and each script end to end on tiny Keras
policies whose weights are set by hand to a known controller."""
import os
import subprocess
import sys

import numpy as np
import pytest

import carlo
from conftest import run_main
from hri import evaluation
from hri.errors import UserError, exit_on
from hri.evaluation import gaussian_actions, rollout, summary_lines, wilson_interval

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LANE_X = 42.45  # the intersection's right-hand lane (RIGHT_LANE_X)
CRUISE_THROTTLE, SPEED_GAIN = 1.5, 1 / 8  # throttle 1.5 - speed/8 settles near 11 m/s


def straight_driver(obs):
    """Intersection, goal straight: hold heading north and the lane centre. Linear in the
    observation [x, y, speed, heading, iy], so a Dense layer can be this driver exactly."""
    x, speed, heading = obs[:, 0], obs[:, 2], obs[:, 3]
    steering = 2.0 * (np.pi / 2 - heading) + 0.3 * (x - LANE_X)
    return np.stack([steering, CRUISE_THROTTLE - SPEED_GAIN * speed], axis=1)


def straight_driver_weights():
    """(W, b) with obs @ W + b == straight_driver(obs)."""
    weights = np.zeros((5, 2), np.float32)
    weights[3, 0], weights[0, 0] = -2.0, 0.3
    weights[2, 1] = -SPEED_GAIN
    bias = np.array([np.pi - 0.3 * LANE_X, CRUISE_THROTTLE], np.float32)
    return weights, bias


def scalar_episode(scenario, goal, act, seed):
    env = carlo.SCENARIOS[scenario](goal=goal)
    obs, _ = env.reset(seed=seed)
    poses = [(env.ego.center.x, env.ego.center.y, env.ego.heading)]
    steps = 0
    while True:
        obs, _, terminated, truncated, info = env.step(act(obs[None])[0])
        steps += 1
        poses.append((env.ego.center.x, env.ego.center.y, env.ego.heading))
        if terminated or truncated:
            return info, steps, np.array(poses)


# ---- the batched rollout ------------------------------------------------------------------
def test_rollout_same_seed_same_result():
    first = rollout("intersection", "straight", straight_driver, 30, seed=5, record=True)
    second = rollout("intersection", "straight", straight_driver, 30, seed=5, record=True)
    for name in ("success", "reached_goal", "collision", "steps", "seeds"):
        np.testing.assert_array_equal(getattr(first, name), getattr(second, name))
    for a, b in zip(first.trajectories, second.trajectories):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(first.seeds, np.arange(5, 35))


def test_rollout_matches_scalar_envs_one_by_one():
    # A driver that fails some episodes too (slow: some time out), so both outcomes count.
    def slow_driver(obs):
        actions = straight_driver(obs)
        actions[:, 1] = 0.4 - 0.125 * obs[:, 2]
        return actions

    for act in (straight_driver, slow_driver):
        batch = rollout("intersection", "straight", act, 6, seed=11, record=True)
        for i, seed in enumerate(range(11, 17)):
            info, steps, poses = scalar_episode("intersection", "straight", act, seed)
            assert batch.steps[i] == steps
            assert batch.success[i] == info["is_success"]
            assert batch.collision[i] == info["collision"]
            assert batch.reached_goal[i] == info["reached_goal"]
            np.testing.assert_allclose(batch.trajectories[i], poses, rtol=0, atol=1e-9)
    assert not rollout("intersection", "straight", slow_driver, 20, seed=0).success.all()


@pytest.mark.parametrize("scenario", ["lanechange", "circularroad"])
def test_rollout_matches_scalar_envs_with_the_experts(scenario):
    experts = pytest.importorskip("carlo.experts")
    expert = experts.get_expert(scenario)
    for goal_index, goal in enumerate(carlo.SCENARIOS[scenario].goals):
        act = lambda obs: expert(obs, goal_index, noise=False)
        batch = rollout(scenario, goal, act, 3, seed=40)
        for i in range(3):
            info, steps, _ = scalar_episode(scenario, goal, act, 40 + i)
            assert (batch.steps[i], batch.success[i], batch.collision[i]) == \
                (steps, info["is_success"], info["collision"])


def test_rollout_calls_the_policy_once_per_step_for_the_batch():
    calls = []

    def act(obs):
        calls.append(obs.shape)
        return straight_driver(obs)

    result = rollout("intersection", "straight", act, 25, seed=0)
    assert len(calls) == result.steps.max()  # stops when the last episode ends
    assert set(calls) == {(25, 5)}


def test_rollout_goal_all_reports_the_targets_reached():
    result = rollout("intersection", "all", straight_driver, 20, seed=0)
    assert result.goal == "all"
    assert set(result.reached_goal.tolist()) == {1}  # straight, the only target it drives to
    lines = summary_lines(result)
    assert lines[-1] == "Targets reached: left 0, straight 20, right 0, none 0"


def test_rollout_ignores_the_rows_of_ended_episodes():
    steps = rollout("intersection", "straight", straight_driver, 8, seed=0).steps
    assert len(set(steps.tolist())) > 1  # the episodes end at different steps
    calls = iter(range(10_000))

    def nan_once_ended(obs):
        actions = straight_driver(obs)
        actions[steps <= next(calls)] = np.nan  # rows whose episode has ended
        return actions

    result = rollout("intersection", "straight", nan_once_ended, 8, seed=0)
    np.testing.assert_array_equal(result.steps, steps)
    assert result.success.all()


def test_rollout_rejects_bad_actions_clearly():
    def nan_from_step_one(obs):
        actions = straight_driver(obs)
        if nan_from_step_one.called:
            actions[1] = np.nan
        nan_from_step_one.called = True
        return actions
    nan_from_step_one.called = False
    with pytest.raises(ValueError, match="non-finite action .* seeded 1 at step 1"):
        rollout("intersection", "straight", nan_from_step_one, 3, seed=0)
    with pytest.raises(ValueError, match=r"shape \(3,\), expected \(4, 2\)"):
        rollout("intersection", "straight", lambda obs: np.zeros(3), 4, seed=0)
    with pytest.raises(ValueError, match="got 2 seeds for 3 episodes"):
        rollout("intersection", "straight", straight_driver, 3, seed=[1, 2])
    with pytest.raises(ValueError, match="unknown goal 'up'"):
        rollout("intersection", "up", straight_driver, 3, seed=0)
    with pytest.raises(ValueError, match="episodes must be at least 1"):
        rollout("intersection", "straight", straight_driver, 0, seed=0)


def test_rollout_with_a_list_of_seeds_runs_those_episodes():
    listed = rollout("intersection", "straight", straight_driver, 3, seed=[7, 3, 9])
    for i, seed in enumerate([7, 3, 9]):
        single = rollout("intersection", "straight", straight_driver, 1, seed=seed)
        assert listed.steps[i] == single.steps[0]


# ---- statistics and printing --------------------------------------------------------------
@pytest.mark.parametrize("successes, n, expected", [
    # Textbook values (e.g. Newcombe 1998, Table I) and by hand from
    # (p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n), z = 1.96.
    (0, 10, (0.0, 0.2775)),
    (10, 10, (0.7225, 1.0)),
    (5, 10, (0.2366, 0.7634)),
    (97, 100, (0.9155, 0.9897)),
    (1, 29, (0.0061, 0.1718)),
])
def test_wilson_interval_hand_computed(successes, n, expected):
    low, high = wilson_interval(successes, n)
    assert low == pytest.approx(expected[0], abs=1e-4)
    assert high == pytest.approx(expected[1], abs=1e-4)


def test_wilson_interval_rejects_impossible_counts():
    for successes, n in ((1, 0), (-1, 5), (6, 5)):
        with pytest.raises(ValueError):
            wilson_interval(successes, n)


def test_summary_prints_the_course_line_first():
    result = evaluation.RolloutResult(
        "intersection", "left", np.arange(100), np.arange(100) < 97, np.zeros(100, int),
        np.zeros(100, bool), np.ones(100, int))
    lines = summary_lines(result)
    assert lines[0] == "Success Rate = 0.97"
    assert lines[1].startswith("95% Wilson interval [0.915, 0.990] over 100 episodes")


def test_gaussian_actions_mean_and_seeded_samples():
    mean = np.array([0.1, -0.4])
    covariance = np.array([[0.04, 0.012], [0.012, 0.09]])
    outputs = np.tile(np.concatenate([mean, covariance.ravel()]), (200_000, 1))
    np.testing.assert_array_equal(gaussian_actions(outputs[:5]), np.tile(mean, (5, 1)))
    samples = gaussian_actions(outputs, np.random.default_rng(3))
    np.testing.assert_array_equal(samples, gaussian_actions(outputs, np.random.default_rng(3)))
    np.testing.assert_allclose(samples.mean(axis=0), mean, atol=3e-3)
    np.testing.assert_allclose(np.cov(samples.T), covariance, atol=2e-3)


# ---- the scripts end to end ---------------------------------------------------------------
@pytest.fixture(scope="module")
def policy_dir(tmp_path_factory):
    """Tiny Keras policies whose weights make them the straight driver: IL (straight and
    all), ILDIST (straight, small fixed covariance) and CoIL (only the straight head
    drives; left and right steer hard into a building), plus an IL net under an ILDIST name."""
    keras = pytest.importorskip("keras")
    folder = tmp_path_factory.mktemp("policies")
    weights, bias = straight_driver_weights()

    def dense_policy(outputs, kernel, offset):
        obs = keras.Input((5,))
        layer = keras.layers.Dense(outputs)
        model = keras.Model(obs, layer(obs))
        layer.set_weights([kernel, offset])
        return model

    il = dense_policy(2, weights, bias)
    il.save(folder / "intersection_straight_IL.keras")
    il.save(folder / "intersection_all_IL.keras")
    il.save(folder / "intersection_left_ILDIST.keras")  # the wrong kind for that name
    kernel = np.zeros((5, 6), np.float32)
    kernel[:, :2] = weights
    covariance = np.array([0.01, 0.002, 0.002, 0.02], np.float32)
    dense_policy(6, kernel, np.concatenate([bias, covariance])).save(
        folder / "intersection_straight_ILDIST.keras")

    obs, command = keras.Input((5,)), keras.Input((), dtype="int32")
    heads = keras.layers.Dense(6)  # three heads of [steering, throttle]
    per_head = keras.layers.Reshape((3, 2))(heads(obs))
    one_hot = keras.layers.CategoryEncoding(num_tokens=3, output_mode="one_hot")(command)
    coil = keras.Model([obs, command], keras.layers.Dot(axes=1)([one_hot, per_head]))
    kernel, offset = np.zeros((5, 6), np.float32), np.zeros(6, np.float32)
    kernel[:, 2:4], offset[2:4] = weights, bias
    offset[[0, 1, 4, 5]] = [0.5, 1.0, -0.5, 1.0]
    heads.set_weights([kernel, offset])
    coil.save(folder / "intersection_all_CoIL.keras")
    return folder


def run_script(script, *args, cwd):
    """The script in this process, headless, from the folder `cwd`."""
    return run_main(script, *args, cwd=cwd)


def run_process(script, *args, cwd):
    """The script in a process of its own, headless."""
    env = dict(os.environ, PYTHONPATH=REPO, MPLBACKEND="Agg", TF_CPP_MIN_LOG_LEVEL="3")
    env.pop("DISPLAY", None)
    env.pop("WAYLAND_DISPLAY", None)
    return subprocess.run([sys.executable, os.path.join(REPO, script), *args], cwd=cwd,
                          env=env, capture_output=True, text=True, timeout=300)


def success_line(stdout):
    return [line for line in stdout.splitlines() if line.startswith("Success Rate = ")]


def test_test_il_end_to_end(policy_dir, tmp_path):
    done = run_script("test_il.py", "--scenario", "intersection", "--goal", "straight",
                      "--episodes", "20", "--policy-dir", str(policy_dir), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert success_line(done.stdout) == ["Success Rate = 1.0"]
    assert "95% Wilson interval [0.839, 1.000] over 20 episodes (seeds 0..19)" in done.stdout


def test_test_il_goal_all_counts_targets(policy_dir, tmp_path):
    done = run_script("test_il.py", "--scenario", "intersection", "--goal", "all",
                      "--episodes", "12", "--seed", "3", "--policy-dir", str(policy_dir),
                      cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert success_line(done.stdout) == ["Success Rate = 1.0"]
    assert "Targets reached: left 0, straight 12, right 0, none 0" in done.stdout


@pytest.mark.parametrize("extra", [[], ["--sample"]])
def test_test_ildist_end_to_end(policy_dir, tmp_path, extra):
    done = run_script("test_ildist.py", "--scenario", "intersection", "--goal", "straight",
                      "--episodes", "15", "--policy-dir", str(policy_dir), *extra, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    [line] = success_line(done.stdout)
    assert float(line.split("= ")[1]) >= 0.8  # sampling adds noise of 0.1 std to steering


def test_test_coil_routes_the_command(policy_dir, tmp_path):
    done = run_script("test_coil.py", "--scenario", "intersection", "--goal", "straight",
                      "--episodes", "10", "--policy-dir", str(policy_dir), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert success_line(done.stdout) == ["Success Rate = 1.0"]
    done = run_script("test_coil.py", "--scenario", "intersection", "--episodes", "10",
                      "--policy-dir", str(policy_dir), cwd=tmp_path)  # --goal all: each goal
    assert done.returncode == 0, done.stderr
    assert "Goal left: Success Rate = 0.0" in done.stdout
    assert "Goal straight: Success Rate = 1.0" in done.stdout
    assert "Goal right: Success Rate = 0.0" in done.stdout
    assert success_line(done.stdout) == ["Success Rate = 0.3333"]


@pytest.mark.parametrize("script, goal, kind_command", [
    ("test_il.py", "left", "python train_il.py --scenario intersection --goal left"),
    ("test_ildist.py", "right", "python train_ildist.py --scenario intersection --goal right"),
    ("test_coil.py", "left", "python train_coil.py --scenario intersection"),
])
def test_missing_policy_names_the_train_command(script, goal, kind_command, tmp_path):
    """A process of its own per script: the error comes before TensorFlow loads."""
    done = run_process(script, "--scenario", "intersection", "--goal", goal, cwd=tmp_path)
    assert done.returncode == 2
    assert kind_command in done.stderr
    assert "Traceback" not in done.stderr
    assert done.stdout == ""


def test_policy_of_the_wrong_kind_is_a_clear_error(policy_dir, capsys):
    import argparse

    args = argparse.Namespace(scenario="intersection", goal="left", policy_dir=str(policy_dir))
    with pytest.raises(UserError) as error:  # an IL net saved under an ILDIST name
        evaluation.load_checked_policy(args, "ILDIST")
    assert error.value.code == 2
    with pytest.raises(SystemExit) as exit_info:  # what the script makes of it
        exit_on(error.value)
    assert exit_info.value.code == 2
    message = capsys.readouterr().err
    assert message.count("\n") == 1 and ": error: " in message
    assert "intersection_left_ILDIST.keras takes inputs [(None, 5)] and gives (None, 2)" in message
    assert "ILDIST policy for intersection" in message and "gives 6 outputs" in message


@pytest.mark.parametrize("args, listed", [
    (["--scenario", "intersection", "--goal", "up"], "left, straight, right, all"),
    (["--scenario", "lanechange", "--goal", "straight"], "left, right, all"),
    (["--scenario", "roundabout", "--goal", "left"], "'intersection', 'lanechange', 'circularroad'"),
])
def test_unknown_scenario_or_goal_is_an_argparse_error(args, listed, tmp_path):
    for script in ("test_il.py", "test_ildist.py", "test_coil.py"):
        done = run_script(script, *args, cwd=tmp_path)
        assert done.returncode == 2
        assert "invalid choice" in done.stderr and listed in done.stderr
        assert "Traceback" not in done.stderr


def gif_frames(path):
    from PIL import Image

    with Image.open(path) as image:
        assert image.format == "GIF"
        return image.n_frames


def test_visualize_headless_writes_a_gif(policy_dir, tmp_path):
    done = run_script("test_il.py", "--scenario", "intersection", "--goal", "straight",
                      "--visualize", "--episodes", "1", "--policy-dir", str(policy_dir),
                      cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    gif = os.path.join("out", "test_il_intersection_straight.gif")
    assert f"Animation written to {gif}" in done.stdout
    assert success_line(done.stdout) == ["Success Rate = 1.0"]
    steps = rollout("intersection", "straight", straight_driver, 1, seed=0).steps[0]
    # The start, then every second step and the last one.
    assert gif_frames(tmp_path / gif) == 1 + (steps + 1) // 2


def written_texts(monkeypatch) -> list:
    """The texts the scenarios write into their pictures from now on, in order."""
    from carlo.scenarios.base import CarloScenario

    texts, write = [], CarloScenario.write

    def noted(env, text):
        texts.append(text)
        return write(env, text)

    monkeypatch.setattr(CarloScenario, "write", noted)
    return texts


def test_show_episodes_writes_the_caption_of_every_step(tmp_path, monkeypatch):
    """A caption read at every step (test_coil.py's command, changed by a key mid-episode)
    is what the picture says, not the episode's goal."""
    texts, steps = written_texts(monkeypatch), []

    def act(obs):
        steps.append(1)
        return np.zeros((len(obs), 2))

    evaluation.show_episodes("intersection", "all", act, 1, 0, str(tmp_path / "a.gif"),
                             headless=True, caption=lambda: f"command {min(len(steps) // 5, 2)}")
    assert texts[0] == "Episode 1/1 (seed 0), goal all"
    assert {"Episode 1/1 (seed 0), command 0", "Episode 1/1 (seed 0), command 1",
            "Episode 1/1 (seed 0), command 2"} <= set(texts[1:])
    assert texts[-1] == "Episode 1/1 (seed 0), command 2"


def test_coil_visualize_headless_cycles_the_goals(policy_dir, tmp_path, monkeypatch):
    texts = written_texts(monkeypatch)
    done = run_script("test_coil.py", "--scenario", "intersection", "--visualize",
                      "--episodes", "2", "--policy-dir", str(policy_dir), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    # each picture says the command the policy follows
    assert {text.split(", ", 1)[1] for text in texts if "command" in text} == {
        "command u = 0 (left)", "command u = 1 (straight)"}
    gif = os.path.join("out", "test_coil_intersection_all.gif")
    assert f"Animation written to {gif}" in done.stdout
    assert gif_frames(tmp_path / gif) > 2
    # Episode 0 commands left (the head that crashes), episode 1 straight.
    assert success_line(done.stdout) == ["Success Rate = 0.5"]


@pytest.mark.slow  # a live window, TensorFlow in a process of its own
def test_coil_visualize_in_a_window_takes_the_branch_from_the_arrow_keys(tmp_path, xvfb_display):
    """A CoIL net whose left head brakes to a standstill (the episode times out) and whose
    straight head drives: started with --goal left, the episode succeeds only if the Up
    key, pressed in the window, switches the command to straight."""
    keras = pytest.importorskip("keras")
    weights, bias = straight_driver_weights()
    obs, command = keras.Input((5,)), keras.Input((), dtype="int32")
    heads = keras.layers.Dense(6)
    per_head = keras.layers.Reshape((3, 2))(heads(obs))
    one_hot = keras.layers.CategoryEncoding(num_tokens=3, output_mode="one_hot")(command)
    coil = keras.Model([obs, command], keras.layers.Dot(axes=1)([one_hot, per_head]))
    kernel, offset = np.zeros((5, 6), np.float32), np.zeros(6, np.float32)
    kernel[:, 2:4], offset[2:4] = weights, bias
    offset[[0, 1, 4, 5]] = [0.0, -2.0, 0.0, -2.0]  # left and right: full brake
    heads.set_weights([kernel, offset])
    (tmp_path / "policies").mkdir()
    coil.save(tmp_path / "policies" / "intersection_all_CoIL.keras")

    env = dict(os.environ, PYTHONPATH=REPO, TF_CPP_MIN_LOG_LEVEL="3", DISPLAY=xvfb_display,
               MPLBACKEND="TkAgg")
    env.pop("WAYLAND_DISPLAY", None)
    script = subprocess.Popen(
        [sys.executable, os.path.join(REPO, "test_coil.py"), "--scenario", "intersection",
         "--goal", "left", "--visualize", "--episodes", "1", "--seed", "4"],
        cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        def xdotool(*args):
            return subprocess.run(["xdotool", *args], env=env, capture_output=True, text=True,
                                  timeout=120, check=True).stdout

        window = xdotool("search", "--sync", "--name", "CARLO").split()[0]
        xdotool("windowfocus", "--sync", window)
        # GoalController: up = 1, straight. Pressed a few times, in case the first press
        # comes before the controller listens; the episode has time to spare.
        xdotool("key", "--repeat", "4", "--delay", "300", "Up")
        stdout, stderr = script.communicate(timeout=120)
    finally:
        if script.poll() is None:
            script.kill()
            script.wait()
    assert script.returncode == 0, stderr
    assert "Traceback" not in stderr
    assert success_line(stdout) == ["Success Rate = 1.0"]
    assert "Targets reached: left 0, straight 1, right 0, none 0" in stdout
    assert "Animation" not in stdout and not (tmp_path / "out").exists()
