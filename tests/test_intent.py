"""Intent inference: the goal posterior of intent_inference.py (and its copy in
shared_autonomy.py), the rules of hri/intent.py, and intent_inference.py headless."""
import os
import re

import numpy as np
import pytest

import intent_inference
import shared_autonomy
from conftest import ROOT, SHIPPED_POLICIES, make_standin_policies, run_main, run_script, shipped
from hri import intent
from intent_inference import goal_posterior
from utils import goals, split_drives

SHIPPED_DATA = os.path.join(ROOT, "data")
# The handout asks for the posterior in both Problem 4 files; each has its own.
POSTERIORS = pytest.mark.parametrize("goal_posterior", [
    intent_inference.goal_posterior, shared_autonomy.goal_posterior],
    ids=["intent_inference", "shared_autonomy"])


# ---- the posterior -----------------------------------------------------------------------
def reference_log_density(action, mean, covariance):
    """The k-dimensional Gaussian log-density from its textbook form (slogdet, solve)."""
    d = np.asarray(action, float) - np.asarray(mean, float)
    sign, log_det = np.linalg.slogdet(covariance)
    assert sign > 0
    return -0.5 * (d @ np.linalg.solve(covariance, d) + log_det + len(d) * np.log(2 * np.pi))


def reference_nll(y, mean, cov):
    """-log N(y_n | mean_n, cov_n) per row (N,), the tests' own copy on purpose (slogdet,
    solve; not the solution's closed form): what the tests hand hri.intent where the script
    hands train_ildist.gaussian_nll, without TensorFlow."""
    d = np.asarray(y, float) - np.asarray(mean, float)
    sign, log_det = np.linalg.slogdet(cov)
    assert np.all(sign > 0)
    quadratic = np.einsum("ni,ni->n", d, np.linalg.solve(cov, d[..., None])[..., 0])
    return 0.5 * (quadratic + log_det) + np.log(2 * np.pi)


def reference_log_likelihoods(actions, means, covariances):
    """(N, G) log N(a_n | mu_ng, S_ng) by reference_log_density, one pair at a time."""
    return np.array([[reference_log_density(a, m, c) for m, c in zip(row_means, row_covariances)]
                     for a, row_means, row_covariances in zip(actions, means, covariances)])


def test_the_tests_reference_densities_agree():
    rng = np.random.default_rng(1)
    factors = rng.normal(size=(20, 2, 2)) * 0.3
    covariances = factors @ np.swapaxes(factors, -1, -2) + 1e-3 * np.eye(2)
    means, actions = rng.normal(size=(20, 2)), rng.normal(size=(20, 2))
    expected = [reference_log_density(a, m, c) for a, m, c in zip(actions, means, covariances)]
    assert -reference_nll(actions, means, covariances) == pytest.approx(expected, rel=1e-10)
    # the standard normal at its mean: -log(2 pi)
    assert reference_log_density([0.0, 0.0], [0.0, 0.0], np.eye(2)) == pytest.approx(-np.log(2 * np.pi))


@POSTERIORS
def test_posterior_worked_by_hand(goal_posterior):
    # Means +-0.1 in steering, variance 0.01 in both: at a = (0.1, 0) the log-likelihoods
    # differ by (0.2)^2 / (2 * 0.01) = 2, so P(goal 0) = 1 / (1 + e^-2).
    means = np.array([[0.1, 0.0], [-0.1, 0.0]])
    covariances = np.tile(np.eye(2) * 0.01, (2, 1, 1))
    posterior = goal_posterior(np.array([0.1, 0.0]), means, covariances)
    assert posterior == pytest.approx([1 / (1 + np.exp(-2)), np.exp(-2) / (1 + np.exp(-2))], abs=1e-12)


@POSTERIORS
def test_posterior_matches_bayes_rule_with_correlated_covariances(goal_posterior):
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


@POSTERIORS
def test_posterior_survives_densities_that_underflow(goal_posterior):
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


