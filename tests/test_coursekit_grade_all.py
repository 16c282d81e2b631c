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


@pytest.fixture
def fake_grades(monkeypatch):
    """grade-all's grade process replaced by FAKE_GRADES, and its check of the grader by a
    note of it ("preflight" first in the list); the list of submissions graded."""
    started = []
    monkeypatch.setattr(grade_all.grading, "check_grader", lambda isolation=None, selectors=None: started.append("preflight"))

    def fake_command(submission, out, options):
        name = os.path.basename(submission).removesuffix(".zip")
        started.append(name)
        return [sys.executable, "-c", FAKE_GRADES[name], out]
    monkeypatch.setattr(grade_all, "grade_command", fake_command)
    return started


def test_a_second_run_grades_nothing_and_force_grades_again(tmp_path, fake_grades, monkeypatch, capsys):
    submissions, out = tmp_path / "submissions", tmp_path / "graded"
    for name in ("alice", "bob"):
        (submissions / name).mkdir(parents=True)
        monkeypatch.setitem(FAKE_GRADES, name, FAKE_GRADES["passes"])
    assert grade_all.main([str(submissions), "--out", str(out)]) == 0
    before = mtimes(out, ["alice", "bob"])
    fake_grades.clear()
    capsys.readouterr()
    assert grade_all.main([str(submissions), "--out", str(out)]) == 0
    assert "graded 0, already graded 2, failed 0 of 2" in capsys.readouterr().out
    assert fake_grades == ["preflight"] and mtimes(out, before) == before
    assert [row["total"] for row in read_grades(out)] == ["2", "2"]
    fake_grades.clear()
    assert grade_all.main([str(submissions), "--out", str(out), "--force", "--jobs", "2"]) == 0
    assert "graded 2, already graded 0" in capsys.readouterr().out
    assert sorted(fake_grades) == ["alice", "bob", "preflight"]
    after = mtimes(out, before)
    assert all(after[student] > before[student] for student in before)


def test_a_grade_that_crashes_hangs_or_garbles_is_its_students_row_alone(tmp_path, fake_grades, capsys):
    submissions, out = tmp_path / "submissions", tmp_path / "graded"
    for name in FAKE_GRADES:
        (submissions / name).mkdir(parents=True)
    assert grade_all.main([str(submissions), "--out", str(out), "--timeout", "2", "--jobs", "2"]) == 1
    rows = {row["student"]: row for row in read_grades(out)}
    assert list(rows) == sorted(FAKE_GRADES)
    assert rows["passes"]["il_loss"] == rows["passes"]["total"] == "2" and not rows["passes"]["error"]
    assert "ended with code 1" in rows["crashes"]["error"] and "the grader broke" in rows["crashes"]["error"]
    assert "took longer than 2 s (stopped)" in rows["hangs"]["error"]
    assert "no valid results" in rows["garbles"]["error"]
    for name in ("crashes", "hangs", "garbles"):
        assert rows[name]["il_loss"] == rows[name]["total"] == ""
        assert not (out / name / "results.json").exists()
    assert (out / "passes" / "results.json").is_file() and (out / "scores.png").is_file()
    printed = capsys.readouterr().out
    assert "graded 1, already graded 0, failed 3 of 4" in printed and "  hangs: the grade took" in printed
    # the next run tries again only what failed
    fake_grades.clear()
    assert grade_all.main([str(submissions), "--out", str(out), "--timeout", "2"]) == 1
    assert sorted(fake_grades) == ["crashes", "garbles", "hangs", "preflight"]


def test_a_failed_regrade_keeps_the_earlier_results(tmp_path, fake_grades, monkeypatch):
    submissions, out = tmp_path / "submissions", tmp_path / "graded"
    (submissions / "passes").mkdir(parents=True)
    assert grade_all.main([str(submissions), "--out", str(out)]) == 0
    earlier = (out / "passes" / "results.json").read_bytes()
    monkeypatch.setitem(FAKE_GRADES, "passes", FAKE_GRADES["crashes"])
    assert grade_all.main([str(submissions), "--out", str(out), "--force"]) == 1
    assert (out / "passes" / "results.json").read_bytes() == earlier
    assert "the grader broke" in read_grades(out)[0]["error"]


