"""report.py and analysis.report: the pieces it measures with, and a tiny end-to-end run that
writes every file it promises (stand-in policies in a temporary folder; the shipped ones may
not exist)."""
import json
import os
import re
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from carlo import collection
from conftest import run_main
from hri import evaluation
import report
from analysis.report import evaluations, figures, markdown, tables
from carlo.experts import get_expert
from carlo.scenarios.base import STEERING_LIMIT, THROTTLE_MAX, THROTTLE_MIN
from utils import goals, obs_sizes, split_drives

# One worker runs this file, so that the end-to-end run (a module fixture) is made once.
pytestmark = pytest.mark.xdist_group("report")
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SECTIONS = ["## Imitation policies", "## Training", "## Drivers and demonstrations",
            "## Intent inference", "### The two intent rules side by side", "## Shared autonomy"]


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
def test_split_drives_finds_each_episode_of_a_demonstration_file(scenario):
    data, info = collection.collect(scenario, goals[scenario][-1], episodes=6, seed=3, verbose=False)
    episodes = split_drives(scenario, data, every_scenario=True)
    assert [len(e) for e in episodes] == info["lengths"].tolist()
    np.testing.assert_array_equal(np.concatenate(episodes), data)


def test_split_drives_reads_the_keyboard_humans_files():
    """The keyboard human's recorded keys may pass the action limits (the car clips them);
    the split must predict the next row from the clipped action."""
    data, info = collection.collect("intersection", "right", episodes=8, seed=2, verbose=False,
                                      driver="human")
    n_obs = obs_sizes["intersection"]
    assert np.abs(data[:, n_obs + 1]).max() > THROTTLE_MAX  # the noise passes the limit
    episodes = split_drives("intersection", data)
    assert [len(e) for e in episodes] == info["lengths"].tolist()
    # outside the intersection the rule is the bicycle model's
    data, info = collection.collect("lanechange", "left", episodes=8, seed=2, verbose=False, driver="human")
    episodes = split_drives("lanechange", data, every_scenario=True)
    assert [len(e) for e in episodes] == info["lengths"].tolist()


def test_lanechange_path_is_the_true_path_less_its_unobserved_start():
    episodes, result = recorded_expert_episodes("lanechange", 1, episodes=4, seed=7)
    for rows, poses in zip(episodes, result.trajectories):
        path = figures.demonstration_path(rows, "lanechange")
        np.testing.assert_allclose(path[:, 0], poses[:len(rows), 0], atol=1e-12)
        np.testing.assert_allclose(path[:, 1], poses[:len(rows), 1] - poses[0, 1], atol=1e-9)


def test_circularroad_path_is_within_a_quarter_metre_of_the_car():
    episodes, result = recorded_expert_episodes("circularroad", 0, episodes=3, seed=1)
    for rows, poses in zip(episodes, result.trajectories):
        error = np.hypot(*(figures.demonstration_path(rows, "circularroad") - poses[:len(rows), :2]).T)
        assert error.max() < 0.25, error.max()


def test_intersection_paths_share_the_reference_crossing():
    episodes, _ = recorded_expert_episodes("intersection", 0, episodes=2, seed=0)
    for rows in episodes:
        path = figures.demonstration_path(rows, "intersection")
        np.testing.assert_allclose(path[:, 1] - rows[:, 1], figures.REFERENCE_INTERSECTION_Y - rows[:, 4])


def test_expert_rates_are_collect_data_evaluate_rates():
    class Args:
        episodes, seed = 12, 5

    results = evaluations.evaluate_experts(Args, progress=lambda message: None)
    for (scenario, goal), result in results.items():
        expected = collection.evaluate(scenario, goal, 12, seed=5, driver="expert")
        assert result.success_rate == expected, (scenario, goal)


def test_keyboard_human_rates_are_collect_data_evaluate_rates():
    class Args:
        episodes, seed = 12, 5

    results = evaluations.evaluate_humans(Args, progress=lambda message: None)
    assert set(results) == {(s, g) for s in goals for g in goals[s]}
    for (scenario, goal), result in results.items():
        expected = collection.evaluate(scenario, goal, 12, seed=5, driver="human")
        assert result.success_rate == expected, (scenario, goal)
    sentence = markdown.human_sentence(results)
    assert sentence.startswith("People fail sometimes") and "(straight)" in sentence


