"""What the scripts tell a student: what a training run replaced, how many episodes
--visualize runs, summary lines whose terms are defined in words, --goal helps that list
each scenario's goals, handout parts that match the README's table, errors that name the
command to run, and a .gitignore that covers what the README's commands create. In-process
where possible (TensorFlow loads once)."""
import os
import re
import runpy
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT
from utils import goals

SCRIPTS = ("train_il.py", "train_ildist.py", "train_coil.py", "test_il.py", "test_ildist.py",
           "test_coil.py", "intent_inference.py", "shared_autonomy.py")
EVERY_GOAL = "intersection: left, straight, right, all; lanechange: left, right, all; " \
             "circularroad: inner, outer, all"


def words(text: str) -> str:
    """`text` with argparse's line wrapping undone."""
    return " ".join(text.split())


def script_help(capsys, main, argv=()) -> str:
    with pytest.raises(SystemExit):
        main([*argv, "--help"])
    return words(capsys.readouterr().out)


def run_test_script(capsys, monkeypatch, script: str, *argv) -> tuple[int, list]:
    """Run a test script's __main__ block in this process: (exit status, stdout lines)."""
    monkeypatch.setattr(sys, "argv", [script, *argv])
    with pytest.raises(SystemExit) as exit_:
        runpy.run_path(os.path.join(ROOT, script), run_name="__main__")
        raise SystemExit(0)
    return exit_.value.code, capsys.readouterr().out.splitlines()


# ---- training: which file a run wrote ----------------------------------------------------
def test_a_train_script_says_last_which_file_it_wrote_or_replaced(tmp_path, capsys):
    import keras

    import train_il

    argv = ["--scenario", "lanechange", "--goal", "left", "--epochs", "1",
            "--policy-dir", str(tmp_path)]
    path = tmp_path / "lanechange_left_IL.keras"
    for extra, last in (([], f"wrote a new policy file: {path}"),
                        ([], f"replaced {path}, the policy that was there"),
                        (["--restore"], f"replaced {path} with the policy continued from it "
                                        "(--restore)")):
        train_il.main(argv + extra)
        keras.backend.clear_session()
        lines = capsys.readouterr().out.splitlines()
        assert lines[-1] == last
        assert re.fullmatch(rf"saved {re.escape(str(path))} after epoch \d: loss \S+, [\d.]+ s of "
                            r"training", lines[-2]), lines  # the line before stays as it was


def test_replacing_a_shipped_policy_says_how_to_get_it_back():
    from hri.policy_files import written_line

    shipped = os.path.join(ROOT, "policies", "intersection_left_IL.keras")
    assert written_line(shipped, existed=True) == (
        f"replaced {shipped}, the policy that was there (`git checkout policies/` brings back "
        "the shipped one; --policy-dir DIR keeps it)")
    assert written_line(os.path.join(ROOT, "policies", "human", "x.keras"), True).endswith(
        "--policy-dir DIR keeps it)")
    assert written_line(shipped, existed=False) == f"wrote a new policy file: {shipped}"


def test_the_readme_says_before_the_first_training_command_what_it_replaces():
    with open(os.path.join(ROOT, "README.md"), encoding="utf-8") as file:
        readme = file.read()
    section = readme.split("## The assignment's commands", 1)[1].split("\n## ", 1)[0]
    before_table = words(section.split("| problem |", 1)[0])
    first_command = re.search(r"`(python train_\w+\.py [^`]*)`", section.split("| problem |", 1)[1])
    assert first_command.group(1) == "python train_il.py --scenario intersection --goal left"
    assert "Training replaces the shipped policy of that name**: the first command below " \
           "writes over `policies/intersection_left_IL.keras`" in before_table
    assert "`--policy-dir DIR` keeps the shipped ones" in before_table
    assert "`git checkout policies/` brings them back" in before_table


# ---- the test scripts: --visualize, and what a summary line means ------------------------
@pytest.mark.parametrize("script", ["test_il.py", "test_ildist.py", "test_coil.py"])
def test_visualize_says_how_many_episodes_it_runs_and_why(script, capsys, monkeypatch, tmp_path):
    import carlo.rendering

    monkeypatch.setattr(carlo.rendering, "display_available", lambda: False)
    goal = ["--goal", "left"]
    # the line comes before the policy is loaded: a missing one (exit 2) does not hide it
    status, lines = run_test_script(capsys, monkeypatch, script, "--scenario", "intersection",
                                    *goal, "--visualize", "--policy-dir", str(tmp_path))
    assert status == 2
    assert lines == ["--visualize: showing 10 episodes at twice real time (the course's "
                     "--visualize default; --episodes N shows N, and without --visualize the "
                     "score is over 100)"]
    status, lines = run_test_script(capsys, monkeypatch, script, "--scenario", "intersection",
                                    *goal, "--visualize", "--episodes", "3", "--policy-dir",
                                    str(tmp_path))
    assert lines == ["--visualize: showing 3 episodes at twice real time (--episodes 3)"]


