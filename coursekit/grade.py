"""`python -m coursekit grade SUBMISSION --out results.json`: grade a submission part by part.

SUBMISSION is a folder or a .zip (the course's submission.zip, or Gradescope's
/autograder/submission). Only the five assignment files and policies/ are read from it;
they are copied onto a fresh starter made from this solution (coursekit.starter), so a
conftest.py, tests/, utils.py or anything else it holds changes nothing. The checks
(coursekit/checks, visible; coursekit/grader/hidden, shown after the due date) then run one group
of parts per process (coursekit.checks.GROUPS), two at a time, each within a time limit,
and their outcomes become Gradescope's results.json, written atomically every time: a part
that crashes, hangs or exits early scores 0 and the others are graded.

The submission's code runs only in the sandbox (coursekit.sandbox). When the grader is
root, as Gradescope's is, the sandbox runs as `nobody`, and this grader's own tree is made
its owner's alone (its folder and coursekit/grader/hidden lose their group and other
permissions), so that the submission cannot read the solution, the hidden checks or the
results.

Points: the checks' `graded` marks; coursekit/checks/__init__.py says why they are what they are.
"""
from __future__ import annotations

import argparse
import concurrent.futures
import json
import os
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import time
import zipfile
from dataclasses import dataclass, field

from carlo.files import write_atomically
from coursekit.checks import GROUPS
from coursekit.preflight import PreflightFailed, preflight
from coursekit.sandbox import CALL_TIMEOUT
from hri.parts import ASSIGNMENT_FILES, PART_IDS, select_parts

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CHECKS = os.path.join(ROOT, "coursekit", "checks")
HIDDEN = os.path.join(ROOT, "coursekit", "grader", "hidden")
PROG = "python -m coursekit grade"
PART_TIMEOUT = 150.0  # s: one group's process, TensorFlow's imports included
JOBS = 2  # groups graded at once: two cores
# The order groups start in, the longest first (as a solution's grade takes them: the
# policies' episodes, the assistance's drives, the networks), so that both slots end together.
START_ORDER = ("test_policies.py", "test_shared_autonomy.py", "test_gaussian_policy.py",
               "test_conditional.py", "test_behavior_cloning.py", "test_intent.py")
NUMPY_GROUPS = ("test_intent.py", "test_shared_autonomy.py")  # their checks start no TensorFlow worker
POLICIES_FOLDER = "policies"
# What a submission may hold, at most: the five files are short scripts; policies/ holds a
# dozen small networks and their logs.
SCRIPT_BYTES = 2 * 2 ** 20
POLICY_BYTES = 200 * 2 ** 20
POLICY_FILES = 500
POLICY_DEPTH = 3  # policies/a/b/file
CODE_SUFFIXES = (".py", ".pyc", ".so", ".pth")  # policies/ holds networks and logs, never code
VISIBLE, HIDDEN_VISIBILITY = "visible", "after_due_date"
SETUID_WARNING = ("the setuid sandbox changes user only: nothing separates the submission from "
                  "other work on this machine (its files, processes and network), so grade one "
                  "submission per machine under it, as Gradescope gives each its own container")


class SubmissionError(ValueError):
    """A submission that cannot be read; one line."""


# ---- reading a submission -----------------------------------------------------------------
def _safe_parts(name: str) -> list[str] | None:
    """The components of a relative path, or None where it could leave its folder."""
    parts = [p for p in name.replace("\\", "/").split("/") if p not in ("", ".")]
    if name.startswith(("/", "\\")) or any(p == ".." for p in parts) or not parts:
        return None
    return parts


def _base(paths: list[list[str]]) -> tuple[str, ...]:
    """The folder (as components) holding the assignment files: the shallowest that holds
    any, the one with the most of them on a tie; () when none does."""
    holders: dict[tuple[str, ...], int] = {}
    for parts in paths:
        if parts[-1] in ASSIGNMENT_FILES and "__MACOSX" not in parts:
            holders[tuple(parts[:-1])] = holders.get(tuple(parts[:-1]), 0) + 1
    if not holders:
        return ()
    return min(holders, key=lambda folder: (len(folder), -holders[folder], folder))


