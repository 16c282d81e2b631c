"""`python -m coursekit starter OUT`: the student's tree, made from the solution.

The five assignment files are written with every marked part replaced by the course's frame
and a raise (coursekit.markers); the simulator, the library, the data, the scripts that
need no part written and the kit's student commands are copied as they are; the README is
the starter's own (templates/STARTER_README.md, with the table of parts). Left out: the
trained policies, the written answers, the reports, the benches, our test suite (it tests
the solution, so on a starter it would fail at every part) and the grader's hidden checks.

`make_starter(out_dir, root=...)` is the same as a function: the grader builds a fresh
starter with it and copies a submission's files onto it.
"""
from __future__ import annotations

import argparse
import os
import shutil
import stat
import sys
import tempfile

from coursekit.markers import MarkerError, marker_lines, starter_text
from hri.parts import ASSIGNMENT_FILES, PART_IDS, PARTS

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PROG = "python -m coursekit starter"
# What the starter holds besides the five assignment files, as it is in the solution.
# train_dagger.py trains train_il.py's network, so until Problem 2(ii) is written it stops
# with the line that names the part; afterwards it runs as in the solution.
COPIED = ("carlo", "hri", "data", "coursekit", "utils.py", "play.py", "collect_data.py",
          "test_il.py", "test_ildist.py", "test_coil.py", "train_dagger.py", "requirements.txt",
          ".gitignore")
# Of coursekit/, what a student's tree must not hold: the grader's side (its hidden checks
# and expected answers, grading a class, the autograder's builder).
KIT_LEFT_OUT = ("grader",)
NOT_COPIED = shutil.ignore_patterns("__pycache__", "*.pyc", ".pytest_cache", "*.tmp", ".*.tmp*")
README_TEMPLATE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "templates",
                               "STARTER_README.md")
TABLE_PLACEHOLDER = "<!-- the table of parts -->"


class StarterError(ValueError):
    """A starter that cannot be made (a bad marker, an output folder in use); one line."""


def make_starter(out_dir: str, root: str = ROOT, blank: set[str] | None = None) -> str:
    """Write the student's starter made from the solution at `root` into `out_dir`, which
    must not exist or be empty; returns its absolute path.

    `blank`: the ids of the parts to replace by the frame (default: every part); the other
    parts keep the solution's lines, as a grader's test of one blank part wants. The tree is
    built in a folder beside `out_dir` and renamed onto it, so `out_dir` is either the whole
    starter or untouched. Raises StarterError (a bad marker, with its file and line; a
    missing file of the solution; `out_dir` in use).
    """
    out_dir = os.path.abspath(out_dir)
    if blank is not None:
        unknown = sorted(set(blank) - set(PART_IDS))
        if unknown:
            raise StarterError(f"unknown parts {', '.join(unknown)}: the parts are "
                               f"{', '.join(PART_IDS)}")
    if os.path.lexists(out_dir) and not (os.path.isdir(out_dir) and not os.listdir(out_dir)):
        raise StarterError(f"{out_dir} exists and is not an empty folder: give a new one")
    for name in COPIED + ASSIGNMENT_FILES:
        if not os.path.lexists(os.path.join(root, name)):
            raise StarterError(f"{os.path.join(root, name)} is missing: is {root} the solution's tree?")
    # Every file's markers are read before anything is written: a bad one leaves no trace.
    texts = {}
    try:
        for name in ASSIGNMENT_FILES:
            with open(os.path.join(root, name), encoding="utf-8") as file:
                texts[name] = starter_text(file.read(), name, blank)
    except MarkerError as err:
        raise StarterError(str(err)) from None

    parent = os.path.dirname(out_dir)
    os.makedirs(parent, exist_ok=True)
    building = tempfile.mkdtemp(prefix=f".{os.path.basename(out_dir)}.", suffix=".tmp", dir=parent)
    try:
        for name in COPIED:
            _copy(os.path.join(root, name), os.path.join(building, name))
        for name in KIT_LEFT_OUT:
            path = os.path.join(building, "coursekit", name)
            if os.path.isdir(path):
                shutil.rmtree(path)
            elif os.path.lexists(path):
                os.remove(path)
        for name, text in texts.items():
            _write(os.path.join(building, name), text)
        _write(os.path.join(building, "README.md"), starter_readme())
        _refuse_stray_markers(building)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(building, 0o777 & ~umask)  # mkdtemp's folder is private; the starter is not
        os.replace(building, out_dir)  # onto a new name or an empty folder, in one step
    except BaseException:
        shutil.rmtree(building, ignore_errors=True)
        raise
    return out_dir


def starter_readme() -> str:
    """The starter's README.md: the template with the table of parts filled in."""
    with open(README_TEMPLATE, encoding="utf-8") as file:
        template = file.read()
    if TABLE_PLACEHOLDER not in template:
        raise StarterError(f"{README_TEMPLATE} has no {TABLE_PLACEHOLDER!r} for the table of parts")
    rows = ["| part | problem | file | function | what to write |", "|---|---|---|---|---|"]
    rows += [f"| `{part.id}` | {part.number} | `{part.file}` | "
             f"{', '.join(f'`{name}`' for name in part.functions)} | "
             f"{_table_cell(part.description)} |" for part in PARTS]
    return template.replace(TABLE_PLACEHOLDER, "\n".join(rows))


def _table_cell(text: str) -> str:
    return text.replace("|", "\\|")  # a bare | would end the cell: P(g | o, a)


def _copy(source: str, target: str):
    if os.path.isdir(source):
        shutil.copytree(source, target, ignore=NOT_COPIED, symlinks=True)
    else:
        shutil.copy2(source, target)


def _write(path: str, text: str):
    with open(path, "w", encoding="utf-8") as file:
        file.write(text)
    os.chmod(path, os.stat(path).st_mode | stat.S_IRUSR | stat.S_IRGRP | stat.S_IROTH)


def _refuse_stray_markers(tree: str):
    """A marker in a copied file means solution lines that the starter would hand out."""
    for folder, _, files in os.walk(tree):
        for name in sorted(files):
            if not name.endswith(".py"):
                continue
            path = os.path.join(folder, name)
            relative = os.path.relpath(path, tree)
            if relative in ASSIGNMENT_FILES:
                continue
            with open(path, encoding="utf-8", errors="replace") as file:
                try:
                    found = marker_lines(file.read(), relative)
                except MarkerError as err:
                    raise StarterError(str(err)) from None
            if found:
                raise StarterError(f"{relative}:{min(found)}: a solution marker outside the "
                                   "assignment's files: the starter would hand out its lines")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    parser.add_argument("out", metavar="OUT", help="the folder to write (new, or empty)")
    parser.add_argument("--root", default=ROOT, help="the solution's tree (default: this one)")
    args = parser.parse_args(argv)
    try:
        out = make_starter(args.out, args.root)
    except StarterError as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:  # a full disk, a folder it may not write: nothing is left behind
        print(f"{PROG}: error: cannot write the starter to {args.out}: {err}", file=sys.stderr)
        return 1
    print(f"wrote the starter to {out}: {len(PARTS)} parts to fill in, in "
          f"{', '.join(ASSIGNMENT_FILES)} (its README.md lists them)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
