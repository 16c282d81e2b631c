"""coursekit grade-all: a class graded in one command, each submission in a process of its own.

The real grades run two quick parts (--parts), so a class of three takes seconds; the
failures (a grader that crashes, hangs or writes no valid results) come from a fake grade
command, since no submission can make the real one fail.
"""
from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import sys
import threading
import time

import pytest

from coursekit.grader import grade_all
from coursekit.__main__ import main as kit_main
from coursekit.grade import ROOT
from coursekit.starter import make_starter
from coursekit.submit import submission_files, write_submission
from hri.parts import ASSIGNMENT_FILES

pytestmark = pytest.mark.xdist_group("coursekit_grade_all")  # the class is graded once
PARTS = "intent_posterior,sa_posterior"  # 11 and 4 points, a few seconds a grade
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def read_grades(out) -> list[dict]:
    with open(os.path.join(out, "grades.csv"), newline="", encoding="utf-8") as file:
        return list(csv.DictReader(file))


def mtimes(out, students) -> dict:
    return {student: os.stat(os.path.join(out, student, "results.json")).st_mtime_ns
            for student in students}


@pytest.fixture(scope="module")
def klass(tmp_path_factory):
    """A class of three: alice's folder holds the solution's five files, bob.zip the
    starter, carol.zip is not a zip at all. Graded once here, for real."""
    base = tmp_path_factory.mktemp("class")
    submissions, out = base / "submissions", base / "graded"
    (submissions / "alice").mkdir(parents=True)
    for name in ASSIGNMENT_FILES:
        shutil.copy(os.path.join(ROOT, name), submissions / "alice" / name)
    starter = make_starter(str(base / "starter"))
    write_submission(starter, str(submissions / "bob.zip"), submission_files(starter)[0])
    (submissions / "carol.zip").write_bytes(b"not a zip at all")
    code = grade_all.main([str(submissions), "--out", str(out), "--parts", PARTS])
    return submissions, out, code


@pytest.mark.slow
def test_a_class_gets_its_results_its_grades_and_their_figure(klass):
    _, out, code = klass
    assert code == 0
    for student in ("alice", "bob", "carol"):
        with open(out / student / "results.json", encoding="utf-8") as file:
            assert grade_all.valid_results(json.load(file))
        assert (out / student / "grade.log").is_file()
    rows = read_grades(out)
    assert list(rows[0]) == ["student", "intent_posterior", "sa_posterior", "total", "error"]
    assert [(row["student"], row["intent_posterior"], row["sa_posterior"], row["total"]) for row in rows] \
        == [("alice", "11", "4", "15"), ("bob", "0", "0", "0"), ("carol", "0", "0", "0")]
    assert rows[0]["error"] == rows[1]["error"] == ""
    assert "neither a folder nor a zip" in rows[2]["error"]  # graded, with why it scored nothing
    assert (out / "scores.png").read_bytes().startswith(PNG_MAGIC)


# ---- a grader that fails on one submission -------------------------------------------------
FAKE_GRADES = {  # what each fake grade process does, by the submission's name
    "crashes": "raise SystemExit('the grader broke on this one')",
    "hangs": "import time; time.sleep(120)",
    "garbles": "import sys; open(sys.argv[1], 'w').write('{\"score\": 3}')",
    "passes": ("import json, sys; json.dump({'score': 2.0, 'tests': [{'name': 'il_loss: a check', "
               "'number': '2(ii)', 'score': 2.0, 'max_score': 2.0, 'status': 'passed', 'output': '', "
               "'visibility': 'visible'}], 'output': 'score 2 of 2'}, open(sys.argv[1], 'w'))"),
}
FAKE_GRADES["staff"] = (FAKE_GRADES["passes"] + "; print('python -m coursekit grade: error: 5 checks could "
                        "not run because of the grader; their output in ' + sys.argv[1] + ' says why', "
                        "file=sys.stderr); sys.exit(4)")


@pytest.fixture
def fake_grades(monkeypatch):
    """grade-all's grade process replaced by FAKE_GRADES, its probe of bubblewrap by "it
    runs", and its check of the grader by a note of it ("preflight" first in the list); the
    list of submissions graded."""
    started = []
    monkeypatch.setattr(grade_all.engine, "bwrap_problem", lambda: None)
    monkeypatch.setattr(grade_all.grading, "check_grader", lambda isolation=None, selectors=None: started.append("preflight"))

    def fake_command(submission, out, options):
        name = os.path.basename(submission).removesuffix(".zip")
        started.append(name)
        return [sys.executable, "-c", FAKE_GRADES[name], out]
    monkeypatch.setattr(grade_all, "grade_command", fake_command)
    return started