def test_policy_rows_pair_each_intersection_policy_with_its_path_tracker_twin():
    rows = evaluations.policy_runs()
    shipped = [r for r in rows if r[3] is not None]
    assert [r[:4] for r in shipped] == evaluations.POLICIES
    for kind, scenario, goal, target, trained_on in shipped:
        twins = [r for r in rows if r[:3] == (kind, scenario, goal) and r[3] is None]
        assert len(twins) == (scenario == "intersection"), (kind, scenario, goal)
        assert trained_on == ("keyboard human" if scenario == "intersection" else "scripted driver")
    assert all(r[4] == "path tracker" for r in rows if r[3] is None)


def test_median_cell():
    assert evaluations.median_cell(-11.287) == "-11.29 m"
    assert evaluations.median_cell(float("inf")) == "never (most drives)"


def test_schedule_and_time_of_a_restored_training_log():
    log = pd.DataFrame({"epoch": [1, 2, 3, 4, 5], "loss": [0.5, 0.3, 0.2, 0.15, 0.14],
                        "lr": [3e-3, 3e-3, 3e-3, 1e-3, 1e-3], "seconds": [10, 20, 30, 5, 11]})
    # a log from before the lr_half_life column: only the starting rates are known
    assert tables.schedule(log) == "0.003 x 3, starting rate, then 0.001 x 2 (--restore), starting rate"
    assert tables.training_seconds(log) == 41
    halving = log.assign(lr=3e-3, lr_half_life=75.0)
    assert tables.schedule(halving) == ("0.003 x 3, halving every 75 epochs, then 0.003 x 2 "
                                        "(--restore), halving every 75 epochs")


def test_paired_difference_and_cells():
    before = np.array([1, 0, 0, 1, 0], bool)
    after = np.array([1, 1, 1, 0, 0], bool)
    mean, low, high = tables.paired_difference(before, after)
    d = np.array([0, 1, 1, -1, 0])
    assert mean == pytest.approx(0.2)
    assert high - mean == pytest.approx(1.96 * d.std(ddof=1) / np.sqrt(5))
    assert low < mean < high
    assert tables.rate_cells(0, 10) == ("0.000", "[0.000, 0.278]")


def test_bench_tables_are_read_where_the_benches_write_them(tmp_path):
    """The shipped CSVs in reports/ give the learning-curve and DAgger tables; a folder
    without them gives None and the line that names the commands."""
    curves, rounds, setting = tables.learning_curve_tables(os.path.join(REPO, "reports"))
    assert setting.to_dict("records") == [{"episodes": "300", "seeds": "0, 1 and 2"}]
    assert len(curves) == 18 and {"10 drives", "400 drives"} <= set(curves.columns)
    assert len(rounds) == len(pd.read_csv(os.path.join(REPO, "reports", "dagger.csv")))
    assert tables.learning_curve_tables(str(tmp_path)) is None
    assert tables.missing_bench_line(str(tmp_path)) == (
        f"no bench results in {tmp_path}/ (learning_curves.csv, learning_curves.png, dagger.csv, "
        "dagger.png missing): `python -m bench.learning_curves` and `python -m bench.dagger_vs_bc` "
        "write them")
    assert tables.seeds_cell({"median": 0.9367, "min": 0.8633, "max": 0.9733}) == "0.937 (0.86-0.97)"
    assert tables.seeds_cell({"median": 1.0, "min": 0.996, "max": 1.0}) == "1.000"


def test_markdown_table():
    table = tables.markdown_table(pd.DataFrame({"a": [1, 2], "b": ["x", "y"]}))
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
def linear(keras, size, kernel, bias):
    obs = keras.Input((size,))
    layer = keras.layers.Dense(len(bias))
    model = keras.Model(obs, layer(obs))
    layer.set_weights([np.asarray(kernel, np.float32), np.asarray(bias, np.float32)])
    return model


