"""`python -m coursekit grade-all SUBMISSIONS --out DIR [--jobs N] [--force]`: grade a class.

SUBMISSIONS is a folder holding one submission per student: a .zip (alice.zip is alice's)
or a folder (bob/ is bob's). Each is graded by `python -m coursekit grade` in a process of
its own, within a time limit, so that a submission that crashes or hangs the grader costs
only its own row. It writes, atomically:

    DIR/<student>/results.json   the grade's results (Gradescope's format)
    DIR/<student>/grade.log      what the grade printed
    DIR/grades.csv               a row per student: a column per part (or, for the policies,
                                 per problem), the total, and the error if it was not graded
    DIR/scores.png               one figure, a panel per part and one for the total: how
                                 many students got each score

A progress bar on stderr counts the grades. --jobs N grades N submissions at once (default
1: each grade already runs two groups of checks at a time, for two cores); --parts,
--part-timeout and --call-timeout are handed to every grade. A second run grades only what
has no valid results.json yet (a grade that failed is tried again), whatever the options:
--force grades everything again (after a change to the checks or to --parts). A regrade
that fails keeps the earlier results.json and reports the error in its row. The class's
grader check runs once, before any grade (class_preflight). Ctrl-C kills the grades in
progress; what was graded stays, and the same command goes on from there.
"""
from __future__ import annotations

import argparse
import concurrent.futures
import csv
import json
import math
import os
import shutil
import signal
import sys
import tempfile
import time
from dataclasses import dataclass

from carlo.files import save_figure, write_atomically
from coursekit import grade as grading
from coursekit.checks import GROUPS

PROG = "python -m coursekit grade-all"
RESULTS, LOG, CSV_NAME, FIGURE_NAME = "results.json", "grade.log", "grades.csv", "scores.png"
# The slowest a grade can be: its groups run grade.JOBS at a time, each within its part
# timeout, plus staging and the imports.
SETUP_SECONDS = 120.0
ERROR_CHARACTERS = 300  # of a failed grade's last line, in its row
MOST_BARS = 20  # a histogram's bars, at most


def grade_timeout(part_timeout: float) -> float:
    return math.ceil(len(GROUPS) / grading.JOBS) * part_timeout + SETUP_SECONDS


@dataclass
class Outcome:
    student: str
    results: dict | None  # None: not graded
    error: str = ""  # why not, or why the grade scored nothing ("not graded: ..." of its output)
    seconds: float = 0.0  # this run's grade; 0 for one skipped
    skipped: bool = False  # graded by an earlier run


class ClassError(ValueError):
    """A class that cannot be graded (no such folder, two submissions of one name); one line."""


def submissions(folder: str, out: str) -> dict[str, str]:
    """{student: path} of the zips and folders in `folder`, by name. Hidden entries, macOS's
    __MACOSX and `out` itself are left out; any other file is an error, since a course's
    export holds only submissions and a stray file is better said than silently skipped."""
    if not os.path.isdir(folder):
        raise ClassError(f"no folder at {folder}: give the folder holding one .zip or folder per student")
    found: dict[str, str] = {}
    out_real = os.path.realpath(out)
    for name in sorted(os.listdir(folder)):
        path = os.path.join(folder, name)
        if name.startswith(".") or name == "__MACOSX" or os.path.realpath(path) == out_real:
            continue
        if os.path.isdir(path):
            student = name
        elif name.lower().endswith(".zip"):
            student = name[:-len(".zip")]
        else:
            raise ClassError(f"{path} is neither a .zip nor a folder: move it out of {folder}")
        if student in found:
            raise ClassError(f"two submissions for {student!r}: {found[student]} and {path}: keep one")
        if student in (CSV_NAME, FIGURE_NAME):
            raise ClassError(f"a student named {student!r} would overwrite the class's {student}: rename {path}")
        found[student] = path
    if not found:
        raise ClassError(f"no submissions in {folder}: it holds no .zip or folder")
    return found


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


def grade_one(student: str, submission: str, student_dir: str, options: list[str],
              timeout: float, started=None) -> Outcome:
    """Grade one submission in a process of its own; its results land in `student_dir` only
    when they are whole and valid, so a failed regrade leaves the earlier ones."""
    start = time.monotonic()
    os.makedirs(student_dir, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="coursekit-grade-all-") as private:
        out, log = os.path.join(private, RESULTS), os.path.join(private, LOG)
        returncode = grading.run_in_group(grade_command(submission, out, options), log, timeout,
                                          started)
        seconds = time.monotonic() - start
        write_atomically(os.path.join(student_dir, LOG), lambda path: shutil.copyfile(log, path))
        results = read_results(out)
        if returncode is None:
            error = f"the grade took longer than {timeout:g} s (stopped)"
        elif returncode != 0 or results is None:
            error = (f"the grade ended with code {returncode}"
                     f"{' and no valid results' if results is None else ''}: {last_line(log)}")
        else:
            grading.write_results(os.path.join(student_dir, RESULTS), results)
            return Outcome(student, results, not_graded_notes(results), seconds)
    return Outcome(student, None, error, seconds)