@POSTERIORS
def test_posterior_rejects_a_covariance_that_is_not_positive_definite(goal_posterior):
    means = np.zeros((1, 2, 2))
    covariances = np.array([[np.eye(2), [[1.0, 2.0], [2.0, 1.0]]]])  # determinant -3
    with pytest.raises(ValueError, match="not positive definite"):
        goal_posterior(np.zeros((1, 2)), means, covariances)
    with pytest.raises(ValueError, match="not finite"):
        goal_posterior(np.array([[np.nan, 0.0]]), means, np.tile(np.eye(2), (1, 2, 1, 1)))


# ---- the script, headless ----------------------------------------------------------------
@pytest.fixture(scope="session")
def lanechange_policies(tmp_path_factory):
    """The shipped lanechange ILDIST policies, or stand-ins trained for the test."""
    if shipped("lanechange"):
        return SHIPPED_POLICIES, True
    policy_dir = str(tmp_path_factory.mktemp("policies"))
    make_standin_policies(policy_dir, "lanechange")
    return policy_dir, False


def test_headless_intent_inference_prints_a_confusion_table_and_repeats(lanechange_policies, tmp_path):
    policy_dir, real = lanechange_policies

    def run(out_dir, episodes="6", *pictures):
        return run_main("intent_inference.py", "--scenario", "lanechange", "--driver", "expert",
                        "--episodes", episodes, "--seed", "3", "--policy-dir", policy_dir,
                        "--out-dir", str(out_dir), *pictures)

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
    """A process of its own: the message comes before TensorFlow loads."""
    env = {**os.environ, "DISPLAY": "", "WAYLAND_DISPLAY": "", "MPLBACKEND": "Agg"}
    result = run_script("intent_inference.py", "--scenario", "intersection", env=env, timeout=60)
    assert result.returncode == 2
    message = result.stderr.strip().splitlines()
    assert len(message) == 1 and "display" in message[0] and "--driver expert" in message[0]


@pytest.mark.parametrize("args, expected", [
    (["--scenario", "intersection", "--driver", "expert", "--goal", "up"], "choose from left, straight, right"),
    (["--scenario", "intersection", "--demonstrations", "data", "--driver", "expert"], "not allowed with"),
    (["--scenario", "intersection", "--demonstrations", "data", "--episodes", "5"], "not with --demonstrations"),
    (["--scenario", "intersection", "--driver", "expert", "--rule", "vote"], "invalid choice: 'vote'"),
    (["--scenario", "highway", "--driver", "expert"], "invalid choice: 'highway'"),
    (["--scenario", "lanechange", "--goal", "left"], "use it with --driver"),
    (["--scenario", "lanechange", "--driver", "expert", "--episodes", "0"], "at least 1"),
])
def test_bad_arguments_are_clear_errors(args, expected):
    result = run_main("intent_inference.py", *args)
    assert result.returncode == 2
    assert expected in result.stderr and "Traceback" not in result.stderr


def test_a_missing_policy_names_the_command_that_trains_it(tmp_path):
    result = run_main("intent_inference.py", "--scenario", "lanechange", "--driver", "expert",
                      "--policy-dir", str(tmp_path))
    assert result.returncode == 2
    assert "train_ildist.py --scenario lanechange --goal left" in result.stderr
    assert "Traceback" not in result.stderr


@pytest.mark.parametrize("scenario", ["intersection", "lanechange", "circularroad"])
@pytest.mark.parametrize("driver", ["human"])
def test_the_simulated_human_is_accepted_in_every_scenario(scenario, driver):
    args = intent_inference.parse_args(["--scenario", scenario, "--driver", driver])
    assert args.driver == driver and args.rule == "posterior"
    assert args.episodes == intent_inference.HEADLESS_EPISODES


# ---- the rules (hri/intent.py) -----------------------------------------------------------
def reference_steps(log_likelihood, rule):
    """What a step adds under `rule`, from its log-likelihoods: for 'posterior' Bayes' rule
    with a uniform prior, P(g | o, a) = P(a | o, g) / sum_g' P(a | o, g')."""
    log_likelihood = np.asarray(log_likelihood, dtype=np.float64)
    if rule == "loglik":
        return log_likelihood
    likelihood = np.exp(log_likelihood - log_likelihood.max(axis=1, keepdims=True))
    return likelihood / likelihood.sum(axis=1, keepdims=True)