# The intersection lane keeper: steering = -0.5 (x - 42.45) - (heading - pi/2), throttle =
# 1 - 0.1 speed, as a linear layer on the observation [x, y, speed, heading, iy].
KEEPER_KERNEL = np.zeros((5, 2))
KEEPER_KERNEL[0, 0], KEEPER_KERNEL[3, 0], KEEPER_KERNEL[2, 1] = -0.5, -1.0, -0.1
KEEPER_BIAS = [0.5 * 42.45 + np.pi / 2, 1.0]


@pytest.fixture(scope="module")
def standin_policies(tmp_path_factory):
    """Linear Keras policies set by hand: IL intersection straight and all (a lane keeper),
    ILDIST intersection per goal (the lane keeper steering 0.2 left, straight or 0.2 right,
    a fixed covariance), ILDIST lanechange left and right (lane keepers with a fixed
    covariance), CoIL intersection (every head the lane keeper); in expert/ (the path
    tracker's comparison) only IL intersection straight. Everything else is absent, so the
    report must say "not trained" or "not shipped". A two-run training log for IL straight."""
    keras = pytest.importorskip("keras")
    folder = tmp_path_factory.mktemp("policies")
    (folder / "expert").mkdir()

    linear(keras, 5, KEEPER_KERNEL, KEEPER_BIAS).save(folder / "intersection_straight_IL.keras")
    linear(keras, 5, KEEPER_KERNEL, KEEPER_BIAS).save(folder / "intersection_all_IL.keras")
    linear(keras, 5, KEEPER_KERNEL, KEEPER_BIAS).save(folder / "expert" / "intersection_straight_IL.keras")
    pd.DataFrame({"epoch": [1, 2, 3], "loss": [0.3, 0.2, 0.1], "lr": [3e-3, 3e-3, 1e-3],
                  "seconds": [1.0, 2.0, 1.0], "batch_size": 4096, "seed": 0}).to_csv(
        folder / "intersection_straight_IL.csv", index=False)

    for goal, turn in (("left", 0.2), ("straight", 0.0), ("right", -0.2)):
        kernel = np.concatenate([KEEPER_KERNEL, np.zeros((5, 4))], axis=1)
        bias = [KEEPER_BIAS[0] + turn, KEEPER_BIAS[1], 0.05, 0.0, 0.0, 0.5]
        linear(keras, 5, kernel, bias).save(folder / f"intersection_{goal}_ILDIST.keras")

    for goal, lane_x in (("left", 37.55), ("right", 42.45)):
        kernel = np.zeros((3, 6))  # obs [x, speed, heading] -> mean (2), covariance (4)
        kernel[0, 0], kernel[2, 0], kernel[1, 1] = -0.1, -1.0, -0.08
        bias = [0.1 * lane_x + np.pi / 2, 0.8, 0.01, 0.0, 0.0, 0.01]
        linear(keras, 3, kernel, bias).save(folder / f"lanechange_{goal}_ILDIST.keras")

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


DEMONSTRATIONS_PER_FILE = 5


@pytest.fixture(scope="module")
def standin_data(tmp_path_factory):
    """A small data folder in the layout of issue 9: the keyboard human's intersection
    drives, the scripted drivers' lanechange and circularroad drives, and in expert/ the
    path tracker's intersection drives; DEMONSTRATIONS_PER_FILE drives per file."""
    folder = tmp_path_factory.mktemp("data")
    for scenario in goals:
        for goal in goals[scenario]:
            driver = "human" if scenario == "intersection" else "expert"
            data, _ = collection.collect(scenario, goal, DEMONSTRATIONS_PER_FILE, seed=0,
                                           verbose=False, driver=driver)
            np.save(folder / f"{scenario}_{goal}.npy", data)
    (folder / "expert").mkdir()
    for goal in goals["intersection"]:
        data, _ = collection.collect("intersection", goal, DEMONSTRATIONS_PER_FILE, seed=0,
                                       verbose=False, driver="expert")
        np.save(folder / "expert" / f"intersection_{goal}.npy", data)
    return folder


