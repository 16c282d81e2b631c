"""`python -m coursekit grade-all SUBMISSIONS --out DIR [--jobs N] [--force]`: grade a class.

SUBMISSIONS is a folder holding one submission per student: a .zip (alice.zip is alice's)
or a folder (bob/ is bob's). Each is graded by `python -m coursekit grade` under
bubblewrap, in a process group of its own, within a time limit and with a temporary folder
of its own (its TMPDIR, where the grade stages the submission), so that a submission that
crashes or hangs the grader costs only its own row, and whatever a grade started or staged
is gone when it ends, however it ends. Bubblewrap or nothing: `--isolation setuid`, or a
machine where bubblewrap cannot run, is refused in one line, since the setuid fallback
separates nothing between students (it is for one submission per machine, by
`python -m coursekit grade --isolation setuid`). It writes, atomically:

    DIR/<student>/results.json       the grade's results (Gradescope's format)
    DIR/<student>/grade.log          what the grade printed
    DIR/<student>/submission.sha256  the content hash of the submission those results grade
    DIR/<student>/needs_staff.txt    where the grade exited 4 (checks that the grader itself
                                     could not run): the grade's last line
    DIR/grades.csv                   a row per entry of SUBMISSIONS: a column per part (or, for
                                     the policies, per problem), the total, and the error: why
                                     it was not graded, or "needs staff"
    DIR/scores.png                   one figure, a panel per part and one for the total: how
                                     many students got each score

Every entry of SUBMISSIONS gets its row, and its line in what grade-all prints: a file that
is no .zip, a hidden name (.mallory) and macOS's __MACOSX are skipped; two entries of one
name (bob/ and bob.zip), a name that would overwrite grades.csv or scores.png, and a
submission with no assignment files (none of the five files, no policies/) are not graded,
each with why; the rest of the class is graded. Only a missing SUBMISSIONS, or one that
holds no submission at all, is refused. In grades.csv a text cell that begins with =, +, -,
@, a tab or a carriage return gets a ' before it (OWASP's rule against CSV injection), so a
spreadsheet shows a name such as =HYPERLINK(...) as text; scores are numbers, never
negative, and stay as they are.

A rerun grades what has no valid results.json yet (a grade that failed is tried again) and
what changed since its grade (its content hash differs), whatever the options; what is
graded and unchanged is kept ("already graded"), and so is a grade that needs staff: it is
listed as needing staff until --force, once the grader is fixed. --force grades everything
again (after a change to the checks or to --parts). A regrade that fails keeps the earlier
results.json and reports the error in its row. The content hash is the SHA-256 of the
whole entry (a zip's bytes; a folder's files, each its path and bytes, a link its target),
so that any change to it, even one the grade does not read, grades it again.

A progress bar on stderr counts the grades. --jobs N grades N submissions at once (default
1: each grade already runs two groups of checks at a time, for two cores); --parts,
--part-timeout and --call-timeout are handed to every grade. The class's grader check runs
once, before any grade (class_preflight). Ctrl-C kills every grade in progress (its process
group, and every process with its TMPDIR, so its pytest too, which leads a group of its
own) and removes their folders; what was graded stays, and the same command goes on from
there.

Exit codes: 0 every submission graded; 1 some not graded or needing staff (listed); 2 bad
arguments, or no class to grade; 3 the grader cannot grade here (bubblewrap, the
preflight); 130 stopped by Ctrl-C.
"""
from __future__ import annotations

import argparse
import concurrent.futures
import csv
import hashlib
import json
import math
import os
import shutil
import signal
import sys
import tempfile
import threading
import time
from dataclasses import dataclass

from carlo.files import save_figure, write_atomically
from coursekit import engine
from coursekit import grade as grading
from coursekit.checks import GROUPS
from hri.parts import ASSIGNMENT_FILES