def _wanted(parts: list[str], base: tuple[str, ...]) -> str | None:
    """The path in the staged tree of a submitted file, or None where it is not read."""
    if tuple(parts[:len(base)]) != base:
        return None
    rest = parts[len(base):]
    if len(rest) == 1 and rest[0] in ASSIGNMENT_FILES:
        return rest[0]
    if len(rest) >= 2 and rest[0] == POLICIES_FOLDER and len(rest) <= POLICY_DEPTH + 1:
        if (all(p.replace("_", "").replace("-", "").replace(".", "").isalnum() and not p.startswith(".")
                for p in rest[1:]) and not rest[-1].endswith(CODE_SUFFIXES)):
            return "/".join(rest)
    return None


def read_submission(path: str) -> dict[str, bytes]:
    """{path in the tree: bytes} of the five files and policies/ of a folder or a zip.
    Links, special files and anything outside those are left out."""
    if os.path.isdir(path):
        found = []
        for folder, dirs, files in os.walk(path):  # links to folders are not followed
            depth = os.path.relpath(folder, path).count(os.sep)
            if depth > 6:
                dirs[:] = []
            for name in files:
                full = os.path.join(folder, name)
                if stat.S_ISREG(os.lstat(full).st_mode):  # no links, no devices
                    found.append((os.path.relpath(full, path).split(os.sep), full))
        base = _base([parts for parts, _ in found])
        entries = [(parts, full, os.lstat(full).st_size) for parts, full in found]
        opener = lambda full: open(full, "rb")  # noqa: E731
    elif zipfile.is_zipfile(path):
        try:
            archive = zipfile.ZipFile(path)
        except (zipfile.BadZipFile, OSError) as err:
            raise SubmissionError(f"{path} is not a readable zip ({err})") from None
        entries = []
        for info in archive.infolist():
            kind = (info.external_attr >> 16) & 0o170000
            parts = _safe_parts(info.filename)
            if info.is_dir() or parts is None or kind not in (0, stat.S_IFREG):
                continue  # folders, paths that would leave the tree, links
            entries.append((parts, info, info.file_size))
        base = _base([parts for parts, _, _ in entries])
        opener = archive.open
    else:
        raise SubmissionError(f"{path} is neither a folder nor a zip")
    files, policy_bytes, policy_count = {}, 0, 0
    for parts, handle, size in entries:
        target = _wanted(parts, base)
        if target is None:
            continue
        if target in ASSIGNMENT_FILES:
            if size > SCRIPT_BYTES:
                raise SubmissionError(f"{target} holds {size} bytes, more than {SCRIPT_BYTES}")
        else:
            policy_bytes, policy_count = policy_bytes + size, policy_count + 1
            if policy_bytes > POLICY_BYTES or policy_count > POLICY_FILES:
                raise SubmissionError(f"policies/ holds more than {POLICY_BYTES // 2 ** 20} MB "
                                      f"or {POLICY_FILES} files")
        try:
            with opener(handle) as file:
                data = file.read(size + 1)
        except (OSError, zipfile.BadZipFile, RuntimeError) as err:  # RuntimeError: encrypted
            raise SubmissionError(f"cannot read {'/'.join(parts)} from {path} ({err})") from None
        if len(data) > size:
            raise SubmissionError(f"{'/'.join(parts)} in {path} is larger than it says")
        files[target] = data
    return files


@dataclass
class Staged:
    tree: str
    submitted: list[str] = field(default_factory=list)  # the assignment files it held
    missing: list[str] = field(default_factory=list)  # those it did not hold
    policy_files: int = 0
    changed: list[str] = field(default_factory=list)  # files not as the starter has them: code to run


def is_solution(root: str = ROOT) -> bool:
    """Whether `root` is the solution's tree (it holds the hidden checks), not a student's."""
    return os.path.isdir(os.path.join(root, "coursekit", "grader", "hidden"))