def test_the_vote_and_the_log_likelihood_sum_disagree_on_a_telling_step():
    # One step is all but certain for goal 0 (10 nats); three mildly favour goal 1 (1 nat).
    # Vote: goal 0 gets 1 + 3 sigmoid(-1) = 1.81, goal 1 gets 3 sigmoid(1) = 2.19: goal 1.
    # Log-likelihood sum: goal 0 -3, goal 1 -10: goal 0 (posterior e^7 : 1).
    log_likelihood = np.array([[0.0, -10.0], [-1.0, 0.0], [-1.0, 0.0], [-1.0, 0.0]])
    drive = np.zeros(4, dtype=int)
    sigmoid = lambda z: 1 / (1 + np.exp(-z))  # noqa: E731
    scores, predictions = intent.drive_scores(reference_steps(log_likelihood, "posterior"), drive)
    assert scores[0] == pytest.approx([sigmoid(10) + 3 * sigmoid(-1), sigmoid(-10) + 3 * sigmoid(1)])
    assert predictions.tolist() == [1]
    scores, predictions = intent.drive_scores(reference_steps(log_likelihood, "loglik"), drive)
    assert scores[0] == pytest.approx([-3.0, -10.0])
    assert predictions.tolist() == [0]


def test_step_scores_are_the_posterior_handed_in_or_the_log_likelihoods():
    means = np.array([[[0.1, 0.0], [-0.1, 0.0]]] * 4)
    covariances = np.tile(np.eye(2) * 0.01, (4, 2, 1, 1))
    actions = np.random.default_rng(0).normal(size=(4, 2)) * 0.1
    # 'posterior': the script's goal_posterior, exactly
    np.testing.assert_array_equal(
        intent.step_scores(actions, means, covariances, "posterior", goal_posterior),
        goal_posterior(actions, means, covariances))
    # 'loglik': log P(a | o, g) = -gaussian_nll handed in, whose normalized exponentials are
    # that posterior
    loglik = intent.step_scores(actions, means, covariances, "loglik", gaussian_nll=reference_nll)
    assert loglik == pytest.approx(reference_log_likelihoods(actions, means, covariances), rel=1e-12)
    assert reference_steps(loglik, "posterior") == pytest.approx(goal_posterior(actions, means, covariances),
                                                                  rel=1e-12)
    with pytest.raises(ValueError, match="goal_posterior"):  # the library has none of its own
        intent.step_scores(actions, means, covariances, "posterior")
    with pytest.raises(ValueError, match="gaussian_nll"):  # ... nor a density
        intent.step_scores(actions, means, covariances, "loglik", goal_posterior)
    with pytest.raises(ValueError, match="not finite"):  # a covariance that is not positive definite
        intent.step_scores(actions, means, -covariances, "loglik",
                           gaussian_nll=lambda y, mean, cov: np.full(len(y), np.nan))
    with pytest.raises(ValueError, match="rule"):
        intent.step_scores(actions, means, covariances, "vote", goal_posterior)


def test_drive_scores_count_only_the_counted_steps_of_each_drive():
    rng = np.random.default_rng(2)
    log_likelihood = rng.normal(size=(12, 3)) * 3
    drive = np.array([0, 1, 0, 1, 0, 1, 2, 2, 0, 1, 0, 1])  # interleaved, drive 3 has no rows
    counted = np.array([1, 1, 0, 1, 1, 1, 0, 0, 1, 0, 1, 1], dtype=bool)  # drive 2: none counted
    for rule in intent.RULES:
        steps = reference_steps(log_likelihood, rule)
        scores, predictions = intent.drive_scores(steps, drive, counted, 4)
        for d in range(4):
            rows = (drive == d) & counted
            assert scores[d] == pytest.approx(steps[rows].sum(axis=0))
        assert predictions[2] == predictions[3] == -1
        assert predictions[:2].tolist() == np.argmax(scores[:2], axis=1).tolist()
        rows, running = intent.running_predictions(steps, drive, counted, 4)
        last = [running[np.flatnonzero(drive[rows] == d)[-1]] for d in (0, 1)]
        assert last == predictions[:2].tolist()
    with pytest.raises(ValueError, match="not finite"):
        intent.drive_scores(np.where(counted[:, None], np.nan, steps), drive, counted, 4)