def submit(submissions, name, text="x = 1\n"):
    """A folder submission `name` in `submissions` that holds one assignment file."""
    (submissions / name).mkdir(parents=True)
    (submissions / name / ASSIGNMENT_FILES[0]).write_text(text)


def test_a_second_run_grades_nothing_and_force_grades_again(tmp_path, fake_grades, monkeypatch, capsys):
    submissions, out = tmp_path / "submissions", tmp_path / "graded"
    for name in ("alice", "bob"):
        submit(submissions, name)
        monkeypatch.setitem(FAKE_GRADES, name, FAKE_GRADES["passes"])
    assert grade_all.main([str(submissions), "--out", str(out)]) == 0
    before = mtimes(out, ["alice", "bob"])
    fake_grades.clear()
    capsys.readouterr()
    assert grade_all.main([str(submissions), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "graded 0, already graded 2, needs staff 0, not graded 0, skipped 0 of 2" in printed
    assert fake_grades == ["preflight"] and mtimes(out, before) == before
    assert [row["total"] for row in read_grades(out)] == ["2", "2"]
    fake_grades.clear()
    assert grade_all.main([str(submissions), "--out", str(out), "--force", "--jobs", "2"]) == 0
    assert "graded 2, already graded 0," in capsys.readouterr().out
    assert sorted(fake_grades) == ["alice", "bob", "preflight"]
    after = mtimes(out, before)
    assert all(after[student] > before[student] for student in before)


def test_a_grade_that_crashes_hangs_or_garbles_is_its_students_row_alone(tmp_path, fake_grades, capsys):
    submissions, out = tmp_path / "submissions", tmp_path / "graded"
    for name in FAKE_GRADES:
        submit(submissions, name)
    assert grade_all.main([str(submissions), "--out", str(out), "--timeout", "2", "--jobs", "2"]) == 1
    rows = {row["student"]: row for row in read_grades(out)}
    assert list(rows) == sorted(FAKE_GRADES)
    assert rows["staff"]["error"].startswith("needs staff: ")
    assert rows["passes"]["il_loss"] == rows["passes"]["total"] == "2" and not rows["passes"]["error"]
    assert "ended with code 1" in rows["crashes"]["error"] and "the grader broke" in rows["crashes"]["error"]
    assert "took longer than 2 s (stopped)" in rows["hangs"]["error"]
    assert "no valid results" in rows["garbles"]["error"]
    for name in ("crashes", "hangs", "garbles"):
        assert rows[name]["il_loss"] == rows[name]["total"] == ""
        assert not (out / name / "results.json").exists()
    assert (out / "passes" / "results.json").is_file() and (out / "scores.png").is_file()
    printed = capsys.readouterr().out
    assert "graded 1, already graded 0, needs staff 1, not graded 3, skipped 0 of 5" in printed
    assert "  hangs: the grade took" in printed
    # the next run tries again only what failed
    fake_grades.clear()
    assert grade_all.main([str(submissions), "--out", str(out), "--timeout", "2"]) == 1
    assert sorted(fake_grades) == ["crashes", "garbles", "hangs", "preflight"]  # not what needs staff


def test_a_failed_regrade_keeps_the_earlier_results(tmp_path, fake_grades, monkeypatch):
    submissions, out = tmp_path / "submissions", tmp_path / "graded"
    submit(submissions, "passes")
    assert grade_all.main([str(submissions), "--out", str(out)]) == 0
    earlier = (out / "passes" / "results.json").read_bytes()
    monkeypatch.setitem(FAKE_GRADES, "passes", FAKE_GRADES["crashes"])
    assert grade_all.main([str(submissions), "--out", str(out), "--force"]) == 1
    assert (out / "passes" / "results.json").read_bytes() == earlier
    assert "the grader broke" in read_grades(out)[0]["error"]


def running(pid: int) -> bool:
    """Whether process `pid` runs (a zombie, killed and not yet reaped by its parent, does not)."""
    try:
        with open(f"/proc/{pid}/stat", encoding="utf-8") as file:
            return file.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False


def ended_within(pid: int, seconds: float = 10.0) -> bool:
    """Whether process `pid` stops running within `seconds`: a SIGKILL takes effect once the
    kernel schedules the process, later on a loaded machine; one never killed sleeps on."""
    deadline = time.monotonic() + seconds
    while running(pid):
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


def test_ctrl_c_stops_the_grades_in_progress_and_keeps_what_is_graded(tmp_path, fake_grades, monkeypatch, request):
    """The grades run in sessions of their own (the terminal's Ctrl-C misses them), and so
    does each grade's pytest: grade-all kills them all itself, and removes the temporary
    folder each grade had (its TMPDIR: the staged tree, the grade's private folder)."""
    submissions, out, pid_file = tmp_path / "submissions", tmp_path / "graded", tmp_path / "pid"
    temporary = tmp_path / "tmp"  # grade-all's temporary folders, here to be seen
    temporary.mkdir()
    monkeypatch.setattr(grade_all.tempfile, "tempdir", str(temporary))
    for name in ("hangs", "passes"):
        submit(submissions, name)
    # as the grade does: a staged tree in its TMPDIR, and its checks' pytest in a session of its own
    monkeypatch.setitem(FAKE_GRADES, "hangs", (
        "import os, subprocess, sys, tempfile, time\n"
        "staged = tempfile.mkdtemp(prefix='coursekit-sandbox-')\n"
        "checks = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(120)'],\n"
        "                          start_new_session=True)\n"
        f"open({str(pid_file)!r} + '.tmp', 'w').write(f'{{os.getpid()}} {{checks.pid}} {{staged}}')\n"
        f"os.replace({str(pid_file)!r} + '.tmp', {str(pid_file)!r})\n"
        "time.sleep(120)\n"))

    def press_ctrl_c():
        while not pid_file.exists():
            time.sleep(0.05)
        os.kill(os.getpid(), signal.SIGINT)
    # Ctrl-C as a terminal's Python gets it, even where the suite started with SIGINT
    # ignored (a shell's background job), which this process would otherwise inherit
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    request.addfinalizer(lambda: signal.signal(signal.SIGINT, previous))
    threading.Thread(target=press_ctrl_c, daemon=True).start()
    start = time.monotonic()
    assert grade_all.main([str(submissions), "--out", str(out), "--jobs", "2"]) == 130
    assert time.monotonic() - start < 30
    grade_pid, checks_pid, staged = pid_file.read_text().split()
    assert staged.startswith(str(temporary) + os.sep)  # the grade's TMPDIR was grade-all's folder
    assert ended_within(int(grade_pid)) and ended_within(int(checks_pid))  # no process of the run is left
    assert not os.path.exists(staged) and os.listdir(temporary) == []  # nor any folder
    assert not (out / "hangs" / "results.json").exists()


# ---- the command line's refusals -----------------------------------------------------------
@pytest.mark.parametrize("case, says", [
    ("missing", "no folder at"),
    ("empty", "no submissions in"),
    ("only stray", "no submissions in"),  # a stray file among submissions is its row alone
    ("parts", "--parts: unknown part 'posterior'"),
    ("jobs", "--jobs must be at least 1, got 0"),
    ("setuid", "--isolation setuid separates nothing between students: grade-all runs bubblewrap or nothing"),
])
def test_a_class_that_cannot_be_graded_is_one_line_and_exit_2(tmp_path, capsys, case, says):
    submissions, out = tmp_path / "submissions", tmp_path / "graded"
    if case != "missing":
        submissions.mkdir()
    if case == "only stray":
        (submissions / "notes.txt").write_text("hello")
    if case == "setuid":
        submit(submissions, "alice")
    options = {"parts": ["--parts", "posterior"], "jobs": ["--jobs", "0"],
               "setuid": ["--isolation", "setuid"]}.get(case, [])
    assert kit_main(["grade-all", str(submissions), "--out", str(out), *options]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and error.startswith("python -m coursekit grade-all: error: ")
    assert says in error
    assert not out.exists()


def test_the_class_preflight_refuses_before_any_grade(tmp_path, fake_grades, monkeypatch, capsys):
    """The grader's check of itself runs once for the class, and a failure grades nothing."""
    submit(tmp_path / "submissions", "passes")

    def refuse(isolation=None, selectors=None):
        raise grade_all.grading.PreflightFailed("the sandbox cannot load a shipped policy: install bubblewrap")
    monkeypatch.setattr(grade_all.grading, "check_grader", refuse)
    assert grade_all.main([str(tmp_path / "submissions"), "--out", str(tmp_path / "graded")]) == 3
    assert "install bubblewrap" in capsys.readouterr().err
    assert fake_grades == []


def test_the_class_is_checked_once_and_its_grades_skip_their_own(tmp_path, fake_grades, monkeypatch):
    for name in ("passes", "crashes"):
        submit(tmp_path / "submissions", name)
    monkeypatch.setattr(grade_all, "grade_command", lambda submission, out, options: (
        fake_grades.append(options) or [sys.executable, "-c", FAKE_GRADES["passes"], out]))
    grade_all.main([str(tmp_path / "submissions"), "--out", str(tmp_path / "graded")])
    assert fake_grades[0] == "preflight" and fake_grades.count("preflight") == 1
    assert all("--no-preflight" in options for options in fake_grades[1:]) and len(fake_grades) == 3
    assert all(options[-2:] == ["--isolation", "bwrap"] for options in fake_grades[1:])


def test_grade_all_refuses_where_bubblewrap_cannot_run(tmp_path, fake_grades, monkeypatch, capsys):
    """Bubblewrap or nothing: the setuid fallback separates nothing between students."""
    submit(tmp_path / "submissions", "passes")
    monkeypatch.setattr(grade_all.engine, "bwrap_problem",
                        lambda: "bubblewrap is not installed (apt-get install bubblewrap)")
    assert grade_all.main([str(tmp_path / "submissions"), "--out", str(tmp_path / "graded")]) == 3
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and "bubblewrap is not installed" in error
    assert "grade-all runs bubblewrap or nothing" in error and "grade --isolation setuid" in error
    assert fake_grades == [] and not (tmp_path / "graded").exists()


# ---- what a rerun grades ---------------------------------------------------------------------
def test_a_grade_the_grader_could_not_finish_keeps_its_results_and_waits_for_force(tmp_path, fake_grades,
                                                                                  capsys):
    """Exit 4: the results are written, but some checks could not run because of the grader."""
    submissions, out = tmp_path / "submissions", tmp_path / "graded"
    for name in ("staff", "passes"):
        submit(submissions, name)
    assert grade_all.main([str(submissions), "--out", str(out)]) == 1
    kept = out / "staff" / "results.json"
    assert grade_all.valid_results(json.loads(kept.read_text()))
    row = read_grades(out)[1]
    assert row["student"] == "staff" and row["total"] == "2"
    assert row["error"] == (f"needs staff: 5 checks could not run because of the grader; their output in "
                            f"{kept} says why")  # where it is kept, not the grade's temporary folder
    printed = capsys.readouterr().out
    assert "graded 1, already graded 0, needs staff 1, not graded 0" in printed
    assert "  staff: needs staff" in printed
    fake_grades.clear()
    assert grade_all.main([str(submissions), "--out", str(out)]) == 1
    assert fake_grades == ["preflight"]  # not graded again, and still said
    assert "already graded 1, needs staff 1" in capsys.readouterr().out
    assert read_grades(out)[1]["error"] == row["error"]
    assert grade_all.main([str(submissions), "--out", str(out), "--force"]) == 1
    assert sorted(fake_grades) == ["passes", "preflight", "preflight", "staff"]


@pytest.mark.parametrize("kind", ["folder", "zip"])
def test_a_submission_changed_since_its_grade_is_graded_again(tmp_path, fake_grades, monkeypatch, kind):
    submissions, out = tmp_path / "submissions", tmp_path / "graded"
    submit(submissions, "passes")
    submit(submissions, "alice")
    monkeypatch.setitem(FAKE_GRADES, "alice", FAKE_GRADES["passes"])
    if kind == "zip":
        shutil.make_archive(str(submissions / "passes"), "zip", submissions / "passes")
        shutil.rmtree(submissions / "passes")
    assert grade_all.main([str(submissions), "--out", str(out)]) == 0
    digest = (out / "passes" / "submission.sha256").read_text().strip()
    assert digest == grade_all.content_hash(str(submissions / ("passes.zip" if kind == "zip" else "passes")))
    fake_grades.clear()
    if kind == "zip":
        with open(submissions / "passes.zip", "ab") as file:
            file.write(b"\0")  # any byte of the entry
    else:
        (submissions / "passes" / ASSIGNMENT_FILES[0]).write_text("x = 2\n")
    assert grade_all.main([str(submissions), "--out", str(out)]) == 0
    assert fake_grades == ["preflight", "passes"]  # alice, unchanged, is kept
    assert (out / "passes" / "submission.sha256").read_text().strip() != digest


# ---- every entry its row ---------------------------------------------------------------------
def test_every_entry_gets_its_row_and_the_rest_of_the_class_is_graded(tmp_path, fake_grades, monkeypatch,
                                                                     capsys):
    submissions, out = tmp_path / "submissions", tmp_path / "graded"
    for name in ("alice", "bob", ".mallory", "grades.csv"):
        submit(submissions, name)
    monkeypatch.setitem(FAKE_GRADES, "alice", FAKE_GRADES["passes"])
    (submissions / "bob.zip").write_bytes(b"PK")
    (submissions / "notes.txt").write_text("hello")
    (submissions / "..hidden").write_text("hello")
    (submissions / "empty").mkdir()
    (submissions / "readme only").mkdir()
    (submissions / "readme only" / "README.md").write_text("my answers")
    assert grade_all.main([str(submissions), "--out", str(out)]) == 1
    assert fake_grades == ["preflight", "alice"]
    rows = [(row["student"], row["total"], row["error"]) for row in read_grades(out)]
    assert [student for student, _, _ in rows] == ["..hidden", ".mallory", "alice", "bob", "bob", "empty",
                                                   "grades.csv", "notes.txt", "readme only"]
    errors = [error for _, _, error in rows]
    assert rows[2][1:] == ("2", "")
    assert errors[0] == "skipped: '..hidden' is a hidden name: rename it to grade it"
    assert errors[1] == "skipped: '.mallory' is a hidden name: rename it to grade it"
    assert errors[3] == errors[4] == ("not graded: 2 submissions for 'bob' ('bob', 'bob.zip'): keep one "
                                      "and grade again")
    assert errors[5].startswith("not graded: no assignment files: 'empty' holds none of train_il.py")
    assert "would overwrite the class's grades.csv" in errors[6]
    assert errors[7] == "skipped: 'notes.txt' is neither a .zip nor a folder"
    assert errors[8].startswith("not graded: no assignment files: 'readme only'")
    printed = capsys.readouterr().out
    assert "graded 1, already graded 0, needs staff 0, not graded 5, skipped 3 of 9 entries" in printed
    assert all(f"  {student}: {error}" in printed for student, _, error in rows if error)


@pytest.mark.parametrize("name", ['=HYPERLINK("x")', "@SUM(1+1)*cmd|", "+1", "-1", "\tx", "\rx"])
def test_a_name_a_spreadsheet_would_run_is_written_as_text(tmp_path, fake_grades, monkeypatch, name):
    """OWASP's rule for CSV injection: a ' before a cell that begins with =, +, -, @, a tab
    or a carriage return; the scores, numbers, stay as they are."""
    submissions, out = tmp_path / "submissions", tmp_path / "graded"
    submit(submissions, name)
    monkeypatch.setitem(FAKE_GRADES, name, FAKE_GRADES["passes"])
    assert grade_all.main([str(submissions), "--out", str(out)]) == 0
    (row,) = read_grades(out)
    assert row["student"] == "'" + name and row["total"] == row["il_loss"] == "2"
    assert (out / name / "results.json").is_file()


def test_an_error_cell_a_spreadsheet_would_run_is_written_as_text(tmp_path):
    outcomes = [grade_all.Outcome("=1+1", None, "-2+3", status=grade_all.NOT_GRADED),
                grade_all.Outcome("carol", None, "@cmd", status=grade_all.NOT_GRADED)]
    grade_all.write_grades(str(tmp_path / "grades.csv"), outcomes, {})
    assert [(row["student"], row["error"]) for row in read_grades(tmp_path)] == [("'=1+1", "'-2+3"),
                                                                                ("carol", "'@cmd")]


def test_a_grade_past_its_time_limit_leaves_no_process_and_no_folder(tmp_path, fake_grades, monkeypatch):
    submissions, out, pid_file = tmp_path / "submissions", tmp_path / "graded", tmp_path / "pid"
    temporary = tmp_path / "tmp"
    temporary.mkdir()
    monkeypatch.setattr(grade_all.tempfile, "tempdir", str(temporary))
    submit(submissions, "hangs")
    monkeypatch.setitem(FAKE_GRADES, "hangs", (
        "import os, subprocess, sys, time\n"
        "checks = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(120)'],\n"
        "                          start_new_session=True)\n"
        f"open({str(pid_file)!r}, 'w').write(str(checks.pid))\n"
        "time.sleep(120)\n"))
    assert grade_all.main([str(submissions), "--out", str(out), "--timeout", "1"]) == 1
    assert "took longer than 1 s" in read_grades(out)[0]["error"]
    assert not running(int(pid_file.read_text())) and os.listdir(temporary) == []