def report_args(out, policy_dir, data_dir, *extra):
    return ["--quick", "--episodes", "6", "--policy-dir", str(policy_dir), "--data-dir", str(data_dir),
            "--out", str(out), "--bench-dir", os.path.join(data_dir, "no_benches"), *extra]


def run_report(out, policy_dir, data_dir, *extra):
    """report.py in a process of its own."""
    env = dict(os.environ, PYTHONPATH=REPO, MPLBACKEND="Agg", TF_CPP_MIN_LOG_LEVEL="3")
    env.pop("DISPLAY", None)
    return subprocess.run([sys.executable, os.path.join(REPO, "report.py"),
                           *report_args(out, policy_dir, data_dir, *extra)],
                          cwd=REPO, env=env, capture_output=True, text=True, timeout=300)


def row_of(markdown, *cells):
    pattern = r"^\| " + r" \| ".join(re.escape(c) for c in cells) + r" \| (.*)$"
    match = re.search(pattern, markdown, re.M)
    assert match, f"no row {cells} in results.md"
    rest = match.group(1).rstrip()
    return [c.strip() for c in rest[:-1 if rest.endswith("|") else None].split("|")]  # empty cells kept


def script_lines(capsys, main, argv):
    """What a script's main(argv) prints, run in this process."""
    assert main(argv) == 0
    return capsys.readouterr().out.splitlines()


@pytest.fixture(scope="module")
def report_run(standin_policies, standin_data, tmp_path_factory):
    """report.py run in this process."""
    out = tmp_path_factory.mktemp("run") / "reports"
    done = run_main("report.py", *report_args(out, standin_policies, standin_data))
    assert done.returncode == 0, done.stderr
    return out, done