def test_where_each_drive_comes_to_know_its_goal():
    # Drive 0 (true goal 0), by the log-likelihood sum, with its counted steps at
    # y - iy = -10, -8, -6, -4, -2: running sums (-1, 0) (-1, -2) (-3, -2) (-3, -5) (-3, -5),
    # predictions 1 0 1 0 0: it knows from the step at -4 on (the one at -8 does not count,
    # the prediction changes again after it).
    rows = [  # (drive, counted, log-likelihoods, y - iy)
        (0, True, [-1.0, 0.0], -10.0), (1, True, [0.0, -1.0], -9.5),
        (0, True, [0.0, -2.0], -8.0), (0, False, [-50.0, 0.0], -7.0),  # not counted
        (1, True, [0.0, -1.0], -7.5), (0, True, [-2.0, 0.0], -6.0),
        (2, True, [0.0, -1.0], -6.5), (2, True, [-3.0, 0.0], -5.5),  # drive 2 ends wrong
        (0, True, [0.0, -3.0], -4.0), (0, True, [0.0, 0.0], -2.0),
        (3, False, [0.0, -1.0], -3.0),  # drive 3: nothing counted
    ]
    drive = np.array([r[0] for r in rows])
    counted = np.array([r[1] for r in rows])
    log_likelihood = np.array([r[2] for r in rows])
    where = np.array([r[3] for r in rows])
    true_goals = np.array([0, 0, 0, 0])
    knows = intent.knowing_positions(reference_steps(log_likelihood, "loglik"), drive, true_goals,
                                     where, counted)
    assert knows[0] == -4.0
    assert knows[1] == -9.5  # right from its first counted step
    assert np.isnan(knows[2]) and np.isnan(knows[3])
    median, share, never = intent.knowing_summary(knows)
    assert median == np.inf and share == pytest.approx(0.25) and never == 2  # -9.5 -4 inf inf
    median, share, never = intent.knowing_summary(knows[:3])
    assert median == -4.0 and share == pytest.approx(1 / 3) and never == 1
    line = intent.knowing_line(knows[:3])
    assert "a median 4.00 m before the crossing" in line
    assert "0.3333 of drives" in line and "1 never" in line
    # the posterior vote: each step's (0, -k) or (-k, 0) is a vote of sigmoid(k) : sigmoid(-k)
    knows = intent.knowing_positions(reference_steps(log_likelihood, "posterior"), drive,
                                     true_goals, where, counted)
    assert knows[1] == -9.5 and np.isnan(knows[3])


class LinearPolicies:
    """Stand-in goal policies in NumPy: goal g's mean steering is 0.05 (1 - g) + 0.001 x,
    throttle 0.5; fixed covariances. Counts its calls."""

    def __init__(self, num_goals: int = 3):
        self.num_goals, self.calls = num_goals, 0

    def gaussians(self, obs):
        self.calls += 1
        obs = np.asarray(obs, dtype=np.float64)
        n, g = len(obs), np.arange(self.num_goals)
        means = np.empty((n, self.num_goals, 2))
        means[..., 0] = 0.05 * (1 - g)[None] + 0.001 * obs[:, :1]
        means[..., 1] = 0.5
        covariances = np.tile(np.array([[0.01, 0.002], [0.002, 0.04]]), (n, self.num_goals, 1, 1))
        return means, covariances


