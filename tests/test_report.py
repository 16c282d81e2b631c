"""report.py: the pieces it measures with, and a tiny end-to-end run that writes every file
it promises (stand-in policies in a temporary folder; the shipped ones may not exist)."""
import os
import re
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

import collect_data
import evaluation
import report
from carlo.experts import get_expert
from carlo.scenarios.base import STEERING_LIMIT, THROTTLE_MAX, THROTTLE_MIN
from utils import goals

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SECTIONS = ["## Imitation policies", "## Training", "## Experts and demonstrations",
            "## Intent inference", "## Shared autonomy"]


# ---- the pieces ----------------------------------------------------------------------------
def recorded_expert_episodes(scenario, goal, episodes, seed):
    """Expert episodes as data/ holds them (observation, applied action per row), and the
    true poses the rollout recorded."""
    expert, rng, rows = get_expert(scenario), np.random.default_rng(seed), []

    def act(obs):
        actions = expert(obs, goal, rng)
        applied = np.stack([np.clip(actions[:, 0], -STEERING_LIMIT, STEERING_LIMIT),
                            np.clip(actions[:, 1], THROTTLE_MIN, THROTTLE_MAX)], axis=1)
        rows.append(np.concatenate([obs, applied], axis=1))
        return applied

    result = evaluation.rollout(scenario, goal, act, episodes, seed, record=True)
    stacked = np.stack(rows, axis=1)
    return [stacked[i, :result.steps[i]] for i in range(episodes)], result


@pytest.mark.parametrize("scenario", list(goals))
def test_split_episodes_finds_each_episode_of_a_demonstration_file(scenario):
    data, info = collect_data.collect(scenario, goals[scenario][-1], episodes=6, seed=3, verbose=False)
    episodes = report.split_episodes(data, scenario)
    assert [len(e) for e in episodes] == info["lengths"].tolist()
    np.testing.assert_array_equal(np.concatenate(episodes), data)


def test_lanechange_path_is_the_true_path_less_its_unobserved_start():
    episodes, result = recorded_expert_episodes("lanechange", 1, episodes=4, seed=7)
    for rows, poses in zip(episodes, result.trajectories):
        path = report.demonstration_path(rows, "lanechange")
        np.testing.assert_allclose(path[:, 0], poses[:len(rows), 0], atol=1e-12)
        np.testing.assert_allclose(path[:, 1], poses[:len(rows), 1] - poses[0, 1], atol=1e-9)


def test_circularroad_path_is_within_a_quarter_metre_of_the_car():
    episodes, result = recorded_expert_episodes("circularroad", 0, episodes=3, seed=1)
    for rows, poses in zip(episodes, result.trajectories):
        error = np.hypot(*(report.demonstration_path(rows, "circularroad") - poses[:len(rows), :2]).T)
        assert error.max() < 0.25, error.max()


def test_intersection_paths_share_the_reference_crossing():
    episodes, _ = recorded_expert_episodes("intersection", 0, episodes=2, seed=0)
    for rows in episodes:
        path = report.demonstration_path(rows, "intersection")
        np.testing.assert_allclose(path[:, 1] - rows[:, 1], report.REFERENCE_INTERSECTION_Y - rows[:, 4])


def test_expert_rates_are_collect_data_evaluate_rates():
    class Args:
        episodes, seed = 12, 5

    results = report.evaluate_experts(Args, progress=lambda message: None)
    for (scenario, goal), result in results.items():
        assert result.success_rate == collect_data.evaluate(scenario, goal, 12, seed=5), (scenario, goal)


def test_schedule_and_time_of_a_restored_training_log():
    log = pd.DataFrame({"epoch": [1, 2, 3, 4, 5], "loss": [0.5, 0.3, 0.2, 0.15, 0.14],
                        "lr": [3e-3, 3e-3, 3e-3, 1e-3, 1e-3], "seconds": [10, 20, 30, 5, 11]})
    assert report.schedule(log) == "0.003 x 3, then 0.001 x 2 (--restore)"
    assert report.training_seconds(log) == 41
    same_rate = log.assign(lr=3e-3)
    assert report.schedule(same_rate) == "0.003 x 3, then 0.003 x 2 (--restore)"