def test_test_coil_with_a_window_says_which_arrow_commands_which_goal(capsys, monkeypatch, tmp_path):
    import carlo.rendering

    monkeypatch.setattr(carlo.rendering, "display_available", lambda: True)
    _, lines = run_test_script(capsys, monkeypatch, "test_coil.py", "--scenario", "intersection",
                               "--visualize", "--policy-dir", str(tmp_path))
    assert lines[1] == ("In the window the arrow keys pick the command (Left: left, Up: "
                        "straight, Right/Down: right); q quits.")


def test_the_interval_line_says_what_it_is_and_what_a_success_is():
    from hri.evaluation import RolloutResult, summary_lines

    def result(scenario, goal):
        n = 100
        return RolloutResult(scenario, goal, np.arange(n), np.arange(n) < 97, np.zeros(n, int),
                             np.zeros(n, bool), np.full(n, 80))

    lines = summary_lines(result("intersection", "left"))
    assert lines[0] == "Success Rate = 0.97"
    assert lines[1] == ("95% Wilson interval [0.915, 0.990] over 100 episodes (seeds 0..99): the "
                        "policy's success rate lies in it with 95% confidence; a success reaches "
                        "the goal's target within 200 steps (20 s) without a collision")
    assert summary_lines(result("intersection", "all"))[1].endswith(
        "a success reaches any target within 200 steps (20 s) without a collision")
    assert summary_lines(result("circularroad", "inner"))[1].endswith(
        "a success ends the 200 steps in the goal lane without a collision")
    assert summary_lines(result("intersection", "left"), terms=False)[1] == \
        "95% Wilson interval [0.915, 0.990] over 100 episodes (seeds 0..99)"


# ---- intent inference: the distance before the crossing, in words ------------------------
def test_the_knowing_line_says_the_distance_before_the_crossing_in_words():
    from hri.intent import knowing_line

    head = "Knows the goal (the running prediction is the drive's goal from there on): "
    assert knowing_line([-6.53, -8.0, -2.0, -7.0, np.nan]) == (
        head + "a median 6.53 m before the crossing; 0.6 of drives know it 5 m or more before "
               "the crossing; 1 never")
    assert knowing_line([1.5, 0.5, -1.0]).startswith(head + "a median 0.50 m past the crossing;")
    assert knowing_line([np.nan, np.nan, -6.0]).startswith(
        head + "never, for most drives (their running prediction does not settle on their goal);")
    assert "y - iy" not in knowing_line([-1.0])