def test_recorded_drives_go_through_the_policies_in_one_batch():
    rng = np.random.default_rng(4)
    drives = []
    for d in range(5):
        n = 60 + 7 * d
        drive = np.zeros((n, 7))
        drive[:, 0] = 42.45 + rng.normal(size=n) * 0.2
        drive[:, 1] = np.linspace(5.0, 70.0, n)  # straight up through the crossing at iy = 50
        drive[:, 3], drive[:, 4] = np.pi / 2, 50.0
        drive[:, 5:] = rng.normal(size=(n, 2)) * [0.1, 0.3]
        drives.append(drive)
    data = np.concatenate(drives)
    drive_index = np.concatenate([np.full(len(d), i) for i, d in enumerate(drives)])
    true_goals = np.array([0, 1, 2, 1, 0])
    for rule in intent.RULES:
        policies = LinearPolicies()
        result = intent.infer_demonstrations("intersection", policies, data, drive_index,
                                             true_goals, {"x": 5}, rule, goal_posterior=goal_posterior,
                                             gaussian_nll=reference_nll)
        assert policies.calls == 1
        for i, rows in enumerate(drives):
            counted = intent.scored_steps("intersection", rows)
            assert counted.any() and not counted.all()
            means, covariances = LinearPolicies().gaussians(rows[counted, :5])
            if rule == "posterior":
                expected = goal_posterior(rows[counted, 5:], means, covariances).sum(axis=0)
            else:
                expected = reference_log_likelihoods(rows[counted, 5:], means, covariances).sum(axis=0)
            assert result.scores[i] == pytest.approx(expected, rel=1e-12)
        assert result.predictions.tolist() == np.argmax(result.scores, axis=1).tolist()
        assert result.knowing.shape == (5,)
        known = result.knowing[~np.isnan(result.knowing)]
        assert np.all((known > -12) & (known < 3))  # inside the approach, around iy
    with pytest.raises(ValueError, match="goal_posterior"):
        intent.infer_demonstrations("intersection", LinearPolicies(), data, drive_index,
                                    true_goals, {"x": 5}, "posterior")


def test_simulated_episodes_score_by_either_rule():
    episode_goals, seeds = np.array([0, 1, 2, 1]), np.arange(4)
    from carlo.drivers import make_driver

    results = {}
    for rule in intent.RULES:
        driver = make_driver("expert", "intersection", episode_goals, np.random.default_rng(1))
        results[rule] = intent.run_intent_inference(
            "intersection", driver, LinearPolicies(), episode_goals, seeds, rule,
            goal_posterior=goal_posterior, gaussian_nll=reference_nll)
    posterior, loglik = results["posterior"], results["loglik"]
    np.testing.assert_array_equal(posterior.log_likelihoods, loglik.log_likelihoods)
    flat = posterior.log_likelihoods.reshape(-1, 3)  # each step's P(g | o, a), by Bayes' rule
    assert posterior.posteriors.reshape(-1, 3) == pytest.approx(reference_steps(flat, "posterior"),
                                                                rel=1e-9)
    summed = (posterior.posteriors * posterior.scored[..., None]).sum(axis=0)
    assert posterior.scores == pytest.approx(summed)
    summed = (loglik.log_likelihoods * loglik.scored[..., None]).sum(axis=0)
    assert loglik.scores == pytest.approx(summed)
    for result in results.values():
        assert result.predictions.tolist() == np.argmax(result.scores, axis=1).tolist()
        assert result.knowing_positions().shape == (4,)
    # Either run rescored by the other rule gives that rule's own run, without driving again.
    np.testing.assert_array_equal(posterior.predictions_by("loglik"), loglik.predictions)
    np.testing.assert_array_equal(loglik.predictions_by("posterior"), posterior.predictions)
    texts = intent.episode_texts(loglik, 0)
    assert len(texts) == loglik.steps[0] + 1
    # Without gaussian_nll a run keeps the posteriors alone: rule 'loglik' says what it lacks.
    driver = make_driver("expert", "intersection", episode_goals, np.random.default_rng(1))
    alone = intent.run_intent_inference("intersection", driver, LinearPolicies(), episode_goals,
                                        seeds, goal_posterior=goal_posterior)
    assert alone.log_likelihoods is None
    np.testing.assert_array_equal(alone.predictions, posterior.predictions)
    with pytest.raises(ValueError, match="gaussian_nll"):
        alone.predictions_by("loglik")
    with pytest.raises(ValueError, match="gaussian_nll"):
        intent.run_intent_inference("intersection", driver, LinearPolicies(), episode_goals, seeds,
                                    "loglik", goal_posterior=goal_posterior)


