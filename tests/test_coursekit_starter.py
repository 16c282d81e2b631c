"""The student's starter (`python -m coursekit starter`), the markers it is made from, the
one line a script says at a part not yet written, and `python -m coursekit submit`.

One starter is built per module (into tmp_path) and every test reads it; the scripts run
in this process (conftest.run_main), so TensorFlow loads once.
"""
import os
import re
import runpy
import zipfile

import pytest

from conftest import ROOT, SHIPPED_POLICIES, run_main
from coursekit.markers import (FRAME_END, FRAME_START, MarkerError, find_regions, marker_lines,
                               starter_text, unwritten_parts)
from coursekit.starter import COPIED, StarterError, make_starter
from hri.errors import UNFILLED_PART_CODE, reported
from hri.parts import ASSIGNMENT_FILES, PARTS, select_parts, unfilled_message, unfilled_part

# What a starter holds at its top, on purpose a copy of coursekit.starter's list: a path
# added there must be added here, after asking whether a student should have it.
STARTER_TOP = {".gitignore", "README.md", "carlo", "hri", "data", "coursekit", "utils.py",
               "play.py", "collect_data.py", "test_il.py", "test_ildist.py", "test_coil.py",
               "train_dagger.py", "requirements.txt", *ASSIGNMENT_FILES}


def read(*path):
    with open(os.path.join(*path), encoding="utf-8") as file:
        return file.read()


@pytest.fixture(scope="module")
def starter(tmp_path_factory):
    """The starter, written by the command line into an existing empty folder."""
    out = tmp_path_factory.mktemp("kit") / "starter"
    out.mkdir()
    ran = run_main("-m", "coursekit", "starter", out)
    assert ran.returncode == 0, ran.stderr
    assert f"wrote the starter to {out}" in ran.stdout
    return str(out)


@pytest.fixture(scope="module")
def loss_blank(tmp_path_factory):
    """A starter with only the Gaussian policy's loss blank, as the grader makes one."""
    return make_starter(str(tmp_path_factory.mktemp("kit") / "loss_blank"), blank={"ildist_loss"})


def last_line(text: str) -> str:
    return text.strip().splitlines()[-1] if text.strip() else ""


# ---- what the starter holds ------------------------------------------------------------
def test_the_starter_holds_no_line_of_any_solution_part(starter):
    """No file of the starter holds a line of a marked region that its counterpart in the
    solution holds only inside a region (for an assignment file: outside every region)."""
    def lines_of(text):
        return {line.strip() for line in text.splitlines() if line.strip()}

    part_lines, outside = set(), {}
    for file in ASSIGNMENT_FILES:
        solution = read(ROOT, file)
        regions = find_regions(solution, file)
        inside = {number for r in regions for number in range(r.begin, r.end + 1)}
        outside[file] = lines_of("\n".join(line for number, line in enumerate(
            solution.splitlines(), start=1) if number not in inside))
        part_lines |= lines_of("\n".join(line for r in regions for line in r.lines))
    checked = 0
    for folder, _, names in os.walk(starter):
        for name in (n for n in names if n.endswith(".py")):
            relative = os.path.relpath(os.path.join(folder, name), starter)
            text = read(folder, name)
            counterpart = outside.get(relative) or lines_of(read(ROOT, relative))
            leaked = part_lines & lines_of(text) - counterpart
            assert not leaked, (relative, sorted(leaked))
            assert not marker_lines(text, relative), relative
            checked += 1
    assert checked > 50 and part_lines


def test_every_part_is_the_course_s_frame_and_a_raise_in_its_function(starter):
    for file in ASSIGNMENT_FILES:
        text = read(starter, file)
        expected = [(part, function) for part in PARTS if part.file == file
                    for function in part.functions]
        assert sorted(unwritten_parts(text, file), key=str) == sorted(expected, key=str)
        assert text.count(FRAME_START) == text.count(FRAME_END) == len(expected)


def test_the_starter_ships_what_a_student_runs_and_nothing_of_the_grader_s(starter):
    assert set(os.listdir(starter)) == STARTER_TOP
    kit = os.listdir(os.path.join(starter, "coursekit"))
    assert "grader" not in kit and "hidden" not in kit
    assert "__main__.py" in kit and "submit.py" in kit
    readme = read(starter, "README.md")
    for part in PARTS:
        assert f"| `{part.id}` | {part.number} | `{part.file}` |" in readme
    assert "python -m coursekit check" in readme and "python -m coursekit submit" in readme