def test_paired_difference_and_cells():
    before = np.array([1, 0, 0, 1, 0], bool)
    after = np.array([1, 1, 1, 0, 0], bool)
    mean, low, high = report.paired_difference(before, after)
    d = np.array([0, 1, 1, -1, 0])
    assert mean == pytest.approx(0.2)
    assert high - mean == pytest.approx(1.96 * d.std(ddof=1) / np.sqrt(5))
    assert low < mean < high
    assert report.rate_cells(0, 10) == ("0.000", "[0.000, 0.278]")


def test_markdown_table():
    table = report.markdown_table(pd.DataFrame({"a": [1, 2], "b": ["x", "y"]}))
    assert table == "| a | b |\n|---|---|\n| 1 | x |\n| 2 | y |"


def test_bad_arguments_are_clear_errors(tmp_path, capsys):
    with pytest.raises(SystemExit):
        report.parse_args(["--episodes", "0"])
    assert "--episodes: must be at least 1, got 0" in capsys.readouterr().err
    report.parse_args(["--policy-dir", str(tmp_path / "nowhere")])  # every policy "not trained"
    assert "warning: --policy-dir" in capsys.readouterr().err
    (tmp_path / "a_file").write_text("")
    with pytest.raises(SystemExit):
        report.parse_args(["--out", str(tmp_path / "a_file")])
    assert "argument --out:" in capsys.readouterr().err


# ---- end to end ----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def standin_policies(tmp_path_factory):
    """Linear Keras policies set by hand: IL intersection straight and all (a lane keeper),
    ILDIST lanechange left and right (lane keepers with a fixed covariance), CoIL
    intersection (every head the lane keeper). Everything else is absent, so the report
    must say "not trained". A two-run training log for IL straight."""
    keras = pytest.importorskip("keras")
    folder = tmp_path_factory.mktemp("policies")

    def linear(size, kernel, bias):
        obs = keras.Input((size,))
        layer = keras.layers.Dense(len(bias))
        model = keras.Model(obs, layer(obs))
        layer.set_weights([np.asarray(kernel, np.float32), np.asarray(bias, np.float32)])
        return model

    # steering = -0.5 (x - 42.45) - (heading - pi/2); throttle = 1 - 0.1 speed
    kernel = np.zeros((5, 2))
    kernel[0, 0], kernel[3, 0], kernel[2, 1] = -0.5, -1.0, -0.1
    bias = [0.5 * 42.45 + np.pi / 2, 1.0]
    linear(5, kernel, bias).save(folder / "intersection_straight_IL.keras")
    linear(5, kernel, bias).save(folder / "intersection_all_IL.keras")
    pd.DataFrame({"epoch": [1, 2, 3], "loss": [0.3, 0.2, 0.1], "lr": [3e-3, 3e-3, 1e-3],
                  "seconds": [1.0, 2.0, 1.0], "batch_size": 4096, "seed": 0}).to_csv(
        folder / "intersection_straight_IL.csv", index=False)

    for goal, lane_x in (("left", 37.55), ("right", 42.45)):
        kernel = np.zeros((3, 6))  # obs [x, speed, heading] -> mean (2), covariance (4)
        kernel[0, 0], kernel[2, 0], kernel[1, 1] = -0.1, -1.0, -0.08
        bias = [0.1 * lane_x + np.pi / 2, 0.8, 0.01, 0.0, 0.0, 0.01]
        linear(3, kernel, bias).save(folder / f"lanechange_{goal}_ILDIST.keras")

    obs, command = keras.Input((5,)), keras.Input((), dtype="int32")
    heads = keras.layers.Dense(6)
    per_head = keras.layers.Reshape((3, 2))(heads(obs))
    one_hot = keras.layers.CategoryEncoding(num_tokens=3, output_mode="one_hot")(command)
    coil = keras.Model([obs, command], keras.layers.Dot(axes=1)([one_hot, per_head]))
    kernel, bias = np.zeros((5, 6), np.float32), np.zeros(6, np.float32)
    for k in range(3):
        kernel[0, 2 * k], kernel[3, 2 * k], kernel[2, 2 * k + 1] = -0.5, -1.0, -0.1
        bias[2 * k], bias[2 * k + 1] = 0.5 * 42.45 + np.pi / 2, 1.0
    heads.set_weights([kernel, bias])
    coil.save(folder / "intersection_all_CoIL.keras")
    return folder