def test_ctrl_c_stops_the_grades_in_progress_and_keeps_what_is_graded(tmp_path, fake_grades, monkeypatch):
    """The grades run in sessions of their own (the terminal's Ctrl-C misses them): grade-all
    kills them itself."""
    submissions, out, pid_file = tmp_path / "submissions", tmp_path / "graded", tmp_path / "pid"
    for name in ("hangs", "passes"):
        (submissions / name).mkdir(parents=True)
    monkeypatch.setitem(FAKE_GRADES, "hangs", f"import os, time; open({str(pid_file)!r}, 'w').write("
                                              "str(os.getpid())); time.sleep(120)")

    def press_ctrl_c():
        while not pid_file.exists() or not pid_file.read_text():
            time.sleep(0.05)
        os.kill(os.getpid(), signal.SIGINT)
    threading.Thread(target=press_ctrl_c, daemon=True).start()
    start = time.monotonic()
    assert grade_all.main([str(submissions), "--out", str(out), "--jobs", "2"]) == 130
    assert time.monotonic() - start < 30
    with pytest.raises(ProcessLookupError):
        os.kill(int(pid_file.read_text()), 0)  # the hanging grade is gone
    assert not (out / "hangs" / "results.json").exists()


# ---- the command line's refusals -----------------------------------------------------------
@pytest.mark.parametrize("case, says", [
    ("missing", "no folder at"),
    ("empty", "no submissions in"),
    ("stray", "notes.txt is neither a .zip nor a folder: move it out of"),
    ("twice", "two submissions for 'alice'"),
    ("parts", "--parts: unknown part 'posterior'"),
    ("jobs", "--jobs must be at least 1, got 0"),
])
def test_a_class_that_cannot_be_graded_is_one_line_and_exit_2(tmp_path, capsys, case, says):
    submissions, out = tmp_path / "submissions", tmp_path / "graded"
    if case != "missing":
        submissions.mkdir()
    if case == "stray":
        (submissions / "notes.txt").write_text("hello")
    if case == "twice":
        (submissions / "alice").mkdir()
        (submissions / "alice.zip").write_bytes(b"")
    options = {"parts": ["--parts", "posterior"], "jobs": ["--jobs", "0"]}.get(case, [])
    assert kit_main(["grade-all", str(submissions), "--out", str(out), *options]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and error.startswith("python -m coursekit grade-all: error: ")
    assert says in error
    assert not out.exists()


def test_the_class_preflight_refuses_before_any_grade(tmp_path, fake_grades, monkeypatch, capsys):
    """The grader's check of itself runs once for the class, and a failure grades nothing."""
    (tmp_path / "submissions" / "passes").mkdir(parents=True)

    def refuse(isolation=None, selectors=None):
        raise grade_all.grading.PreflightFailed("the sandbox cannot load a shipped policy: install bubblewrap")
    monkeypatch.setattr(grade_all.grading, "check_grader", refuse)
    assert grade_all.main([str(tmp_path / "submissions"), "--out", str(tmp_path / "graded")]) == 3
    assert "install bubblewrap" in capsys.readouterr().err
    assert fake_grades == []


def test_the_class_is_checked_once_and_its_grades_skip_their_own(tmp_path, fake_grades, monkeypatch):
    for name in ("passes", "crashes"):
        (tmp_path / "submissions" / name).mkdir(parents=True)
    monkeypatch.setattr(grade_all, "grade_command", lambda submission, out, options: (
        fake_grades.append(options) or [sys.executable, "-c", FAKE_GRADES["passes"], out]))
    grade_all.main([str(tmp_path / "submissions"), "--out", str(tmp_path / "graded")])
    assert fake_grades[0] == "preflight" and fake_grades.count("preflight") == 1
    assert all("--no-preflight" in options for options in fake_grades[1:]) and len(fake_grades) == 3