def test_the_readme_says_which_policies_problem_4_needs_first(starter):
    """Intent inference (intersection) and shared autonomy (lanechange) read every goal's
    ILDIST policy: the README names each one's train command before the scripts' options."""
    from hri.policy_files import train_command
    from utils import goals

    readme = read(starter, "README.md")
    first = readme[readme.index("train those first"):readme.index("Every script takes")]
    for scenario in ("intersection", "lanechange"):
        for goal in goals[scenario]:
            assert train_command(scenario, goal, "ILDIST") in first, (scenario, goal)
    assert first.index("intersection --goal") < first.index("lanechange --goal")


# Problem 4(i) asks for P(g | o, a) in terms of P(a | o, g); 4(v) why the robot's action is
# limited. The starter's text outside the blanks states neither.
ANSWERS_OF_4 = (re.compile(r"P\(g \| o, a\)\s*="), re.compile(r"sum_g'"),
                re.compile(r"human stays in charge"))


def test_the_starter_states_no_answer_the_handout_asks_for(starter):
    for file in ("intent_inference.py", "shared_autonomy.py"):
        text = read(starter, file)
        for answer in ANSWERS_OF_4:
            assert not answer.search(text), (file, answer.pattern)


def test_each_assignment_file_imports_and_its_parts_say_which_they_are(starter):
    """Each file loads as a module (not __main__); calling a part raises the
    NotImplementedError that hri.parts recognizes as that part."""
    for file in ASSIGNMENT_FILES:
        functions = runpy.run_path(os.path.join(starter, file), run_name="starter_part")
        for part in (p for p in PARTS if p.file == file):
            for name in part.functions:
                with pytest.raises(NotImplementedError) as raised:
                    functions[name](*[None] * functions[name].__code__.co_argcount)
                assert unfilled_part(raised.value) == (part, name)


def test_a_part_is_chosen_by_its_id_its_problem_or_its_file():
    assert [p.id for p in select_parts("il_loss")] == ["il_loss"]
    assert [p.id for p in select_parts("2(ii)")] == ["il_model", "il_loss", "il_step"]
    assert [p.id for p in select_parts("shared_autonomy.py")] == ["sa_posterior", "sa_robot_action"]
    with pytest.raises(ValueError, match=r"unknown part 'loss': give a part id \(il_model, "):
        select_parts("loss")


# ---- a script that needs a part stops with one line -----------------------------------
def test_a_script_that_needs_an_unwritten_part_says_which_in_one_line(starter, tmp_path):
    ran = run_main(os.path.join(starter, "train_il.py"), "--scenario", "lanechange", "--goal",
                   "left", "--policy-dir", tmp_path, cwd=starter)
    assert ran.returncode == UNFILLED_PART_CODE == 3
    assert ran.stderr.strip() == (
        'train_il.py: error: Problem 2(ii) is not filled in yet: build_model in train_il.py '
        '(part il_model: write it in the frame "Your code starts here")')
    assert not os.listdir(tmp_path)


def test_a_part_reached_inside_tensorflow_s_compiled_epoch_is_named_too(loss_blank, tmp_path):
    """The loss runs inside fit's tf.function, where TensorFlow re-raises the error as a new
    one: the line still names the part, on a line of its own after the progress bar."""
    ran = run_main(os.path.join(loss_blank, "train_ildist.py"), "--scenario", "lanechange",
                   "--goal", "left", "--epochs", "1", "--policy-dir", tmp_path, cwd=loss_blank)
    assert ran.returncode == 3, ran.stderr
    assert last_line(ran.stderr) == (
        'train_ildist.py: error: Problem 2(viii) is not filled in yet: loss_fn in '
        'train_ildist.py (part ildist_loss: write it in the frame "Your code starts here")')
    assert "Traceback" not in ran.stderr
    assert not os.listdir(tmp_path)


def test_a_not_implemented_error_of_another_origin_goes_on_as_it_is():
    """Only the starter's message, raised in the part's own function of its own file, is a
    part's: the same message elsewhere, or another message there, is not."""
    part = PARTS[0]
    message = unfilled_message(part, "build_model")

    def raised(source: str, filename: str) -> BaseException:
        scope = {}
        exec(compile(source, filename, "exec"), scope)
        with pytest.raises(NotImplementedError) as caught:
            scope["build_model"]()
        return caught.value

    body = f"def build_model():\n    raise NotImplementedError({message!r})\n"
    assert unfilled_part(raised(body, os.path.join("anywhere", part.file))) == (part, "build_model")
    assert unfilled_part(raised(body, "utils.py")) is None
    assert unfilled_part(raised("def build_model():\n    raise NotImplementedError('todo')\n",
                                part.file)) is None
    with pytest.raises(NotImplementedError, match="not the starter's"):
        with reported():
            raise NotImplementedError("not the starter's")


