"""Intent inference: the posterior of utils.goal_posterior and intent_inference.py headless."""
import os
import re
import subprocess
import sys

import numpy as np
import pytest

import carlo
from carlo.experts import get_expert
from intent_inference import GoalBatchEnv
from utils import gaussian_log_density, goal_posterior, goals, obs_sizes

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHIPPED_POLICIES = os.path.join(ROOT, "policies")


# ---- the posterior -----------------------------------------------------------------------
def reference_log_density(action, mean, covariance):
    """The k-dimensional Gaussian log-density from its textbook form (slogdet, solve)."""
    d = np.asarray(action, float) - np.asarray(mean, float)
    sign, log_det = np.linalg.slogdet(covariance)
    assert sign > 0
    return -0.5 * (d @ np.linalg.solve(covariance, d) + log_det + len(d) * np.log(2 * np.pi))


def test_gaussian_log_density_matches_the_textbook_formula():
    rng = np.random.default_rng(1)
    factors = rng.normal(size=(20, 2, 2)) * 0.3
    covariances = factors @ np.swapaxes(factors, -1, -2) + 1e-3 * np.eye(2)
    means, actions = rng.normal(size=(20, 2)), rng.normal(size=(20, 2))
    expected = [reference_log_density(a, m, c) for a, m, c in zip(actions, means, covariances)]
    assert gaussian_log_density(actions, means, covariances) == pytest.approx(expected, rel=1e-10)
    # the networks' flattened row-major (N, 4) covariances give the same numbers
    flat = gaussian_log_density(actions, means, covariances.reshape(20, 4))
    assert flat == pytest.approx(expected, rel=1e-10)


def test_posterior_worked_by_hand():
    # Means +-0.1 in steering, variance 0.01 in both: at a = (0.1, 0) the log-likelihoods
    # differ by (0.2)^2 / (2 * 0.01) = 2, so P(goal 0) = 1 / (1 + e^-2).
    means = np.array([[0.1, 0.0], [-0.1, 0.0]])
    covariances = np.tile(np.eye(2) * 0.01, (2, 1, 1))
    posterior = goal_posterior(np.array([0.1, 0.0]), means, covariances)
    assert posterior == pytest.approx([1 / (1 + np.exp(-2)), np.exp(-2) / (1 + np.exp(-2))], abs=1e-12)


def test_posterior_matches_bayes_rule_with_correlated_covariances():
    rng = np.random.default_rng(0)
    n, g = 5, 3
    factors = rng.normal(size=(n, g, 2, 2)) * 0.2
    covariances = factors @ np.swapaxes(factors, -1, -2) + 0.01 * np.eye(2)
    means = rng.normal(size=(n, g, 2)) * 0.3
    actions = rng.normal(size=(n, 2)) * 0.3
    posterior = goal_posterior(actions, means, covariances)
    for i in range(n):
        likelihood = np.exp([reference_log_density(actions[i], means[i, k], covariances[i, k])
                             for k in range(g)])
        assert posterior[i] == pytest.approx(likelihood / likelihood.sum(), rel=1e-9)
    assert posterior.shape == (n, g)
    assert np.allclose(posterior.sum(axis=1), 1.0)


def test_posterior_survives_densities_that_underflow():
    # Standard deviation 0.005: the action 0.3 is 40 sigma from the mean 0.1 and 80 sigma
    # from -0.1. Both densities underflow to 0, so the naive ratio is 0/0 = NaN.
    sigma = 0.005
    means = np.array([[[0.1, 0.0], [-0.1, 0.0]]])
    covariances = np.tile(np.eye(2) * sigma ** 2, (1, 2, 1, 1))
    action = np.array([[0.3, 0.0]])
    densities = np.exp([reference_log_density(action[0], means[0, k], covariances[0, k]) for k in range(2)])
    assert np.all(densities == 0.0)
    with np.errstate(invalid="ignore"):
        assert np.isnan(densities / densities.sum()).all()
    posterior = goal_posterior(action, means, covariances)
    assert np.all(np.isfinite(posterior))
    assert posterior[0] == pytest.approx([1.0, 0.0])  # the nearer goal, by e^(3200 - 800)
    # Halfway between the two, 40 sigma from each: a fair coin, not NaN.
    posterior = goal_posterior(np.array([[0.0, 0.2]]), means, covariances)
    assert posterior[0] == pytest.approx([0.5, 0.5])