@pytest.mark.slow
def test_report_writes_every_file_it_promises(standin_policies, standin_data, report_run, tmp_path):
    from PIL import Image

    out, done = report_run
    assert "report [" in done.stderr  # progress on stderr
    # no bench CSVs: said in one line on stderr, with the commands that write them, and in the text
    missing = [line for line in done.stderr.splitlines() if "no bench results" in line]
    assert len(missing) == 1 and "`python -m bench.learning_curves`" in missing[0] and \
        "`python -m bench.dagger_vs_bc`" in missing[0] and "learning_curves.csv" in missing[0]
    assert "retracing" not in done.stderr  # TensorFlow's one-trace-per-policy warning is muted
    markdown = (out / "results.md").read_text()
    assert "Not in this report: no bench results in" in markdown
    for section in SECTIONS:
        assert section in markdown
    assert markdown.index(SECTIONS[0]) < markdown.index(SECTIONS[-1])

    linked = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", markdown)
    expected = {"training_loss.png", "rollouts_IL_intersection.png", "rollouts_CoIL_intersection.png",
                "rollouts_IL_intersection_expert.png", "rollouts_ILDIST_lanechange.png",
                "demonstrations_intersection.png", "demonstrations_intersection_expert.png",
                "demonstrations_lanechange.png", "demonstrations_circularroad.png",
                "rollouts_expert_circularroad.png", "rollouts_human_intersection.png",
                "intent_intersection_human.png", "intent_lanechange_expert.png",
                "intent_lanechange_human.png", "intent_rules_intersection.png",
                "shared_autonomy_paths_lanechange.png", "shared_autonomy_lanechange_human.png"}
    assert expected <= set(linked)
    assert "rollouts_CoIL_intersection_expert.png" not in linked  # nothing of it shipped
    for name in linked:
        path = out / name
        assert path.stat().st_size > 0
        with Image.open(path) as image:
            image.load()
            assert image.format == "PNG" and min(image.size) > 100
    assert sorted(p.name for p in out.iterdir()) == sorted(set(linked) | {"results.md", "results.json"})  # no temp files

    # Absent policies are "not trained" (shipped) or "not shipped" (the path tracker's
    # comparison), present ones measured; the stand-in lane keeper drives straight, so its
    # rate is the one evaluation.rollout gives and it never turns.
    assert row_of(markdown, "IL", "intersection", "left", "keyboard human")[0] == "not trained"
    assert row_of(markdown, "IL", "intersection", "left", "path tracker")[0] == "not shipped"
    assert row_of(markdown, "ILDIST", "circularroad", "outer", "scripted driver")[0] == "not trained"
    assert row_of(markdown, "circularroad", "expert")[0] == "not trained"  # intent: no ILDIST
    from hri import policy_files

    model = policy_files.load_policy(policy_files.policy_path(str(standin_policies), "intersection",
                                                              "straight", "IL"))
    direct = evaluation.rollout("intersection", "straight", evaluation.il_act(model, "intersection"), 6, 0)
    for trained_on in ("keyboard human", "path tracker"):  # the same stand-in in both folders
        rate, interval, episodes, target, meets = row_of(markdown, "IL", "intersection", "straight", trained_on)[:5]
        assert (rate, interval) == tables.rate_cells(direct.successes, 6) and episodes == "6"
        assert (target, meets) == ((">= 0.98", "yes" if direct.success_rate >= 0.98 else "**no**")
                                   if trained_on == "keyboard human" else ("", ""))
    reached = row_of(markdown, "IL", "intersection", "keyboard human", "6")  # targets reached by goal 'all'
    assert reached[0] == "0" and reached[2] == "0"  # never left, never right
    assert row_of(markdown, "IL", "intersection", "straight", "keyboard human", "3")[0] == \
        "0.003 x 2, starting rate, then 0.001 x 1 (--restore), starting rate"  # a log without lr_half_life
    assert "| policy | scenario | goal | trained on | success rate |" in done.stdout  # the main table, printed

    # The keyboard human's success rates, as collect_data.py --driver human --evaluate gives them.
    humans = markdown.split("The simulated keyboard human (`carlo.drivers`")[1]
    for scenario in goals:
        for goal in goals[scenario]:
            rate = collection.evaluate(scenario, goal, 6, seed=0, driver="human")
            assert row_of(humans, scenario, goal)[:3] == [f"{rate:.3f}", *tables.rate_cells(round(rate * 6), 6)[1:], "6"]
    assert "People fail sometimes: in the intersection the keyboard human reaches its goal in" in humans

    # Both demonstration folders are read and split.
    for folder, driver in ((f"{standin_data}/", "keyboard human"), (f"{standin_data}/expert/", "path tracker")):
        for goal in goals["intersection"]:
            cells = row_of(markdown, folder, f"intersection_{goal}.npy", driver)
            assert cells[0] == str(DEMONSTRATIONS_PER_FILE)
    assert row_of(markdown, f"{standin_data}/", "lanechange_left.npy", "scripted driver")[0] == \
        str(DEMONSTRATIONS_PER_FILE)


@pytest.mark.slow
def test_report_intent_rules_are_intent_inference_py_s(standin_policies, standin_data, report_run, capsys):
    """The rules table over the recorded drives says what `intent_inference.py
    --demonstrations DIR --rule R` prints, for both folders and both rules; over the
    simulated drivers the default rule's row is the main intent table's."""
    import intent_inference

    out, _ = report_run
    markdown = (out / "results.md").read_text()
    for folder, driver in ((standin_data, "keyboard human"), (standin_data / "expert", "path tracker")):
        for rule in ("posterior", "loglik"):
            lines = script_lines(capsys, intent_inference.main,
                                 ["--scenario", "intersection", "--demonstrations", str(folder),
                                  "--rule", rule, "--policy-dir", str(standin_policies)])
            accuracy = float(next(line for line in lines if line.startswith("Accuracy = ")).split("= ")[1])
            knows = next(line for line in lines if line.startswith("Knows the goal"))
            label = rule + (" (default)" if rule == "posterior" else "")
            cells = row_of(markdown, f"{driver} demonstrations, {folder}/", "intersection", "keyboard human", label)
            assert float(cells[0]) == pytest.approx(accuracy, abs=5e-4)
            assert cells[2] == str(3 * DEMONSTRATIONS_PER_FILE)
            told = re.search(r": a median (\S+) m (before|past) the crossing;|: (never)", knows)
            median = "never" if told.group(3) else \
                f"{float(told.group(1)) * (-1 if told.group(2) == 'before' else 1):+.2f} m"
            assert cells[3] == median if median != "never" else cells[3].startswith("never")
            share = float(re.search(r"; (\S+) of drives know it", knows).group(1))
            assert float(cells[4]) == pytest.approx(share, abs=5e-4)
            # no ILDIST trained on the path tracker's drives: said, not measured
            cells = row_of(markdown, f"{driver} demonstrations, {folder}/", "intersection", "path tracker", label)
            assert cells[0] == "not shipped"

    for scenario, driver in (("intersection", "human"), ("lanechange", "human"), ("lanechange", "expert")):
        main = row_of(markdown, scenario, driver)
        name = {"human": "simulated keyboard human", "expert": "simulated expert"}[driver]
        trained_on = "keyboard human" if scenario == "intersection" else "scripted driver"
        default = row_of(markdown, name, scenario, trained_on, "posterior (default)")
        assert default[:3] == main[:3]  # accuracy, interval, episodes
        other = row_of(markdown, name, scenario, trained_on, "loglik")
        assert other[2] == main[2]
        assert (other[3] == "(no crossing)") == (scenario != "intersection")