def stage_submission(submission: str, out_dir: str, root: str = ROOT) -> Staged:
    """The tree the sandbox runs: a fresh starter made from the solution at `root` (in a
    student's tree, which has no solution, a copy of its library), with the submission's
    five files and policies/ on it; readable by every user, writable by its owner."""
    if not os.path.exists(submission):
        raise SubmissionError(f"no submission at {submission}: give a folder or a .zip")
    files = read_submission(submission)
    if is_solution(root):
        from coursekit.starter import StarterError, make_starter

        try:
            make_starter(out_dir, root=root)
        except StarterError as err:
            raise SubmissionError(f"cannot make the starter to grade on: {err}") from None
    else:  # a student's tree: its library as it is (its own five files come with the submission)
        os.makedirs(out_dir)
        for name in ("carlo", "hri", "coursekit", "utils.py", "requirements.txt"):
            source = os.path.join(root, name)
            if os.path.isdir(source):
                shutil.copytree(source, os.path.join(out_dir, name),
                                ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
            else:
                shutil.copy2(source, os.path.join(out_dir, name))
    shutil.rmtree(os.path.join(out_dir, POLICIES_FOLDER), ignore_errors=True)
    changed = []  # the submitted files that are not the starter's own
    for target, data in sorted(files.items()):
        path = os.path.join(out_dir, *target.split("/"))
        os.makedirs(os.path.dirname(path), exist_ok=True)
        if os.path.lexists(path):
            with open(path, "rb") as file:
                if file.read() != data:
                    changed.append(target)
            os.remove(path)
        else:
            changed.append(target)
        with open(path, "wb") as file:
            file.write(data)
    for folder, dirs, names in os.walk(out_dir):
        os.chmod(folder, 0o755)
        for name in names:
            path = os.path.join(folder, name)
            if not os.path.islink(path):
                os.chmod(path, 0o644)
    submitted = [name for name in ASSIGNMENT_FILES if name in files]
    return Staged(out_dir, submitted, [n for n in ASSIGNMENT_FILES if n not in files],
                  sum(1 for name in files if name.startswith(POLICIES_FOLDER + "/")), changed)


# ---- the checks, group by group -----------------------------------------------------------
def group_files(module: str, hidden: bool = True) -> list[str]:
    paths = [os.path.join(CHECKS, module)]
    if hidden and os.path.isfile(os.path.join(HIDDEN, module)):
        paths.append(os.path.join(HIDDEN, module))
    return paths


def selected_groups(selectors: list[str] | None):
    """The groups (coursekit.checks.GROUPS) and part ids that `selectors` name: part ids,
    problems (2(ii)), files (train_il.py) or `policies`; all when None."""
    if not selectors:
        return list(GROUPS), None
    modules, chosen = [], set()
    from coursekit.checks.policies import POLICIES

    for selector in selectors:
        if selector == "policies" or selector in {number for *_, number in POLICIES}:
            chosen.add(selector)
            modules.append("test_policies.py")
            continue
        try:
            parts = select_parts(selector)
        except ValueError as err:
            raise ValueError(f"{err}, or the policies: 'policies' or their problems "
                             f"({', '.join(dict.fromkeys(number for *_, number in POLICIES))})") from None
        chosen.update(part.id for part in parts)
        modules += [module for number, _, module in GROUPS if number in {p.number for p in parts}]
    return [group for group in GROUPS if group[2] in modules], chosen


def run_group(files: list[str], tree: str, report: str, area: str, part_timeout: float,
              call_timeout: float, select: set[str] | None, log: str, isolation: str):
    """Run one group's checks in a process of its own; returns (outcomes by node id, a line
    saying why some did not run, or "")."""
    command = [sys.executable, "-m", "pytest", *files, "-q", "--no-header", "-p", "no:cacheprovider",
               "-p", "no:xdist", "-p", "coursekit.checks.report", "-o", "addopts=",
               "--rootdir", ROOT, "--report-json", report, "--submission", tree, "--staged",
               "--sandbox-base", area, "--call-timeout", f"{call_timeout:g}", "--isolation", isolation]
    if select:
        command += ["--select", ",".join(sorted(select))]
    # the checks need no plugin of the environment's (hypothesis, benchmark): importing them
    # would cost each group's process a second
    returncode = run_in_group(command, log, part_timeout, env={"PYTEST_DISABLE_PLUGIN_AUTOLOAD": "1"})
    why = ""
    if returncode is None:
        why = f"not graded: this part's checks took longer than {part_timeout:g} s (stopped)"
    outcomes = {}
    if os.path.exists(report):
        with open(report, encoding="utf-8") as file:
            outcomes = json.load(file)
    if not why and not outcomes:
        why = f"not graded: the checks' process ended with code {returncode} before any check ran"
    return outcomes, why


def run_in_group(command: list[str], log: str, timeout: float, started=None, env=None) -> int | None:
    """Run `command` in ROOT as the leader of a new process group (start_new_session), its
    output into the file `log`; its exit code, or None where it ran past `timeout` seconds.
    Whatever it started is killed with it either way (the whole group), so nothing it left
    runs on. `started`, if given, is called with the process (a caller that is interrupted
    kills it: apart from the terminal, it does not get the terminal's Ctrl-C). `env`, if
    given, adds to its environment (grade-all gives each grade a TMPDIR of its own). Where
    the system has no process groups (Windows), the process alone is killed: its plain
    workers end as their pipes close."""
    env = {**os.environ, "TF_CPP_MIN_LOG_LEVEL": "3", "PYTHONDONTWRITEBYTECODE": "1", **(env or {})}
    groups = hasattr(os, "killpg")
    with open(log, "wb") as output:
        process = subprocess.Popen(command, cwd=ROOT, env=env, stdin=subprocess.DEVNULL,
                                   stdout=output, stderr=subprocess.STDOUT,
                                   **({"start_new_session": True} if groups else {}))
        if started is not None:
            started(process)
        try:
            process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            pass
        finally:
            if groups:
                try:
                    os.killpg(process.pid, signal.SIGKILL)  # the process and its sandboxes
                except ProcessLookupError:
                    pass
                from coursekit.engine import remove_cgroups
                remove_cgroups(process.pid)  # its sandboxes' cgroups, left behind where it was killed
            elif process.poll() is None:
                process.kill()
        if process.returncode is None:  # still running at the timeout: killed above
            process.wait()
            return None
    return process.returncode


def protect_grader_tree():
    """As root under the setuid isolation, take the group's and others' permissions off
    this tree's folder and the hidden checks, so that the sandbox user reads neither the
    solution nor the checks. (Under bubblewrap the worker sees nothing of this tree.)"""
    if os.geteuid() != 0:
        return
    for path in (ROOT, HIDDEN):
        if os.path.isdir(path):
            mode = stat.S_IMODE(os.stat(path).st_mode)
            if mode & 0o077:
                os.chmod(path, mode & 0o700)


@dataclass
class Grade:
    results: dict
    lines: list[str]
    grader_errors: int = 0  # checks that could not run because of the grader itself


def choose_isolation(isolation: str | None, hidden: bool = True) -> tuple[str, list[str]]:
    """The isolation a grade uses (bubblewrap where it runs, else the setuid sandbox,
    unless `isolation` says) and, where it falls back, the lines that say so. Where neither
    can run (macOS, Windows), the visible checks alone (`hidden` false: a student's `check`
    of their own code) run in a plain process; a grade with hidden checks is refused
    (PreflightFailed), never run without isolation."""
    from coursekit.engine import bwrap_problem, setuid_problem

    problem = bwrap_problem()
    if isolation == "bwrap" and problem:
        raise PreflightFailed(f"--isolation bwrap: {problem}")
    unable = setuid_problem() if isolation == "setuid" or (isolation is None and problem) else None
    if unable and isolation is None and not hidden:
        return "plain", [f"{unable}: the visible checks ran the submission in a plain process, "
                         "without isolation"]
    if unable:
        cause = "--isolation setuid" if isolation else f"{problem}, and the setuid sandbox cannot run"
        raise PreflightFailed(f"{cause}: {unable}; grading needs Linux")
    if isolation is None and problem:
        return "setuid", [f"{problem}: the submission ran in the setuid sandbox instead", SETUID_WARNING]
    if isolation == "setuid":
        return "setuid", [SETUID_WARNING]
    return isolation or "bwrap", []


def uses_tensorflow(groups) -> bool:
    """Whether grading `groups` starts the TensorFlow worker."""
    return any(module not in NUMPY_GROUPS for _, _, module in groups)


def runs_submission_code(staged: Staged, groups, selection: set[str] | None) -> bool:
    """Whether grading `groups` (of the part ids `selection`, all where None) starts a
    worker: a selected part whose functions are written (not the starter's raise, read off
    the file), or submitted policies to drive. Where none is, no sandbox runs and the
    grader needs no check of it."""
    from coursekit.sandbox import unwritten_function
    from hri.parts import PARTS

    if not staged.changed:
        return False
    numbers = {number for number, _, _ in groups}
    if staged.policy_files and "policies" in numbers:
        return True
    return any(part.number in numbers and (selection is None or part.id in selection)
               and any(unwritten_function(staged.tree, part.file, name) is None for name in part.functions)
               for part in PARTS)


def check_grader(isolation: str | None = None, selectors: list[str] | None = None) -> str:
    """The preflight on its own, for a grade of many submissions (of the parts `selectors`
    names, all by default): on a tree staged from an empty submission (the starter, or a
    student's library). Returns the isolation it passed with; raises PreflightFailed."""
    isolation, _ = choose_isolation(isolation)
    groups, _ = selected_groups(selectors)
    with tempfile.TemporaryDirectory(prefix="coursekit-preflight-", ignore_cleanup_errors=True) as area:
        os.chmod(area, 0o711)
        empty = os.path.join(area, "empty")
        os.mkdir(empty)
        staged = stage_submission(empty, os.path.join(area, "tree"))
        return preflight(staged.tree, isolation=isolation, base=area,
                         grader_root=ROOT if is_solution() else None, tensorflow=uses_tensorflow(groups))


def grade(submission: str, *, part_timeout: float = PART_TIMEOUT, call_timeout: float = CALL_TIMEOUT,
          jobs: int = JOBS, selectors: list[str] | None = None, hidden: bool = True,
          isolation: str | None = None, check_first: bool = True) -> Grade:
    """Grade `submission` (a folder or a zip); the results and a summary to print. A
    submission that cannot be read scores 0 on every check, with the reason. Before any
    check, the preflight (`check_first`) runs the sandbox on the grader's own work; where
    it fails the grade is refused (PreflightFailed), never scored."""
    from coursekit.checks.report import chosen, collect

    start = time.monotonic()
    groups, selection = selected_groups(selectors)
    isolation, notes = choose_isolation(isolation, hidden)
    if hidden and isolation == "setuid":
        protect_grader_tree()
    # ignore_cleanup_errors: whatever a submission left in the area, results are written
    with tempfile.TemporaryDirectory(prefix="coursekit-grade-", ignore_cleanup_errors=True) as private, \
            tempfile.TemporaryDirectory(prefix="coursekit-sandbox-", ignore_cleanup_errors=True) as area:
        os.chmod(private, 0o700)  # the outcomes and logs: the grader's alone
        os.chmod(area, 0o711)  # the sandbox user passes through to the tree and its folder
        catalog = collect([path for _, _, module in groups for path in group_files(module, hidden)],
                          ROOT)
        if selection:
            catalog = [c for c in catalog if chosen(c["part"], c["number"], selection)]
        outcomes = {}
        try:
            staged = stage_submission(submission, os.path.join(area, "tree"))
        except SubmissionError as err:
            notes.append(f"not graded: {err}")
            outcomes = {c["nodeid"]: {"passed": False, "output": notes[-1]} for c in catalog}
        else:
            if check_first and runs_submission_code(staged, groups, selection):
                preflight(staged.tree, isolation=isolation, base=area,
                          grader_root=ROOT if is_solution() else None,
                          tensorflow=uses_tensorflow(groups))
            if staged.missing:
                notes.append(f"not in the submission (graded as the starter's): {', '.join(staged.missing)}")
            if not staged.policy_files:
                notes.append("the submission holds no policies/ folder")
            outcomes = run_groups(groups, catalog, staged.tree, private, area, part_timeout,
                                  call_timeout, selection, jobs, hidden, isolation)
    tests = [result_entry(check, outcomes[check["nodeid"]]) for check in catalog]
    score = sum(test["score"] for test in tests)
    total = sum(test["max_score"] for test in tests)
    grader_errors = sum(bool(outcomes[check["nodeid"]].get("grader_error")) for check in catalog)
    lines = [f"score {score:g} of {total:g}"] + summary_lines(tests) + notes
    if grader_errors:
        lines.insert(0, f"The grader could not run {grader_errors} check{'s' * (grader_errors > 1)} "
                        "(its own error, not yours): this is not your grade; staff regrade it.")
    results = {"score": round(score, 4), "execution_time": round(time.monotonic() - start, 1),
               "output": "\n".join(lines), "stdout_visibility": "hidden", "tests": tests}
    return Grade(results, lines, grader_errors)


def run_groups(groups, catalog, tree, private, area, part_timeout, call_timeout, selection, jobs,
               hidden, isolation) -> dict:
    """Every group's checks, `jobs` groups at a time: {node id: outcome} for each check of
    `catalog`, a check that did not run with why."""
    tasks, outcomes = {}, {}
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        for _, _, module in sorted(groups, key=lambda group: START_ORDER.index(group[2])):
            tag = module.removesuffix(".py")
            tasks[module] = pool.submit(run_group, group_files(module, hidden), tree,
                                        os.path.join(private, tag + ".json"), area, part_timeout,
                                        call_timeout, selection, os.path.join(private, tag + ".log"),
                                        isolation)
        for module, task in tasks.items():
            group_outcomes, why = task.result()
            for check in catalog:
                if os.path.basename(check["path"]) == module:
                    outcomes[check["nodeid"]] = group_outcomes.get(
                        check["nodeid"], {"passed": False, "output": why or "not run"})
    return outcomes


def earned_points(points: float, outcome: dict) -> float:
    """What a check's outcome earns of its `points`: all where it passed; where it failed,
    the share its outcome's "fraction" says (coursekit.checks.report.earned_fraction, which
    only a partial-credit check sets), to the hundredth of a point; else none."""
    if outcome.get("passed"):
        return points
    fraction = outcome.get("fraction")
    if isinstance(fraction, bool) or not isinstance(fraction, (int, float)) or not 0 < fraction <= 1:
        return 0.0
    return round(points * fraction, 2)


def result_entry(check: dict, outcome: dict) -> dict:
    """A check's entry in Gradescope's tests[]: a check that failed scores 0, or part of its
    points where it earned a fraction of them (Gradescope takes any score up to max_score)."""
    passed = bool(outcome.get("passed"))
    return {"name": (f"{check['part']}: " if check["part"] else "") + check["name"],
            "number": check["number"], "score": earned_points(check["points"], outcome),
            "max_score": check["points"], "status": "passed" if passed else "failed",
            "output": str(outcome.get("output", ""))[:2000],
            "visibility": HIDDEN_VISIBILITY if os.path.dirname(check["path"]) == HIDDEN else VISIBLE}


def part_label(test: dict) -> str:
    """The part id a results entry belongs to, or for a policy's check its problem."""
    head = test["name"].split(":")[0]
    return head if head in PART_IDS else test["number"]


def points_text(points: float) -> str:
    """Points as the summaries show them: 2, 1.84 (a sum of hundredths, without float noise)."""
    return f"{round(points, 2):g}"


def failed_text(tests: list[dict]) -> str:
    """What a part's line adds: ' (2 checks failed, 1 for part of its points)'."""
    failed = [test for test in tests if test["status"] == "failed"]
    if not failed:
        return ""
    text = f"{len(failed)} check{'s' * (len(failed) > 1)} failed"
    partial = sum(test["score"] > 0 for test in failed)
    if partial:
        text += f", {partial} for part of {'its' if partial == 1 else 'their'} points"
    return f" ({text})"


def part_rows(tests: list[dict]) -> dict[str, list[dict]]:
    """The results' entries by part (or problem, for the policies), in their order."""
    rows: dict[str, list[dict]] = {}
    for test in tests:
        rows.setdefault(part_label(test), []).append(test)
    return rows


def summary_lines(tests: list[dict]) -> list[str]:
    """One line per part (or problem, for the policies): its points (part of a check's
    included) and the checks it failed."""
    rows = part_rows(tests)
    width = max((len(key) for key in rows), default=0)
    return [f"{key:<{width}}  {points_text(sum(t['score'] for t in row))} of "
            f"{points_text(sum(t['max_score'] for t in row))}" + failed_text(row)
            for key, row in rows.items()]


def write_results(path: str, results: dict) -> str:
    def write(temporary):
        with open(temporary, "w", encoding="utf-8") as file:
            json.dump(results, file, indent=1)
            file.write("\n")
    return write_atomically(path, write, ".json")


def add_isolation_option(parser):
    parser.add_argument("--isolation", choices=("bwrap", "setuid"), default=None,
                        help="how the submission is isolated: bubblewrap's namespaces, or a "
                             "change of user (default: bubblewrap where it runs here; where "
                             "neither runs, the visible checks run in a plain process)")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    parser.add_argument("submission", metavar="SUBMISSION", help="a folder or a .zip")
    parser.add_argument("--out", default="results.json", help="where results.json goes (default: here)")
    parser.add_argument("--part-timeout", type=float, default=PART_TIMEOUT, metavar="S",
                        help=f"seconds one group of parts may take (default {PART_TIMEOUT:g})")
    parser.add_argument("--call-timeout", type=float, default=CALL_TIMEOUT, metavar="S",
                        help=f"seconds one call of the submission may take (default {CALL_TIMEOUT:g})")
    parser.add_argument("--jobs", type=int, default=JOBS, help=f"groups graded at once (default {JOBS})")
    parser.add_argument("--parts", default=None, metavar="P,Q",
                        help="grade only these parts: ids, problems (2(ii)), files or 'policies'")
    add_isolation_option(parser)
    parser.add_argument("--no-preflight", action="store_true",
                        help="skip the grader's check of itself (grade-all runs it once for a class)")
    args = parser.parse_args(argv)
    if not os.path.exists(args.submission):
        print(f"{PROG}: error: no submission at {args.submission}: give a folder or a .zip",
              file=sys.stderr)
        return 2
    try:
        selectors = args.parts.split(",") if args.parts else None
        selected_groups(selectors)
    except ValueError as err:
        print(f"{PROG}: error: --parts: {err}", file=sys.stderr)
        return 2
    try:
        result = grade(args.submission, part_timeout=args.part_timeout, call_timeout=args.call_timeout,
                       jobs=args.jobs, selectors=selectors, hidden=is_solution(), isolation=args.isolation,
                       check_first=not args.no_preflight)
    except PreflightFailed as err:
        print(f"{PROG}: error: not graded: {err}", file=sys.stderr)
        return 3
    try:
        write_results(args.out, result.results)
    except OSError as err:
        print(f"{PROG}: error: cannot write {args.out}: {err.strerror or err}", file=sys.stderr)
        return 2
    print("\n".join(result.lines))
    print(f"wrote {args.out}")
    if result.grader_errors:  # exit 4: the grade is written, but the grader must be looked at
        print(f"{PROG}: error: {result.grader_errors} checks could not run because of the grader; "
              f"their output in {args.out} says why", file=sys.stderr)
        return 4
    return 0


if __name__ == "__main__":
    sys.exit(main())