def test_posterior_rejects_a_covariance_that_is_not_positive_definite():
    means = np.zeros((1, 2, 2))
    covariances = np.array([[np.eye(2), [[1.0, 2.0], [2.0, 1.0]]]])  # determinant -3
    with pytest.raises(ValueError, match="not positive definite"):
        goal_posterior(np.zeros((1, 2)), means, covariances)
    with pytest.raises(ValueError, match="not finite"):
        goal_posterior(np.array([[np.nan, 0.0]]), means, np.tile(np.eye(2), (1, 2, 1, 1)))


# ---- episodes with goals of their own ----------------------------------------------------
def test_goal_batch_env_retraces_scalar_envs():
    """Episodes grouped by goal still run exactly the scalar env of their goal and seed."""
    episode_goals, seeds = np.array([2, 0, 1, 0]), np.array([5, 6, 7, 8])
    expert = get_expert("intersection")
    batch = GoalBatchEnv("intersection", episode_goals, seeds)
    obs = batch.reset()
    scalar = [carlo.IntersectionScenario(int(g)) for g in episode_goals]
    scalar_obs = np.array([env.reset(seed=int(s))[0] for env, s in zip(scalar, seeds)])
    for _ in range(60):
        np.testing.assert_allclose(obs, scalar_obs, atol=1e-9)
        actions = expert(obs, episode_goals, noise=False)
        obs, terminated, truncated, info = batch.step(actions)
        scalar_obs = np.array([env.step(a)[0] for env, a in zip(scalar, actions)])


# ---- the script, headless ----------------------------------------------------------------
def shipped(scenario: str, policy_dir: str = SHIPPED_POLICIES) -> bool:
    return all(os.path.exists(os.path.join(policy_dir, f"{scenario}_{g}_ILDIST.keras"))
               for g in goals[scenario])


def make_standin_policies(policy_dir: str, scenario: str, driver: str = "expert",
                          episodes: int = 30, epochs: int = 25):
    """Small ILDIST networks fitted briefly to a simulated driver's episodes, saved where
    training.policy_path puts them: for the tests, where no trained policies ship."""
    import keras
    from keras import ops

    import training
    from carlo.drivers import make_driver

    keras.utils.set_random_seed(0)
    for g, name in enumerate(goals[scenario]):
        env = carlo.CarloVectorEnv(scenario, num_envs=episodes, goal=g)
        obs, _ = env.reset(seed=500 + 100 * g)
        drive = make_driver(driver, scenario, np.full(episodes, g), np.random.default_rng(g))
        running, x, y = np.ones(episodes, dtype=bool), [], []
        while running.any():
            actions = drive.act(obs)
            x.append(obs[running]), y.append(actions[running])
            obs, _, terminated, truncated, _ = env.step(actions)
            running &= ~(terminated | truncated)
        x, y = np.concatenate(x).astype("float32"), np.concatenate(y).astype("float32")
        inputs = keras.Input((obs_sizes[scenario],))
        normalize = keras.layers.Normalization()
        normalize.adapt(x)
        hidden = keras.layers.Dense(32, activation="tanh")(normalize(inputs))
        mean = keras.layers.Dense(2)(hidden)
        raw = keras.layers.Dense(3)(hidden)
        l11, l21, l22 = ops.softplus(raw[:, :1]) + 1e-2, raw[:, 1:2], ops.softplus(raw[:, 2:]) + 1e-2
        s12 = l11 * l21
        model = keras.Model(inputs, ops.concatenate(
            [mean, l11 * l11, s12, s12, l21 * l21 + l22 * l22], axis=1))

        def nll(target, output):
            s11, s12, s22 = output[:, 2], output[:, 3], output[:, 5]
            det = s11 * s22 - s12 * s12
            d1, d2 = target[:, 0] - output[:, 0], target[:, 1] - output[:, 1]
            return ops.mean(0.5 * (s22 * d1 * d1 - 2 * s12 * d1 * d2 + s11 * d2 * d2) / det
                            + 0.5 * ops.log(det))

        model.compile(optimizer=keras.optimizers.Adam(3e-3), loss=nll)
        model.fit(x, y, batch_size=512, epochs=epochs, verbose=0, shuffle=False)
        os.makedirs(policy_dir, exist_ok=True)
        model.save(training.policy_path(policy_dir, scenario, name, "ILDIST"))