def markdown_tables(markdown: str) -> list[tuple[list[str], list[list[str]]]]:
    """(columns, rows) of every table in a markdown text, the cells unescaped."""
    found, lines = [], markdown.splitlines()
    cells = lambda line: [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]  # noqa: E731
    for k, line in enumerate(lines):
        if line.startswith("|") and k + 1 < len(lines) and lines[k + 1].startswith("|---"):
            rows = []
            for row in lines[k + 2:]:
                if not row.startswith("|"):
                    break
                rows.append(cells(row))
            found.append((cells(line), rows))
    return found


@pytest.mark.slow
def test_results_json_holds_every_table_of_results_md(report_run):
    out, _ = report_run
    text = (out / "results.json").read_text()
    results = json.loads(text)
    assert text == json.dumps(results, indent=1, sort_keys=True, ensure_ascii=False) + "\n"
    tables_md = markdown_tables((out / "results.md").read_text())
    assert len(tables_md) >= 10
    for columns, rows in tables_md:
        def holds(section):  # the table's rows, in order, one after another in the section
            projected = [[row[c] for c in columns] for row in section if all(c in row for c in columns)]
            return any(projected[k:k + len(rows)] == rows for k in range(len(projected) - len(rows) + 1))

        matches = [name for name, section in results.items() if holds(section)]
        assert matches, f"no section of results.json holds the table {columns}"
    for name in ("policies", "held_out", "targets_reached", "training", "experts", "humans", "summary",
                 "demonstrations", "intent", "intent_confusion", "rules_simulated", "rules_recorded",
                 "rules_confusion", "assistance", "human_rates", "run"):
        assert results[name], name
    run = results["run"][0]
    assert results["run"] == [{"command": f"python report.py --quick --episodes 6 --policy-dir "
                                          f"{run['policy dir']} --data-dir {run['data dir']} "
                                          f"--bench-dir {run['bench dir']}",
                               "bench dir": run["bench dir"], "data dir": run["data dir"], "episodes": "6",
                               "held-out seeds from": "1000000",
                               "policy dir": run["policy dir"], "quick": "yes", "seed": "0"}]
    sentence = "".join(re.findall(r"People fail sometimes.*", (out / "results.md").read_text()))
    for row in results["human_rates"]:
        assert f"{row['success rate']} ({row['goal']})" in sentence


@pytest.mark.slow
def test_report_is_the_same_to_the_byte(standin_policies, standin_data, report_run, tmp_path):
    """The same command in a fresh process gives the same files: nothing that this process
    has cached (traced functions, generators, fonts) makes the two agree."""
    out, _ = report_run
    again = run_report(tmp_path / "again", standin_policies, standin_data)
    assert again.returncode == 0, again.stderr
    assert (tmp_path / "again" / "results.md").read_text() == (out / "results.md").read_text()
    for path in out.iterdir():
        assert (tmp_path / "again" / path.name).read_bytes() == path.read_bytes(), path.name