# ---- --demonstrations, end to end --------------------------------------------------------
def cut_demonstrations(folder, names, drives_per_goal: int = 20) -> int:
    """The first drives of each shipped intersection file, saved stacked in `folder`."""
    os.makedirs(folder, exist_ok=True)
    for name in names:
        data = np.load(os.path.join(SHIPPED_DATA, f"intersection_{name}.npy"))
        drives = split_drives("intersection", data)[:drives_per_goal]
        np.save(os.path.join(folder, f"intersection_{name}.npy"), np.concatenate(drives))
    return drives_per_goal * len(names)


def parse_demonstration_run(stdout: str):
    lines = stdout.splitlines()
    header = next(i for i, line in enumerate(lines) if line.split()[:2] == ["goal", "left"])
    columns = lines[header].split()[1:]
    table = np.array([[int(v) for v in lines[header + 1 + k].split()[1:]] for k in range(3)])
    accuracy = float(re.search(r"^Accuracy = ([0-9.]+)$", stdout, re.M).group(1))
    knows = re.search(r"^Knows the goal .*: (a median [0-9.]+ m (?:before|past) the crossing|never[^;]*); "
                      r"([0-9.]+) of drives know it 5 m or more before the crossing; (\d+) never$",
                      stdout, re.M)
    assert knows, stdout
    return columns, table, accuracy, knows


@pytest.mark.skipif(not (shipped("intersection") and all(
    os.path.exists(os.path.join(SHIPPED_DATA, f"intersection_{g}.npy")) for g in goals["intersection"])),
    reason="needs the shipped intersection policies and demonstrations")
def test_recorded_drives_end_to_end(tmp_path):
    folder = tmp_path / "demos"
    drives = cut_demonstrations(folder, goals["intersection"])
    result = run_main("intent_inference.py", "--scenario", "intersection", "--demonstrations",
                      str(folder))
    assert result.returncode == 0, result.stderr
    read = ", ".join(f"20 from {folder / f'intersection_{g}.npy'}" for g in goals["intersection"])
    assert f"{drives} recorded drives ({read})" in result.stdout
    assert "sums P(g | o, a)" in result.stdout
    columns, table, accuracy, knows = parse_demonstration_run(result.stdout)
    assert columns[:3] == goals["intersection"]
    assert table.sum() == drives and table.sum(axis=1).tolist() == [20, 20, 20]
    assert accuracy == pytest.approx(np.trace(table) / drives, abs=1e-4)
    assert 0 <= float(knows.group(2)) <= 1

    # One goal's file missing, the other rule: its row is empty, the rest as read.
    partial = tmp_path / "partial"
    drives = cut_demonstrations(partial, ["left", "right"], 10)
    result = run_main("intent_inference.py", "--scenario", "intersection", "--demonstrations",
                      str(partial), "--rule", "loglik")
    assert result.returncode == 0, result.stderr
    assert f"{drives} recorded drives (10 from {partial / 'intersection_left.npy'}, 10 from " \
           f"{partial / 'intersection_right.npy'})" in result.stdout
    assert "sums log P(a | o, g)" in result.stdout
    columns, table, accuracy, knows = parse_demonstration_run(result.stdout)
    assert table.sum() == drives and table.sum(axis=1).tolist() == [10, 0, 10]
    assert accuracy == pytest.approx(np.trace(table) / drives, abs=1e-4)


def test_missing_or_unsplittable_demonstrations_are_one_line_errors(tmp_path):
    result = run_main("intent_inference.py", "--scenario", "intersection", "--demonstrations",
                      str(tmp_path))
    assert result.returncode == 2
    message = result.stderr.strip().splitlines()
    assert len(message) == 1 and "intersection_left.npy" in message[0] and str(tmp_path) in message[0]
    np.save(tmp_path / "lanechange_left.npy", np.zeros((10, 5)))
    result = run_main("intent_inference.py", "--scenario", "lanechange", "--demonstrations",
                      str(tmp_path))
    assert result.returncode == 2
    message = result.stderr.strip().splitlines()
    assert len(message) == 1 and "cannot be told apart" in message[0]
    np.save(tmp_path / "intersection_left.npy", np.zeros((10, 4)))
    result = run_main("intent_inference.py", "--scenario", "intersection", "--demonstrations",
                      str(tmp_path))
    assert result.returncode == 2 and "shape (10, 4)" in result.stderr
    assert "Traceback" not in result.stderr