@pytest.fixture(scope="session")
def lanechange_policies(tmp_path_factory):
    """The shipped lanechange ILDIST policies, or stand-ins trained for the test."""
    if shipped("lanechange"):
        return SHIPPED_POLICIES, True
    policy_dir = str(tmp_path_factory.mktemp("policies"))
    make_standin_policies(policy_dir, "lanechange")
    return policy_dir, False


def run_script(*args, env=None, timeout=300):
    return subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, text=True,
                          env=env, timeout=timeout)


def test_headless_intent_inference_prints_a_confusion_table_and_repeats(lanechange_policies, tmp_path):
    policy_dir, real = lanechange_policies
    headless = {**os.environ, "DISPLAY": "", "WAYLAND_DISPLAY": ""}

    def run(out_dir, episodes="6", *pictures):
        return run_script("intent_inference.py", "--scenario", "lanechange", "--driver", "expert",
                          "--episodes", episodes, "--seed", "3", "--policy-dir", policy_dir,
                          "--out-dir", str(out_dir), *pictures, env=headless)

    first = run(tmp_path, "6", "--plot")
    assert first.returncode == 0, first.stderr
    lines = first.stdout.splitlines()
    accuracy = float(re.search(r"^Accuracy = ([0-9.]+)$", first.stdout, re.M).group(1))
    header = next(i for i, line in enumerate(lines) if line.split()[:3] == ["goal", "left", "right"])
    table = np.array([[int(v) for v in lines[header + k].split()[1:]] for k in (1, 2)])
    assert table.sum() == 6
    assert accuracy == pytest.approx(np.trace(table) / 6, abs=1e-4)
    if real:  # the shipped networks tell the expert's lane (1.0 over hundreds of episodes)
        assert accuracy >= 0.8
    png = tmp_path / "intent_inference_lanechange.png"
    assert f"Goal probabilities plotted to {png}" in first.stdout
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    again = run(tmp_path / "again", "6", "--plot")  # the same seed: the same episodes and table
    assert again.returncode == 0, again.stderr
    assert again.stdout.replace(str(tmp_path / "again"), str(tmp_path)) == first.stdout

    shown = run(tmp_path, "1", "--visualize")  # no display: a GIF
    assert shown.returncode == 0, shown.stderr
    gif = tmp_path / "intent_inference_lanechange.gif"
    assert f"Animation written to {gif}" in shown.stdout
    assert gif.read_bytes()[:6] == b"GIF89a"


def test_keyboard_mode_without_a_display_says_so_and_exits_2():
    env = {**os.environ, "DISPLAY": "", "WAYLAND_DISPLAY": "", "MPLBACKEND": "Agg"}
    result = run_script("intent_inference.py", "--scenario", "intersection", env=env, timeout=60)
    assert result.returncode == 2
    message = result.stderr.strip().splitlines()
    assert len(message) == 1 and "display" in message[0] and "--driver expert" in message[0]


@pytest.mark.parametrize("args, expected", [
    (["--scenario", "intersection", "--driver", "expert", "--goal", "up"], "choose from left, straight, right"),
    (["--scenario", "intersection", "--driver", "noisy"], "lanechange and circularroad"),
    (["--scenario", "highway", "--driver", "expert"], "invalid choice: 'highway'"),
    (["--scenario", "lanechange", "--goal", "left"], "use it with --driver"),
    (["--scenario", "lanechange", "--driver", "expert", "--episodes", "0"], "at least 1"),
])
def test_bad_arguments_are_clear_errors(args, expected):
    result = run_script("intent_inference.py", *args, timeout=60)
    assert result.returncode == 2
    assert expected in result.stderr and "Traceback" not in result.stderr


def test_a_missing_policy_names_the_command_that_trains_it(tmp_path):
    result = run_script("intent_inference.py", "--scenario", "lanechange", "--driver", "expert",
                        "--policy-dir", str(tmp_path), timeout=120)
    assert result.returncode == 2
    assert "train_ildist.py --scenario lanechange --goal left" in result.stderr
    assert "Traceback" not in result.stderr