def test_the_scripts_that_need_no_part_run_in_the_starter(starter, tmp_path):
    assert run_main(os.path.join(starter, "play.py"), "--help", cwd=starter).returncode == 0
    collected = run_main(os.path.join(starter, "collect_data.py"), "--scenario", "lanechange",
                         "--goal", "left", "--episodes", "2", "--out", tmp_path, cwd=starter)
    assert collected.returncode == 0, collected.stderr
    assert os.listdir(tmp_path) == ["lanechange_left.npy"]
    tested = run_main(os.path.join(starter, "test_il.py"), "--scenario", "intersection", "--goal",
                      "left", "--episodes", "2", "--policy-dir", SHIPPED_POLICIES, cwd=starter)
    assert tested.returncode == 0, tested.stderr
    assert tested.stdout.startswith("Success Rate = ")


# ---- markers the starter refuses -------------------------------------------------------
GOOD = '''def build_model(x_train, scenario, name):
    """The network."""
    import keras

    # BEGIN SOLUTION 2(ii) il_model
    return keras.Model()
    # END SOLUTION


def loss_fn(y_true, y_pred):
    # BEGIN SOLUTION 2(ii) il_loss
    return 0.0
    # END SOLUTION


def train_step(model, optimizer, loss_fn, inputs, targets):
    # BEGIN SOLUTION 2(ii) il_step
    return 0.0
    # END SOLUTION
'''


def test_a_well_marked_file_becomes_its_frames():
    text = starter_text(GOOD, "train_il.py")
    assert "keras.Model()" not in text and "BEGIN SOLUTION" not in text
    assert f"    {FRAME_START}\n    raise NotImplementedError(\"Problem 2(ii): write build_model" in text
    kept = starter_text(GOOD, "train_il.py", blank={"il_loss"})
    assert "keras.Model()" in kept and "SOLUTION" not in kept


SECOND_LOSS_REGION = "    # BEGIN SOLUTION 2(ii) il_loss\n    pass\n    # END SOLUTION\n"


@pytest.mark.parametrize("old, new, message", [
    ("    # END SOLUTION\n\n\ndef loss_fn", "\n\ndef loss_fn",
     "train_il.py:10: BEGIN SOLUTION inside the region opened at line 5"),
    ("    # BEGIN SOLUTION 2(ii) il_loss\n", "", "train_il.py:12: END SOLUTION without a BEGIN"),
    ("il_step\n    return 0.0\n    # END SOLUTION\n", "il_step\n    return 0.0\n",
     "train_il.py:17: BEGIN SOLUTION without an END SOLUTION"),
    ("2(ii) il_loss", "2(ii) il_los", "train_il.py:11: unknown part 'il_los'"),
    ("2(ii) il_loss", "2(vi) il_loss", "train_il.py:11: part il_loss is Problem 2(ii), not 2(vi)"),
    ("2(ii) il_loss", "4(ii) intent_posterior",
     "train_il.py:11: part intent_posterior belongs in intent_inference.py, not train_il.py"),
    ("# BEGIN SOLUTION 2(ii) il_loss", "# BEGIN SOLUTION il_loss",
     "train_il.py:11: a malformed marker '# BEGIN SOLUTION il_loss'"),
    ("    # END SOLUTION\n\n\ndef train_step",
     "    # END SOLUTION\n" + SECOND_LOSS_REGION + "\n\ndef train_step",
     "train_il.py:14: a second region of il_loss in loss_fn (the first begins at line 11)"),
    ("2(ii) il_step", "2(ii) il_loss",
     "train_il.py:17: the region of il_loss is in train_step; il_loss is loss_fn"),
    ("def train_step", SECOND_LOSS_REGION.replace("    ", "") + "\n\ndef train_step",
     "train_il.py:16: the region of il_loss must lie inside one function"),
])
def test_a_bad_marker_is_refused_with_its_file_and_line(old, new, message):
    assert old in GOOD
    with pytest.raises(MarkerError, match="^" + re.escape(message)):
        starter_text(GOOD.replace(old, new, 1), "train_il.py")


def test_a_part_without_its_region_is_refused():
    step = "    # BEGIN SOLUTION 2(ii) il_step\n    return 0.0\n    # END SOLUTION\n"
    without = GOOD.replace(step, "    return 0.0\n")
    assert without != GOOD
    with pytest.raises(MarkerError, match="^train_il.py: no region of il_step in train_step"):
        starter_text(without, "train_il.py")