PROG = "python -m coursekit grade-all"
RESULTS, LOG, CSV_NAME, FIGURE_NAME = "results.json", "grade.log", "grades.csv", "scores.png"
HASH_NAME, NEEDS_STAFF_NAME = "submission.sha256", "needs_staff.txt"
GRADER_ERROR_EXIT = 4  # grade's code: results written, but some checks could not run because of the grader
# The slowest a grade can be: its groups run grade.JOBS at a time, each within its part
# timeout, plus staging and the imports.
SETUP_SECONDS = 120.0
ERROR_CHARACTERS = 300  # of a failed grade's last line, in its row
MOST_BARS = 20  # a histogram's bars, at most
FORMULA_STARTS = ("=", "+", "-", "@", "\t", "\r")  # OWASP's CSV injection: what a spreadsheet may run
KILL_ROUNDS = 50  # sweeps of a grade's processes, 20 ms apart, until none is left
# What an entry's row says; the counts grade-all prints, in this order.
GRADED, KEPT, NEEDS_STAFF, NOT_GRADED, SKIPPED = ("graded", "already graded", "needs staff",
                                                  "not graded", "skipped")
STATUSES = (GRADED, KEPT, NEEDS_STAFF, NOT_GRADED, SKIPPED)
SETUID_REFUSED = ("--isolation setuid separates nothing between students: grade-all runs bubblewrap "
                  "or nothing; grade one submission per machine with `python -m coursekit grade "
                  "--isolation setuid`")


def grade_timeout(part_timeout: float) -> float:
    return math.ceil(len(GROUPS) / grading.JOBS) * part_timeout + SETUP_SECONDS


@dataclass
class Outcome:
    student: str  # the row's name: the student's, or the entry's where it is no submission
    results: dict | None  # None: no grade
    error: str = ""  # the row's error cell: why not graded, "needs staff: ...", or the grade's notes
    seconds: float = 0.0  # this run's grade; 0 for one not graded by it
    status: str = GRADED  # one of STATUSES
    entry: str = ""  # its name in SUBMISSIONS (two entries may have one student)


class ClassError(ValueError):
    """A class that cannot be graded (no such folder, or no submission in it); one line."""


def shown(name: str) -> str:
    """A name as a terminal or a message may show it: quoted, its control characters escaped."""
    return repr(name)


def class_entries(folder: str, out: str) -> tuple[dict[str, str], list[Outcome]]:
    """The submissions of `folder` to grade ({student: path}: a .zip or a folder per student,
    by name) and a row for each other entry, with why it is not graded: a file that is no
    .zip, a hidden name and __MACOSX are skipped; two entries of one student, or a student
    named as a file of the class's, are not graded. `out` itself is left out."""
    if not os.path.isdir(folder):
        raise ClassError(f"no folder at {folder}: give the folder holding one .zip or folder per student")
    entries: dict[str, list[str]] = {}  # student: the names of their entries
    rows = []
    out_real = os.path.realpath(out)
    for name in sorted(os.listdir(folder)):
        path = os.path.join(folder, name)
        if os.path.realpath(path) == out_real:
            continue
        if name.startswith("."):
            rows.append(Outcome(name, None, f"skipped: {shown(name)} is a hidden name: rename it to grade it",
                                status=SKIPPED, entry=name))
        elif name == "__MACOSX":
            rows.append(Outcome(name, None, "skipped: macOS's archive folder, no submission",
                                status=SKIPPED, entry=name))
        elif os.path.isdir(path):
            entries.setdefault(name, []).append(name)
        elif name.lower().endswith(".zip"):
            entries.setdefault(name[:-len(".zip")], []).append(name)
        else:
            rows.append(Outcome(name, None, f"skipped: {shown(name)} is neither a .zip nor a folder",
                                status=SKIPPED, entry=name))
    if not entries:
        raise ClassError(f"no submissions in {folder}: it holds no .zip or folder")
    to_grade = {}
    for student, names in entries.items():
        if len(names) > 1:
            rows += [Outcome(student, None, f"not graded: {len(names)} submissions for {shown(student)} "
                                            f"({', '.join(map(shown, names))}): keep one and grade again",
                             status=NOT_GRADED, entry=name) for name in names]
        elif student in (CSV_NAME, FIGURE_NAME):
            rows.append(Outcome(student, None, f"not graded: a student named {shown(student)} would "
                                               f"overwrite the class's {student}: rename {shown(names[0])}",
                                status=NOT_GRADED, entry=names[0]))
        else:
            to_grade[student] = os.path.join(folder, names[0])
    return to_grade, rows


