"""`python -m coursekit submit`: submission.zip, the five assignment files and policies/.

Run in the assignment's folder, it zips what the course's make_submission.sh zips: the five
files a student fills in and every file under policies/ (the trained policies and their
logs), under the same names. It says what the zip holds, which parts still hold the
starter's raise, and what is missing; the zip is written beside its final name and renamed
onto it, so an older submission.zip is replaced whole or not at all.

Exit codes: 0 the zip is written (a warning on stderr names each assignment file it lacks,
and says so where it holds no policies/); 2 nothing written (no assignment file and no
policy here, or the zip cannot be written).
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import zipfile

from coursekit.markers import unwritten_parts
from hri.parts import ASSIGNMENT_FILES

PROG = "python -m coursekit submit"
SUBMISSION = "submission.zip"
POLICY_DIR = "policies"


def submission_files(root: str) -> tuple[list[str], list[str]]:
    """(the paths under `root` that a submission holds, relative and with '/'; the assignment
    files missing). A name starting with '.' (an unfinished atomic write) and caches are
    left out of policies/."""
    files = [name for name in ASSIGNMENT_FILES if os.path.isfile(os.path.join(root, name))]
    missing = [name for name in ASSIGNMENT_FILES if name not in files]
    for folder, subfolders, names in os.walk(os.path.join(root, POLICY_DIR)):
        subfolders[:] = sorted(d for d in subfolders if not d.startswith(".") and d != "__pycache__")
        for name in sorted(names):
            if not name.startswith("."):
                files.append(os.path.relpath(os.path.join(folder, name), root).replace(os.sep, "/"))
    return files, missing


def write_submission(root: str, out: str, files: list[str]):
    """Zip `files` (relative to `root`) into `out`, atomically."""
    out = os.path.abspath(out)
    handle, partial = tempfile.mkstemp(prefix=f".{os.path.basename(out)}.", suffix=".tmp",
                                       dir=os.path.dirname(out))
    os.close(handle)
    try:
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as archive:
            for name in files:
                archive.write(os.path.join(root, name), name)
        os.chmod(partial, 0o644)
        os.replace(partial, out)
    except BaseException:
        os.remove(partial)
        raise


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    parser.add_argument("--root", default=".",
                        help="the assignment's folder (default: the current one)")
    parser.add_argument("--out", default=None,
                        help=f"the zip to write (default: {SUBMISSION} in the assignment's folder)")
    args = parser.parse_args(argv)
    root = os.path.abspath(args.root)
    out = args.out or os.path.join(root, SUBMISSION)
    files, missing = submission_files(root)
    policies = [name for name in files if name.startswith(POLICY_DIR + "/")]
    if not files:
        print(f"{PROG}: error: nothing to submit in {root}: none of {', '.join(ASSIGNMENT_FILES)} "
              f"and no {POLICY_DIR}/ (run it in the assignment's folder)", file=sys.stderr)
        return 2
    try:
        write_submission(root, out, files)
    except OSError as err:  # a file it cannot read, a folder it may not write
        print(f"{PROG}: error: cannot write {out}: {err}", file=sys.stderr)
        return 2

    assignment = [name for name in files if name in ASSIGNMENT_FILES]
    print(f"wrote {os.path.relpath(out)}: {', '.join(assignment) or 'no assignment file'}"
          + (f" and {POLICY_DIR}/ ({len(policies)} files)" if policies else ""))
    for name in policies:
        print(f"  {name}")
    unwritten = []
    for name in assignment:
        with open(os.path.join(root, name), encoding="utf-8", errors="replace") as file:
            unwritten += [part.id for part, _ in unwritten_parts(file.read(), name)]
    if unwritten:
        unwritten = list(dict.fromkeys(unwritten))  # a part of two functions counts once
        print(f"note: {len(unwritten)} parts still raise the starter's NotImplementedError: "
              f"{', '.join(unwritten)}", file=sys.stderr)
    for name in missing:
        print(f"{PROG}: warning: {name} is missing: the zip holds no {name}", file=sys.stderr)
    if not policies:
        print(f"{PROG}: warning: no policies in {POLICY_DIR}/: the zip holds none, and the "
              "grader scores the success rates of your trained policies (train them with "
              "train_il.py, train_ildist.py and train_coil.py)", file=sys.stderr)
    return 0  # the zip is written; the warnings above say what it lacks


if __name__ == "__main__":
    sys.exit(main())
