"""The suite in a fresh virtual environment on a fresh clone, as a student sets it up: by
default the tests that run an interpreter of their own under a root-only home
(tests/conftest.py's locked_python), which a venv's linked interpreter is the test of.

    python -m bench.venv_suite                          # those three tests
    python -m bench.venv_suite --all                    # python -m pytest -q, everything
    python -m bench.venv_suite --with tests/conftest.py coursekit/grade.py   # uncommitted work too

The venv is made with --system-site-packages, so it has the packages of the interpreter
that runs this (pip installs nothing: seconds, not minutes); the clone is `git clone` of
this repository, which holds its committed files only (`--with` copies files of this tree
over it). Both are made in a temporary folder and removed at the end. Prints each step's
seconds and pytest's last line; exits with pytest's code. Not part of the suite: it runs
the suite.
"""
from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LOCKED_INTERPRETER_TESTS = (
    "tests/test_coursekit_grade.py::test_the_solution_scores_full_marks",
    "tests/test_coursekit_grade.py::test_mutations_lose_points_on_their_part_and_no_other",
    "tests/test_coursekit_sandbox.py::test_the_setuid_fallback_with_a_root_only_interpreter_is_refused_by_its_preflight",
)


def step(what: str, command: list[str], **kwargs) -> subprocess.CompletedProcess:
    """Run one step, print its seconds; a step that fails ends the bench with its output."""
    started = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, **kwargs)
    print(f"{what}: {time.perf_counter() - started:.1f} s", flush=True)
    if done.returncode != 0 and what != "pytest":
        raise SystemExit(f"bench.venv_suite: error: {what} failed (exit {done.returncode}): "
                         f"{(done.stderr or done.stdout).strip()[-500:]}")
    return done


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--all", action="store_true", help="the whole suite, not the three tests")
    parser.add_argument("--with", dest="extra", nargs="+", default=[], metavar="FILE",
                        help="files of this tree (relative to it) copied over the clone")
    args = parser.parse_args(argv)
    missing = [name for name in args.extra if not os.path.isfile(os.path.join(ROOT, name))]
    if missing:
        parser.error(f"--with: no such file in {ROOT}: {', '.join(missing)}")
    if shutil.which("git") is None:
        raise SystemExit("bench.venv_suite: error: git is not installed, and the bench clones with it")
    with tempfile.TemporaryDirectory(prefix="venv-suite-") as work:
        venv, clone = os.path.join(work, "venv"), os.path.join(work, "clone")
        step("venv", [sys.executable, "-m", "venv", "--system-site-packages", venv])
        step("clone", ["git", "clone", "--quiet", ROOT, clone])
        for name in args.extra:
            shutil.copy2(os.path.join(ROOT, name), os.path.join(clone, name))
        python = os.path.join(venv, "Scripts" if os.name == "nt" else "bin", "python")
        selection = [] if args.all else list(LOCKED_INTERPRETER_TESTS)
        done = step("pytest", [python, "-m", "pytest", "-q", "-p", "no:cacheprovider", *selection],
                    cwd=clone)
    lines = done.stdout.strip().splitlines()
    failures = [line for line in lines if line.startswith(("FAILED", "ERROR"))]
    print("\n".join(failures + lines[-1:]))
    return done.returncode


if __name__ == "__main__":
    sys.exit(main())