def class_preflight(isolation: str | None = None, selectors: list[str] | None = None) -> str | None:
    """The grader's check of itself (coursekit.grade.check_grader), run once for the class
    before any submission is graded: the reason it cannot grade, or None. The grades then
    skip their own (--no-preflight)."""
    try:
        grading.check_grader(isolation, selectors)
    except grading.PreflightFailed as err:
        return str(err)
    return None


def grade_class(class_submissions: dict[str, str], out_dir: str, options: list[str], *,
                timeout: float, jobs: int = 1, force: bool = False) -> list[Outcome]:
    """Grade every submission that has no valid results in `out_dir` yet (all with `force`),
    `jobs` at a time, with a progress bar; an outcome per student, in name order."""
    from utils import progress_bar

    outcomes: dict[str, Outcome] = {}
    to_grade = {}
    for student, path in class_submissions.items():
        results = None if force else read_results(os.path.join(out_dir, student, RESULTS))
        if results is None:
            to_grade[student] = path
        else:
            outcomes[student] = Outcome(student, results, not_graded_notes(results), skipped=True)
    errors, running = 0, []
    with progress_bar("grading", len(to_grade)) as bar, \
            concurrent.futures.ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        tasks = [pool.submit(grade_one, student, path, os.path.join(out_dir, student), options, timeout,
                             running.append)
                 for student, path in to_grade.items()]
        try:
            for task in concurrent.futures.as_completed(tasks):
                outcome = task.result()
                outcomes[outcome.student] = outcome
                errors += outcome.results is None
                bar.set_postfix_str(f"{outcome.student}: "
                                    + (f"{outcome.results['score']:g}" if outcome.results else "error")
                                    + (f", {errors} failed" if errors else ""), refresh=False)
                bar.update()
        except KeyboardInterrupt:
            pool.shutdown(wait=False, cancel_futures=True)
            stop(running)
            raise
    return [outcomes[student] for student in sorted(outcomes)]


def stop(processes):
    """Kill the grades still running (each leads a process group apart from the terminal, so
    Ctrl-C missed them); poll() first, so that a finished one's reused process id is never
    signalled."""
    for process in list(processes):
        if process.poll() is None:
            try:
                os.killpg(process.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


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


def write_grades(path: str, outcomes: list[Outcome], labels: dict[str, float]) -> str:
    """grades.csv: a row per student; a part's cell is empty where it was not graded."""
    def write(temporary):
        with open(temporary, "w", newline="", encoding="utf-8") as file:
            writer = csv.writer(file)
            writer.writerow(["student", *labels, "total", "error"])
            for outcome in outcomes:
                if outcome.results is None:
                    writer.writerow([outcome.student, *[""] * len(labels), "", outcome.error])
                    continue
                scores = part_scores(outcome.results)
                writer.writerow([outcome.student,
                                 *[f"{scores[label][0]:g}" if label in scores else "" for label in labels],
                                 f"{round(outcome.results['score'], 4):g}", outcome.error])
    return write_atomically(path, write, ".csv")


def plot_scores(path: str, outcomes: list[Outcome], labels: dict[str, float]) -> str:
    """scores.png: a histogram per part (and the total) of the graded students' scores."""
    from matplotlib.figure import Figure  # a Figure of its own: no pyplot, no global backend

    graded = [(part_scores(outcome.results), outcome.results["score"])
              for outcome in outcomes if outcome.results]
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
    parser.add_argument("--force", action="store_true", help="grade again what is already graded")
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
    try:
        if args.parts:
            grading.selected_groups(args.parts.split(","))
    except ValueError as err:
        print(f"{PROG}: error: --parts: {err}", file=sys.stderr)
        return 2
    try:
        class_submissions = submissions(args.submissions, args.out)
    except ClassError as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 2
    reason = class_preflight(args.isolation, args.parts.split(",") if args.parts else None)
    if reason:
        print(f"{PROG}: error: the grader cannot grade here, nothing was graded: {reason}", file=sys.stderr)
        return 3
    options = ["--part-timeout", f"{args.part_timeout:g}", "--call-timeout", f"{args.call_timeout:g}",
               "--no-preflight"]
    if args.isolation:
        options += ["--isolation", args.isolation]
    if args.parts:
        options += ["--parts", args.parts]
    timeout = args.timeout if args.timeout is not None else grade_timeout(args.part_timeout)
    try:
        os.makedirs(args.out, exist_ok=True)
        outcomes = grade_class(class_submissions, args.out, options, timeout=timeout, jobs=args.jobs,
                               force=args.force)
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
    failed = [outcome for outcome in outcomes if outcome.results is None]
    graded = sum(1 for outcome in outcomes if outcome.results and not outcome.skipped)
    skipped = sum(outcome.skipped for outcome in outcomes)
    print(f"graded {graded}, already graded {skipped}, failed {len(failed)} of {len(outcomes)} submissions")
    for outcome in failed:
        print(f"  {outcome.student}: {outcome.error}")
    print(f"wrote {grades} and {figure}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