def test_the_command_refuses_a_bad_marker_and_a_folder_in_use_in_one_line(tmp_path):
    root = tmp_path / "solution"
    root.mkdir()
    for name in COPIED:  # the solution, its bulk by links
        (root / name).symlink_to(os.path.join(ROOT, name))
    for name in ASSIGNMENT_FILES:
        (root / name).write_text(read(ROOT, name))
    broken = read(ROOT, "shared_autonomy.py").replace("    # END SOLUTION\n", "", 1)
    (root / "shared_autonomy.py").write_text(broken)
    out = tmp_path / "out"
    ran = run_main("-m", "coursekit", "starter", out, "--root", root)
    assert ran.returncode == 2
    assert len(ran.stderr.splitlines()) == 1
    assert ran.stderr.startswith("python -m coursekit starter: error: shared_autonomy.py:")
    assert "BEGIN SOLUTION inside the region opened at line" in ran.stderr
    assert sorted(os.listdir(tmp_path)) == ["solution"]  # no OUT, no half-built folder

    used = tmp_path / "used"
    used.mkdir()
    (used / "mine.txt").write_text("a student's work")
    ran = run_main("-m", "coursekit", "starter", used)
    assert ran.returncode == 2
    assert ran.stderr.strip() == (f"python -m coursekit starter: error: {used} exists and is "
                                  "not an empty folder: give a new one")
    assert os.listdir(used) == ["mine.txt"]
    with pytest.raises(StarterError, match="unknown parts il_los"):
        make_starter(str(tmp_path / "other"), blank={"il_los"})


def test_the_kit_says_in_one_line_that_a_command_is_not_in_this_copy(capsys):
    # A copy of the dispatcher of its own: importing coursekit.__main__ would make
    # `python -m coursekit` in run_main warn that it is imported already.
    kit = runpy.run_path(os.path.join(ROOT, "coursekit", "__main__.py"), run_name="dispatcher")
    kit_main = kit["main"]
    kit["COMMANDS"]["autograder"] = ("coursekit.no_such_module", "absent")
    assert kit_main(["autograder", "out.zip"]) == 2
    assert capsys.readouterr().err == ("python -m coursekit: error: the command 'autograder' is "
                                       "not in this copy of the kit: coursekit/no_such_module.py "
                                       "is missing\n")
    # As in a starter, which has no coursekit/grader/: the command's package is missing.
    kit["COMMANDS"]["grade-all"] = ("coursekit.no_such_package.grade_all", "absent")
    assert kit_main(["grade-all", "x"]) == 2
    assert capsys.readouterr().err == ("python -m coursekit: error: the command 'grade-all' is "
                                       "not in this copy of the kit: "
                                       "coursekit/no_such_package/grade_all.py is missing\n")
    assert kit_main(["nonsense"]) == 2
    assert kit_main([]) == 2


# ---- submit -----------------------------------------------------------------------------
def test_submit_zips_the_five_files_and_the_policies(starter, tmp_path):
    work = tmp_path / "work"
    work.mkdir()
    for name in ASSIGNMENT_FILES:
        (work / name).write_text(read(starter, name))
    (work / "utils.py").write_text("# not part of a submission\n")
    ran = run_main("-m", "coursekit", "submit", "--root", work)
    assert ran.returncode == 0  # the zip is written; what it lacks is a warning
    assert zipfile.ZipFile(work / "submission.zip").namelist() == list(ASSIGNMENT_FILES)
    assert "warning: no policies in policies/" in ran.stderr
    assert f"note: {len(PARTS)} parts still raise the starter's NotImplementedError" in ran.stderr

    (work / "policies" / "expert").mkdir(parents=True)
    (work / "policies" / "intersection_left_IL.keras").write_bytes(b"weights")
    (work / "policies" / "expert" / "intersection_left_IL.csv").write_text("epoch,loss\n")
    (work / "policies" / ".intersection_left_IL.keras.tmp").write_bytes(b"unfinished")
    ran = run_main("-m", "coursekit", "submit", "--root", work)
    assert ran.returncode == 0, ran.stderr
    with zipfile.ZipFile(work / "submission.zip") as archive:
        names = archive.namelist()
        assert archive.read("policies/intersection_left_IL.keras") == b"weights"
    assert names == [*ASSIGNMENT_FILES, "policies/intersection_left_IL.keras",
                     "policies/expert/intersection_left_IL.csv"]
    assert "and policies/ (2 files)" in ran.stdout

    (work / "train_coil.py").unlink()
    ran = run_main("-m", "coursekit", "submit", "--root", work)
    assert ran.returncode == 0
    assert "warning: train_coil.py is missing" in ran.stderr
    assert "train_coil.py" not in zipfile.ZipFile(work / "submission.zip").namelist()
    left = set(ASSIGNMENT_FILES) - {"train_coil.py"} | {"utils.py", "policies", "submission.zip"}
    assert set(os.listdir(work)) == left  # no unfinished zip beside it

    empty = tmp_path / "empty"
    empty.mkdir()
    ran = run_main("-m", "coursekit", "submit", "--root", empty)
    assert ran.returncode == 2 and "nothing to submit" in ran.stderr
    assert not os.listdir(empty)