def run_report(out, policy_dir, *extra):
    env = dict(os.environ, PYTHONPATH=REPO, MPLBACKEND="Agg", TF_CPP_MIN_LOG_LEVEL="3")
    env.pop("DISPLAY", None)
    return subprocess.run([sys.executable, os.path.join(REPO, "report.py"), "--quick", "--episodes", "6",
                           "--policy-dir", str(policy_dir), "--data-dir", os.path.join(REPO, "data"),
                           "--out", str(out), *extra],
                          cwd=REPO, env=env, capture_output=True, text=True, timeout=240)


def row_of(markdown, *cells):
    pattern = r"^\| " + r" \| ".join(re.escape(c) for c in cells) + r" \| (.*)$"
    match = re.search(pattern, markdown, re.M)
    assert match, f"no row {cells} in results.md"
    return [c.strip() for c in match.group(1).rstrip(" |").split(" | ")]


def test_report_writes_every_file_it_promises(standin_policies, tmp_path):
    from PIL import Image

    out = tmp_path / "reports"
    done = run_report(out, standin_policies)
    assert done.returncode == 0, done.stderr
    assert "report [" in done.stderr  # progress on stderr
    markdown = (out / "results.md").read_text()
    for section in SECTIONS:
        assert section in markdown
    assert markdown.index(SECTIONS[0]) < markdown.index(SECTIONS[-1])

    linked = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", markdown)
    expected = {"training_loss.png", "rollouts_IL_intersection.png", "rollouts_CoIL_intersection.png",
                "rollouts_ILDIST_lanechange.png", "demonstrations_intersection.png",
                "demonstrations_lanechange.png", "demonstrations_circularroad.png",
                "rollouts_expert_circularroad.png", "intent_lanechange_expert.png",
                "intent_lanechange_noisy.png", "shared_autonomy_paths_lanechange.png",
                "shared_autonomy_lanechange_noisy.png"}
    assert expected <= set(linked)
    for name in linked:
        path = out / name
        assert path.stat().st_size > 0
        with Image.open(path) as image:
            image.load()
            assert image.format == "PNG" and min(image.size) > 100
    assert sorted(p.name for p in out.iterdir()) == sorted(set(linked) | {"results.md"})  # no temp files

    # Absent policies are "not trained", present ones measured; the stand-in lane keeper
    # drives straight, so its rate is the one evaluation.rollout gives and it never turns.
    assert row_of(markdown, "IL", "intersection", "left")[0] == "not trained"
    assert row_of(markdown, "ILDIST", "circularroad", "outer")[0] == "not trained"
    assert row_of(markdown, "intersection", "expert")[0] == "not trained"  # intent: no ILDIST
    import training

    model = training.load_policy(training.policy_path(str(standin_policies), "intersection", "straight", "IL"))
    direct = evaluation.rollout("intersection", "straight", evaluation.il_act(model, "intersection"), 6, 0)
    rate, interval, episodes = row_of(markdown, "IL", "intersection", "straight")[:3]
    assert (rate, interval) == report.rate_cells(direct.successes, 6) and episodes == "6"
    reached = row_of(markdown, "IL", "intersection", "6")  # targets reached by goal 'all'
    assert reached[0] == "0" and reached[2] == "0"  # never left, never right
    assert row_of(markdown, "IL", "intersection", "straight", "3")[0] == "0.003 x 2, then 0.001 x 1 (--restore)"
    assert "| policy | scenario | goal | success rate |" in done.stdout  # the main table, printed

    again = run_report(tmp_path / "again", standin_policies)
    assert again.returncode == 0, again.stderr
    assert (tmp_path / "again" / "results.md").read_text() == markdown  # the same, to the byte
    for name in linked:
        assert (tmp_path / "again" / name).read_bytes() == (out / name).read_bytes(), name