def test_headless_intent_inference_defines_its_terms(capsys):
    import intent_inference
    from hri.intent import score_text

    assert intent_inference.main(["--scenario", "intersection", "--driver", "human",
                                  "--episodes", "6"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == ("Intent inference, intersection, human driver, 6 episodes (seeds 0..5): "
                        "each goal g's score sums P(g | o, a), the probability of goal g given "
                        "the step's observation o and action a, over the steps approaching the "
                        "intersection; the overall prediction is the goal with the highest score")
    assert lines[1].startswith("Confusion (rows: the driver's goal, columns: the overall "
                               "prediction") and lines[1].endswith(
        "; Accuracy is the share of drives on the diagonal)")
    assert re.fullmatch(r"Accuracy = [0-9.]+", lines[-2])
    assert re.fullmatch(r"Knows the goal \(the running prediction is the drive's goal from there "
                        r"on\): (a median [0-9.]+ m (before|past) the crossing|never, .*); [0-9.]+ "
                        r"of drives know it 5 m or more before the crossing; \d+ never", lines[-1])
    assert not any("y - iy" in line for line in lines)
    assert score_text("lanechange", "loglik") == (
        "each goal g's score sums log P(a | o, g), the log-likelihood of the step's action a "
        "under goal g's policy at observation o, over every step; the overall prediction is the "
        "goal with the highest score")


def test_missing_drives_name_play_record_beside_collect_data(tmp_path):
    from hri import intent

    with pytest.raises(FileNotFoundError) as error:
        intent.read_demonstrations("intersection", str(tmp_path))
    message = str(error.value)
    assert f"`python play.py --scenario intersection --record {tmp_path}`" in message
    assert f"`python collect_data.py --scenario intersection --goal <goal> --out {tmp_path}`" in message


# ---- shared autonomy: who drove alone, and what the numbers are --------------------------
@pytest.mark.parametrize("driver", ["expert", "human"])
def test_shared_autonomy_names_its_driver_and_defines_its_terms(driver, capsys):
    import shared_autonomy

    assert shared_autonomy.main(["--scenario", "lanechange", "--driver", driver,
                                 "--episodes", "3"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[1] == (f"Shared autonomy, lanechange, {driver} driver, 3 episodes (seeds 0..2), "
                        "each alone and assisted; a success reaches the goal's target within 200 "
                        "steps (20 s) without a collision")
    assert re.fullmatch(rf"Success Rate \({driver} alone\) = [0-9.]+", lines[2])
    assert re.fullmatch(r"Success Rate \(with assistance\) = [0-9.]+", lines[3])
    assert re.fullmatch(r"Episodes the assistance saved: \d+; episodes it lost: \d+ \(saved: "
                        r"failed alone, succeeded assisted; lost: the other way round\)", lines[4])
    for line, label in zip(lines[5:7], ("alone   ", "assisted")):
        assert line.startswith(f"  {label}: collisions ") and \
            ", distance from the goal lane's centre: mean " in line
    assert re.fullmatch(r"  robot: mean \|steering\| [0-9.]+, at its 0.05 limit in \d+% of steps; "
                        r"P_g of the driver's goal \(the probability the robot gives it\), mean "
                        r"[0-9.]+", lines[7])
    if driver == "expert":
        assert not any("human alone" in line for line in lines)


# ---- collect_data.py ----------------------------------------------------------------------
def test_collect_data_says_what_its_rate_and_its_drops_are(capsys, tmp_path):
    import collect_data

    collect_data.main(["--scenario", "lanechange", "--goal", "left", "--episodes", "2",
                       "--evaluate", "--driver", "human"])
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == ("Success Rate: the share of 2 episodes (seeds 0..1) that end in success "
                        "with the simulated keyboard human at the wheel: the goal reached "
                        "(circularroad: the goal lane at the end) without a collision within 200 "
                        "steps")
    assert re.fullmatch(r"Success Rate = [0-9.]+", lines[1])
    collect_data.main(["--scenario", "lanechange", "--goal", "left", "--episodes", "2",
                       "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert re.search(r"; dropped \d+ failed episodes? \(a collision, or no success in time\) of "
                     r"the \d+ seeds tried$", out, re.M), out


# ---- --help -------------------------------------------------------------------------------
def test_each_goal_help_lists_each_scenarios_goals(capsys):
    import collect_data
    import intent_inference
    import play
    import shared_autonomy
    import train_il
    from hri.evaluation import evaluation_parser

    without_all = EVERY_GOAL.replace(", all", "")
    helps = {
        "play.py": (script_help(capsys, play.parse_args), EVERY_GOAL),
        "train_il.py": (script_help(capsys, train_il.main), EVERY_GOAL),
        "test_*.py": (words(evaluation_parser("x").format_help()), EVERY_GOAL),
        "collect_data.py": (script_help(capsys, collect_data.parse_args), without_all),
        "intent_inference.py": (script_help(capsys, intent_inference.parse_args), without_all),
        "shared_autonomy.py": (script_help(capsys, shared_autonomy.parse_args),
                               "lanechange: left, right; circularroad: inner, outer"),
    }
    for script, (text, listed) in helps.items():
        assert "--goal GOAL " in text, script
        assert listed in text, (script, text)
        assert "{inner,left" not in text, script


def readme_parts() -> dict:
    """{script: the handout parts of the README's rows that name it}."""
    with open(os.path.join(ROOT, "docs", "templates", "README.md"), encoding="utf-8") as file:
        rows = [line for line in file if re.match(r"\| \d\(", line)]
    parts = {}
    for row in rows:
        label = re.match(r"\| ([^ ]+) ", row).group(1)
        for script in set(re.findall(r"python (\w+\.py)", row)):
            parts.setdefault(script, set()).add(label)
    return parts


def test_the_scripts_name_the_handout_parts_the_readme_gives_them(capsys):
    """Each assignment script's docstring and --help name the parts of the README's rows
    that run it (a row's label, e.g. 2(ii)-(iv); train_dagger.py's row is beyond the
    handout)."""
    import shared_autonomy

    parts = readme_parts()
    assert set(parts) == set(SCRIPTS), parts
    for script in SCRIPTS:
        with open(os.path.join(ROOT, script), encoding="utf-8") as file:
            first = file.readline()
        named = set(re.findall(r"\d\([ivx]+\)(?:-\([ivx]+\))?", first))
        assert named == parts[script], (script, first, parts[script])
    description = shared_autonomy.__doc__.splitlines()[0]
    assert description in script_help(capsys, shared_autonomy.parse_args)


# ---- .gitignore -----------------------------------------------------------------------------
def test_gitignore_covers_the_folders_the_readme_commands_create():
    if not os.path.exists(os.path.join(ROOT, ".git")):
        pytest.skip("not a git checkout")
    with open(os.path.join(ROOT, "README.md"), encoding="utf-8") as file:
        readme = file.read()
    folders = set(re.findall(r"--(?:record|out|out-dir|policy-dir|data-dir)\s+([\w./-]+)", readme))
    folders |= {".venv", "out", "reproduced"}  # the set-up's, the pictures', reproduce.sh's
    for folder in sorted(folders):
        folder = folder.rstrip("/")
        if folder.isupper():  # a placeholder, DIR
            continue
        tracked = subprocess.run(["git", "ls-files", folder], cwd=ROOT, capture_output=True,
                                 text=True, check=True).stdout
        if tracked:  # shipped (data/human, policies): not to be ignored
            continue
        ignored = subprocess.run(["git", "check-ignore", "-q", f"{folder}/new-file"], cwd=ROOT)
        assert ignored.returncode == 0, f"{folder}/ is not in .gitignore"


# ---- hints: every command one names is one its script takes ------------------------------
def named_commands(message: str) -> list[list[str]]:
    """The `python SCRIPT ...` commands in a message's backticks, each as argv."""
    return [command.split()[1:] for command in re.findall(r"`(python [^`]+)`", message)]


def parsed(argv: list[str]):
    """`python SCRIPT ARGS` parsed by SCRIPT's own argparse (an argparse error fails)."""
    script, args = argv[0], argv[1:]
    if script.startswith("train_"):
        from hri import train_args

        kind = {"train_il.py": "IL", "train_ildist.py": "ILDIST", "train_coil.py": "CoIL"}[script]
        return train_args.parse_args(kind, "a train script", 1, 1e-3, 1, argv=args, min_std=0.01 if kind == "ILDIST" else None)
    namespace = runpy.run_path(os.path.join(ROOT, script), run_name="hint")
    if "parse_args" in namespace:
        return namespace["parse_args"](args)
    return namespace["parse_test_args"](namespace["evaluation_parser"](""), args) \
        if "parse_test_args" in namespace else pytest.fail(f"{script}: no parser found")


@pytest.mark.parametrize("scenario", ["lanechange", "circularroad"])
def test_the_missing_models_of_the_human_name_commands_that_train_on_its_driving(scenario, tmp_path):
    """A model of the simulated human is trained on its recorded drives, not the expert's."""
    from conftest import run_main

    folder = tmp_path / "human"
    result = run_main("shared_autonomy.py", "--scenario", scenario, "--driver", "human",
                      "--policy-dir", folder)
    assert result.returncode == 2
    message = result.stderr.strip()
    assert len(message.splitlines()) == 1 and f"no model of the human at {folder}" in message
    commands = named_commands(message)
    assert [argv[0] for argv in commands] == ["shared_autonomy.py"] + ["train_ildist.py"] * len(goals[scenario])
    recorded = parsed(commands[0]).record
    for argv in commands[1:]:
        args = parsed(argv)
        assert (args.data_dir, args.policy_dir) == (recorded, str(folder)), " ".join(argv)
    assert sorted(parsed(argv).goal for argv in commands[1:]) == sorted(goals[scenario])


@pytest.mark.parametrize("scenario", sorted(goals))
def test_play_without_a_display_names_a_command_that_runs_headless(scenario, capsys, monkeypatch):
    import carlo.rendering
    import play

    monkeypatch.setattr(carlo.rendering, "display_available", lambda: False)
    assert play.main(["--scenario", scenario]) == 2
    message = capsys.readouterr().err.strip()
    assert "render_mode" not in message  # no command takes it
    commands = named_commands(message)
    assert commands, message
    for argv in commands:
        args = parsed(argv)
        assert args.visualize and args.scenario == scenario  # headless, --visualize writes a GIF