def content_hash(path: str) -> str | None:
    """The SHA-256 of a submission as SUBMISSIONS holds it: a zip's bytes, or every file of a
    folder in name order (its path and bytes; a link, its target), so that any edit changes
    it. None where it cannot be read (it is then graded on every run)."""
    digest = hashlib.sha256()

    def add_file(full):
        with open(full, "rb") as file:
            for block in iter(lambda: file.read(2 ** 20), b""):
                digest.update(block)
    try:
        if not os.path.isdir(path):
            add_file(path)
            return digest.hexdigest()
        for folder, dirs, files in os.walk(path):  # links to folders are listed, not followed
            dirs.sort()
            for name in sorted(files + [d for d in dirs if os.path.islink(os.path.join(folder, d))]):
                full = os.path.join(folder, name)
                relative = os.fsencode(os.path.relpath(full, path))
                if os.path.islink(full):
                    digest.update(b"link\0" + relative + b"\0" + os.fsencode(os.readlink(full)) + b"\0")
                elif os.path.isfile(full):
                    digest.update(b"file\0" + relative + b"\0" + str(os.path.getsize(full)).encode() + b"\0")
                    add_file(full)
                else:
                    digest.update(b"other\0" + relative + b"\0")
    except OSError:
        return None
    return digest.hexdigest()


def has_assignment_files(path: str) -> bool:
    """Whether the grade would read anything of the submission at `path` (one of the five
    files, or policies/); True where it cannot be read, for the grade to say why."""
    try:
        return bool(grading.read_submission(path))
    except (grading.SubmissionError, OSError):
        return True


def valid_results(results) -> bool:
    """Whether `results` is a grade's whole results.json: a score that is its tests' sum."""
    if not isinstance(results, dict) or not isinstance(results.get("tests"), list):
        return False
    tests = results["tests"]
    numbers = (int, float)
    if not all(isinstance(test, dict) and isinstance(test.get("name"), str)
               and isinstance(test.get("number"), str) and isinstance(test.get("score"), numbers)
               and isinstance(test.get("max_score"), numbers) for test in tests):
        return False
    return (isinstance(results.get("score"), numbers)
            and math.isclose(results["score"], sum(test["score"] for test in tests), abs_tol=1e-3))


def read_results(path: str) -> dict | None:
    """The results at `path`, or None where there are none or they are not valid."""
    try:
        with open(path, encoding="utf-8") as file:
            results = json.load(file)
    except (OSError, ValueError):
        return None
    return results if valid_results(results) else None


def read_text(path: str) -> str | None:
    """A small file grade-all wrote (a hash, a note), or None where there is none."""
    try:
        with open(path, encoding="utf-8") as file:
            return file.read().strip()
    except (OSError, ValueError):
        return None


def write_text(path: str, text: str) -> str:
    def write(temporary):
        with open(temporary, "w", encoding="utf-8") as file:
            file.write(text + "\n")
    return write_atomically(path, write)


def remove(path: str):
    try:
        os.remove(path)
    except FileNotFoundError:
        pass


def not_graded_notes(results: dict) -> str:
    """The lines where the grade says the submission was not graded (it could not be read)."""
    return "; ".join(line for line in results.get("output", "").splitlines()
                     if line.startswith("not graded:"))


def grade_command(submission: str, out: str, options: list[str]) -> list[str]:
    """The process that grades one submission: the `grade` command, as a course runs it."""
    return [sys.executable, "-m", "coursekit", "grade", submission, "--out", out, *options]


def last_line(path: str) -> str:
    try:
        with open(path, encoding="utf-8", errors="replace") as file:
            lines = [line.strip() for line in file if line.strip()]
    except OSError:
        return ""
    return lines[-1][-ERROR_CHARACTERS:] if lines else ""


class Running:
    """The grades' processes in progress, for Ctrl-C to kill; once stopped, a grade that
    starts is killed at once (a thread may be between its check and its start)."""

    def __init__(self):
        self.lock = threading.Lock()
        self.processes = []
        self.stopped = False

    def started(self, process):
        with self.lock:
            self.processes.append(process)
            if self.stopped:
                kill_group(process)

    def stop(self):
        with self.lock:
            self.stopped = True
            for process in self.processes:
                kill_group(process)


def kill_group(process):
    """Kill a grade's process group (it leads one apart from the terminal, so Ctrl-C missed
    it); poll() first, so that a finished one's reused process id is never signalled."""
    if process.poll() is None:
        try:
            os.killpg(process.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def end_processes(tmpdir: str):
    """Kill every process whose environment holds TMPDIR=`tmpdir`: all that a grade started,
    its pytest included, which leads a process group of its own and outlives the grade's
    (Linux's /proc), and the cgroups their sandboxes made. A process this user cannot read
    is the sandbox's, which dies with its parent."""
    from coursekit.engine import remove_cgroups

    marker = b"TMPDIR=" + os.fsencode(tmpdir)
    killed = set()
    for _ in range(KILL_ROUNDS):
        found = []
        try:
            pids = [int(name) for name in os.listdir("/proc") if name.isdigit()]
        except OSError:
            return
        for pid in pids:
            try:
                with open(f"/proc/{pid}/environ", "rb") as file:
                    if marker in file.read().split(b"\0") and pid != os.getpid():
                        found.append(pid)
            except OSError:
                continue
        if not found:
            break
        for pid in found:
            try:
                os.kill(pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        killed.update(found)
        time.sleep(0.02)
    for pid in killed:  # the cgroups a killed pytest's sandboxes made (coursekit.engine)
        remove_cgroups(pid)


def grade_one(student: str, submission: str, student_dir: str, options: list[str], timeout: float,
              running: Running | None = None, digest: str | None = None) -> Outcome:
    """Grade one submission in a process group of its own, with a folder of its own as its
    TMPDIR (removed at the end, with every process that has it); its results land in
    `student_dir` only when they are whole and valid, so a failed regrade leaves the earlier
    ones. An exit-4 grade keeps its results and is marked as needing staff; `digest` (the
    submission's content hash) is written beside the results last."""
    entry = os.path.basename(submission)
    running = running or Running()
    if running.stopped:
        return Outcome(student, None, "not graded: stopped by Ctrl-C", status=NOT_GRADED, entry=entry)
    start = time.monotonic()
    os.makedirs(student_dir, exist_ok=True)
    work = os.path.abspath(tempfile.mkdtemp(prefix="coursekit-grade-all-"))
    try:
        os.chmod(work, 0o711)  # the sandbox user passes through to the tree the grade stages here
        private = os.path.join(work, "grade-all")
        os.mkdir(private, 0o700)  # the grade's results and log, before they are checked
        out, log = os.path.join(private, RESULTS), os.path.join(private, LOG)
        returncode = grading.run_in_group(grade_command(submission, out, options), log, timeout,
                                          running.started, env={"TMPDIR": work})
        seconds = time.monotonic() - start
        write_atomically(os.path.join(student_dir, LOG), lambda path: shutil.copyfile(log, path))
        results = read_results(out)
        if returncode is None:
            error = f"the grade took longer than {timeout:g} s (stopped)"
        elif returncode not in (0, GRADER_ERROR_EXIT) or results is None:
            error = (f"the grade ended with code {returncode}"
                     f"{' and no valid results' if results is None else ''}: {last_line(log)}")
        else:
            kept = os.path.join(student_dir, RESULTS)
            remove(os.path.join(student_dir, HASH_NAME))  # until all is written, a rerun grades again
            grading.write_results(kept, results)
            if returncode == GRADER_ERROR_EXIT:
                line = last_line(log).replace(out, kept).removeprefix(f"{grading.PROG}: error: ")
                error, status = f"needs staff: {line}", NEEDS_STAFF
                write_text(os.path.join(student_dir, NEEDS_STAFF_NAME), error)
            else:
                error, status = not_graded_notes(results), GRADED
                remove(os.path.join(student_dir, NEEDS_STAFF_NAME))
            if digest:
                write_text(os.path.join(student_dir, HASH_NAME), digest)
            return Outcome(student, results, error, seconds, status, entry)
    finally:
        end_processes(work)  # its pytest too, which outlives a grade that was killed
        shutil.rmtree(work, ignore_errors=True)
    return Outcome(student, None, error, seconds, NOT_GRADED, entry)


def class_preflight(isolation: str | None = None, selectors: list[str] | None = None) -> str | None:
    """The grader's check of itself (coursekit.grade.check_grader), run once for the class
    before any submission is graded: the reason it cannot grade, or None. The grades then
    skip their own (--no-preflight)."""
    try:
        grading.check_grader(isolation, selectors)
    except grading.PreflightFailed as err:
        return str(err)
    return None


def earlier_outcome(student: str, path: str, student_dir: str, digest: str | None) -> Outcome | None:
    """What an earlier run's grade of this submission still stands for, or None where it is
    to be graded: no valid results, or results of other content (no hash, or another)."""
    results = read_results(os.path.join(student_dir, RESULTS))
    if results is None or digest is None or read_text(os.path.join(student_dir, HASH_NAME)) != digest:
        return None
    entry = os.path.basename(path)
    note = read_text(os.path.join(student_dir, NEEDS_STAFF_NAME))
    if note is not None:
        return Outcome(student, results, note, status=NEEDS_STAFF, entry=entry)
    return Outcome(student, results, not_graded_notes(results), status=KEPT, entry=entry)


def grade_class(class_submissions: dict[str, str], out_dir: str, options: list[str], *,
                timeout: float, jobs: int = 1, force: bool = False) -> list[Outcome]:
    """Grade every submission that is new, changed or failed in `out_dir` (all with `force`),
    `jobs` at a time, with a progress bar; an outcome per student, in name order. On Ctrl-C
    every grade in progress is killed and its folder removed before KeyboardInterrupt goes on."""
    from utils import progress_bar

    outcomes: dict[str, Outcome] = {}
    to_grade = {}
    for student, path in class_submissions.items():
        digest = content_hash(path)
        earlier = None if force else earlier_outcome(student, path, os.path.join(out_dir, student), digest)
        if earlier is not None:
            outcomes[student] = earlier
        elif not has_assignment_files(path):
            entry = os.path.basename(path)
            error = (f"not graded: no assignment files: {shown(entry)} holds none of "
                     f"{', '.join(ASSIGNMENT_FILES)} nor policies/")
            outcomes[student] = Outcome(student, None, error, status=NOT_GRADED, entry=entry)
        else:
            to_grade[student] = path, digest
    errors, running = 0, Running()
    with progress_bar("grading", len(to_grade)) as bar, \
            concurrent.futures.ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        tasks = [pool.submit(grade_one, student, path, os.path.join(out_dir, student), options, timeout,
                             running, digest)
                 for student, (path, digest) in to_grade.items()]
        try:
            for task in concurrent.futures.as_completed(tasks):
                outcome = task.result()
                outcomes[outcome.student] = outcome
                errors += outcome.status != GRADED
                bar.set_postfix_str(f"{outcome.student}: "
                                    + (f"{outcome.results['score']:g}" if outcome.results else "error")
                                    + (f", {errors} failed" if errors else ""), refresh=False)
                bar.update()
        except KeyboardInterrupt:
            running.stop()
            # the grades' threads end at once and remove their folders: wait for them
            pool.shutdown(wait=True, cancel_futures=True)
            raise
    return [outcomes[student] for student in sorted(outcomes)]


def part_scores(results: dict) -> dict[str, tuple[float, float]]:
    """{part label: (points, most points)}, in the results' order."""
    scores: dict[str, tuple[float, float]] = {}
    for test in results["tests"]:
        got, most = scores.get(grading.part_label(test), (0.0, 0.0))
        scores[grading.part_label(test)] = (got + test["score"], most + test["max_score"])
    return scores


def columns(outcomes: list[Outcome]) -> dict[str, float]:
    """{part label: most points} over the class, in the order the grades give them."""
    labels: dict[str, float] = {}
    for outcome in outcomes:
        if outcome.results:
            for label, (_, most) in part_scores(outcome.results).items():
                labels[label] = max(labels.get(label, 0.0), most)
    return labels


def cell(text: str) -> str:
    """A text cell that a spreadsheet shows as text, never runs as a formula: OWASP's rule
    for CSV injection, a ' before a cell that begins with =, +, -, @, a tab or a carriage return."""
    return "'" + text if text.startswith(FORMULA_STARTS) else text


def write_grades(path: str, outcomes: list[Outcome], labels: dict[str, float]) -> str:
    """grades.csv: a row per entry; a part's cell is empty where it was not graded. Scores
    are written as numbers (never negative), the sum of the checks' points to the hundredth
    (a check paid in part included); every text cell through cell()."""
    def write(temporary):
        with open(temporary, "w", newline="", encoding="utf-8") as file:
            writer = csv.writer(file)
            writer.writerow([cell(text) for text in ["student", *labels, "total", "error"]])
            for outcome in outcomes:
                if outcome.results is None:
                    writer.writerow([cell(outcome.student), *[""] * len(labels), "", cell(outcome.error)])
                    continue
                scores = part_scores(outcome.results)
                writer.writerow([cell(outcome.student),
                                 *[grading.points_text(scores[label][0]) if label in scores else ""
                                   for label in labels],
                                 grading.points_text(outcome.results["score"]), cell(outcome.error)])
    return write_atomically(path, write, ".csv")


def plot_scores(path: str, outcomes: list[Outcome], labels: dict[str, float]) -> str:
    """scores.png: a histogram per part (and the total) of the graded students' scores (a
    grade that needs staff is not one)."""
    from matplotlib.figure import Figure  # a Figure of its own: no pyplot, no global backend

    graded = [(part_scores(outcome.results), outcome.results["score"])
              for outcome in outcomes if outcome.results and outcome.status in (GRADED, KEPT)]
    panels = {**labels, "total": sum(labels.values())}
    width = min(4, len(panels))
    figure = Figure(figsize=(3.2 * width, 2.4 * math.ceil(len(panels) / width)), layout="constrained")
    for index, (label, most) in enumerate(panels.items()):
        axes = figure.add_subplot(math.ceil(len(panels) / width), width, index + 1)
        values = [total if label == "total" else scores[label][0]
                  for scores, total in graded if label == "total" or label in scores]
        # a bar per point, centred on it, where a part has few; 20 bars across the total
        edges = ([point - 0.5 for point in range(math.ceil(most) + 2)] if most <= MOST_BARS
                 else [most * index / MOST_BARS for index in range(MOST_BARS + 1)])
        axes.hist(values, bins=edges, color="tab:blue", edgecolor="white")
        axes.set_title(f"{label} (of {most:g})", fontsize=9)
        axes.set_xlim(edges[0], edges[-1])
        axes.tick_params(labelsize=8)
        if index % width == 0:
            axes.set_ylabel("students", fontsize=8)
        axes.xaxis.get_major_locator().set_params(integer=True)
        axes.yaxis.get_major_locator().set_params(integer=True)
    figure.suptitle(f"Scores of {len(graded)} graded students", fontsize=10)
    return save_figure(figure, path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    parser.add_argument("submissions", metavar="SUBMISSIONS",
                        help="a folder of submissions: a .zip or a folder per student")
    parser.add_argument("--out", required=True, metavar="DIR", help="where the class's results go")
    parser.add_argument("--jobs", type=int, default=1, metavar="N",
                        help="submissions graded at once (default 1: each grade already uses two cores)")
    parser.add_argument("--force", action="store_true",
                        help="grade again what is already graded, and what needs staff")
    parser.add_argument("--parts", default=None, metavar="P,Q", help="as grade's --parts")
    parser.add_argument("--part-timeout", type=float, default=grading.PART_TIMEOUT, metavar="S",
                        help=f"as grade's (default {grading.PART_TIMEOUT:g})")
    parser.add_argument("--call-timeout", type=float, default=grading.CALL_TIMEOUT, metavar="S",
                        help=f"as grade's (default {grading.CALL_TIMEOUT:g})")
    parser.add_argument("--timeout", type=float, default=None, metavar="S",
                        help="seconds one submission's grade may take (default: what its groups "
                             "may take, two at a time, and 120 s)")
    grading.add_isolation_option(parser)
    args = parser.parse_args(argv)
    if args.jobs < 1:
        print(f"{PROG}: error: --jobs must be at least 1, got {args.jobs}", file=sys.stderr)
        return 2
    if args.timeout is not None and not args.timeout > 0:
        print(f"{PROG}: error: --timeout must be more than 0 s, got {args.timeout:g}", file=sys.stderr)
        return 2
    if args.isolation == "setuid":
        print(f"{PROG}: error: {SETUID_REFUSED}", file=sys.stderr)
        return 2
    try:
        if args.parts:
            grading.selected_groups(args.parts.split(","))
    except ValueError as err:
        print(f"{PROG}: error: --parts: {err}", file=sys.stderr)
        return 2
    try:
        class_submissions, other_entries = class_entries(args.submissions, args.out)
    except ClassError as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 2
    problem = engine.bwrap_problem()
    if problem:
        print(f"{PROG}: error: nothing was graded: {problem}; grade-all runs bubblewrap or nothing (the "
              "setuid fallback separates nothing between students; it is for one submission per "
              "machine, by `python -m coursekit grade --isolation setuid`)", file=sys.stderr)
        return 3
    reason = class_preflight("bwrap", args.parts.split(",") if args.parts else None)
    if reason:
        print(f"{PROG}: error: the grader cannot grade here, nothing was graded: {reason}", file=sys.stderr)
        return 3
    options = ["--part-timeout", f"{args.part_timeout:g}", "--call-timeout", f"{args.call_timeout:g}",
               "--no-preflight", "--isolation", "bwrap"]  # never a fallback to setuid mid-class
    if args.parts:
        options += ["--parts", args.parts]
    timeout = args.timeout if args.timeout is not None else grade_timeout(args.part_timeout)
    try:
        os.makedirs(args.out, exist_ok=True)
        outcomes = grade_class(class_submissions, args.out, options, timeout=timeout, jobs=args.jobs,
                               force=args.force)
        outcomes = sorted(outcomes + other_entries, key=lambda outcome: (outcome.student, outcome.entry))
        labels = columns(outcomes)
        grades = write_grades(os.path.join(args.out, CSV_NAME), outcomes, labels)
        figure = plot_scores(os.path.join(args.out, FIGURE_NAME), outcomes, labels)
    except KeyboardInterrupt:
        print(f"{PROG}: stopped: what was graded is kept in {args.out}; the same command goes on "
              "from there", file=sys.stderr)
        return 130
    except OSError as err:
        print(f"{PROG}: error: cannot write in {args.out}: {err.strerror or err}", file=sys.stderr)
        return 2
    counts = {status: sum(outcome.status == status for outcome in outcomes) for status in STATUSES}
    print(", ".join(f"{status} {count}" for status, count in counts.items())
          + f" of {len(outcomes)} entries")
    for outcome in outcomes:
        if outcome.status in (NEEDS_STAFF, NOT_GRADED, SKIPPED):
            name = outcome.student if outcome.student.isprintable() else shown(outcome.student)
            print(f"  {name}: {outcome.error}")
    if counts[NEEDS_STAFF]:
        print("a grade that needs staff is kept until --force grades it again, once the grader is fixed")
    print(f"wrote {grades} and {figure}")
    return 1 if counts[NEEDS_STAFF] or counts[NOT_GRADED] else 0


if __name__ == "__main__":
    sys.exit(main())
