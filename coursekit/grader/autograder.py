"""`python -m coursekit autograder OUT.zip`: Gradescope's autograder for this assignment.

The zip is for staff only, never for students: it holds the solution and the hidden checks.
It holds, at its root, what Gradescope runs:
- `setup.sh`: installs bubblewrap, Python 3.11+ where the image lacks it, a virtual environment in
  /autograder/venv and `requirements-pinned.txt` into it: every package that
  requirements.txt needs, pinned to the version installed where the zip was built;
- `run_autograder`: makes the grader's tree (/autograder/source) and the results folder
  root's alone, then `python -m coursekit grade /autograder/submission --out
  /autograder/results/results.json`;
- the grader: this solution's assignment files (the starter is made from them at each
  grade), the library (the project's bars in hri/targets.py among it), the simulator, the
  data, the kit with its visible and hidden checks, and the grader's networks (the ILDIST
  policies that the hidden Problem 4 checks drive with).

Choose an Ubuntu 22.04 or 24.04 base image on Gradescope.
"""
from __future__ import annotations

import argparse
import os
import re
import stat
import sys
import zipfile

from carlo.files import write_atomically
from coursekit.environment import required_distributions
from coursekit.grade import ROOT
from coursekit.grader.hidden.grader import HUMAN_MODELS, INTENT_NETWORKS
from coursekit.starter import COPIED
from hri.parts import ASSIGNMENT_FILES
from utils import goals

PROG = "python -m coursekit autograder"
LEFT_OUT = re.compile(r"(^|/)(__pycache__|\.pytest_cache)(/|$)|\.pyc$|\.tmp")
# The pytest settings the checks run with (rootdir, pythonpath). The project's bars that the
# hidden checks hold a submission's policies to come with hri (hri/targets.py).
EXTRA = ("pyproject.toml",)

SETUP = """#!/usr/bin/env bash
# Gradescope runs this once, as root, when the autograder is built.
set -euo pipefail
cd /autograder/source
python=""
for candidate in python3.13 python3.12 python3.11; do
    if command -v "$candidate" > /dev/null; then python="$candidate"; break; fi
done
if [ -z "$python" ]; then  # Ubuntu 22.04 ships 3.10: Keras 3.13 needs 3.11
    apt-get update
    apt-get install -y software-properties-common
    add-apt-repository -y ppa:deadsnakes/ppa
    apt-get update
    apt-get install -y python3.11 python3.11-venv
    python=python3.11
fi
apt-get update || true
apt-get install -y "${python}-venv" || true
# bubblewrap isolates each submission (coursekit.engine); without it the grade says so and
# falls back to changing user
apt-get install -y bubblewrap || true
"$python" -m venv /autograder/venv
/autograder/venv/bin/pip install --no-cache-dir --upgrade pip
/autograder/venv/bin/pip install --no-cache-dir -r requirements-pinned.txt
"""

RUN = """#!/usr/bin/env bash
# Gradescope runs this for each submission, as root: the submission is in
# /autograder/submission and the results go to /autograder/results/results.json.
set -uo pipefail
cd /autograder/source
chmod 700 /autograder/source            # the solution and the hidden checks: root's alone
mkdir -p /autograder/results
chmod 755 /autograder/results           # the sandbox user may not write the results
export TF_CPP_MIN_LOG_LEVEL=3
exec /autograder/venv/bin/python -m coursekit grade /autograder/submission \\
    --out /autograder/results/results.json
"""


def pinned_requirements(path: str) -> list[str]:
    """`name==version` for every installed distribution that requirements.txt needs, its
    dependencies included (as pip freeze would list them, for those alone)."""
    found = required_distributions(path)
    return [f"{found[name].metadata['Name']}=={found[name].version}" for name in sorted(found)]


def grader_files(root: str = ROOT) -> list[str]:
    """The grader's files, relative to `root`: what the starter is made from, the kit
    (hidden checks included) and the grader's networks."""
    networks = [os.path.join(INTENT_NETWORKS, f"intersection_{goal}_ILDIST.keras")
                for goal in goals["intersection"]]
    networks += [os.path.join(HUMAN_MODELS, f"lanechange_{goal}_ILDIST.keras")
                 for goal in goals["lanechange"]]
    names = []
    for name in COPIED + ASSIGNMENT_FILES + EXTRA:
        path = os.path.join(root, name)
        if os.path.isdir(path):
            for folder, dirs, files in os.walk(path):
                dirs.sort()
                names += [os.path.relpath(os.path.join(folder, f), root) for f in sorted(files)]
        elif os.path.isfile(path):
            names.append(name)
    names += [os.path.relpath(path, root) for path in networks]
    return [name for name in dict.fromkeys(names) if not LEFT_OUT.search(name.replace(os.sep, "/"))]


def build(out: str, root: str = ROOT) -> list[str]:
    """Write the autograder zip to `out`, atomically; returns the names it holds."""
    pins = pinned_requirements(os.path.join(root, "requirements.txt"))
    files = grader_files(root)
    missing = [name for name in files if not os.path.isfile(os.path.join(root, name))]
    if missing:
        raise ValueError(f"the grader's files are missing: {', '.join(missing)}")

    def write(path):
        with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
            for name, text in (("setup.sh", SETUP), ("run_autograder", RUN)):
                info = zipfile.ZipInfo(name, date_time=(2024, 1, 1, 0, 0, 0))
                info.external_attr = (stat.S_IFREG | 0o755) << 16
                archive.writestr(info, text, zipfile.ZIP_DEFLATED)
            archive.writestr("requirements-pinned.txt",
                             "# pip freeze of what requirements.txt needs, where this autograder "
                             "was built\n" + "\n".join(pins) + "\n")
            for name in files:
                archive.write(os.path.join(root, name), name.replace(os.sep, "/"))
    write_atomically(out, write, ".zip")
    return ["setup.sh", "run_autograder", "requirements-pinned.txt"] + files


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    parser.add_argument("out", metavar="OUT.zip", help="the autograder zip to write")
    args = parser.parse_args(argv)
    if not args.out.endswith(".zip"):
        print(f"{PROG}: error: {args.out}: the autograder is a .zip (Gradescope asks for one)",
              file=sys.stderr)
        return 2
    try:
        names = build(args.out)
    except (ValueError, OSError) as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 2
    print(f"wrote {args.out}: setup.sh, run_autograder, requirements-pinned.txt and {len(names) - 3} "
          "files of the grader; upload it as the assignment's autograder (Ubuntu base image)")
    print("for staff only: it holds the solution and the hidden checks; never give it to "
          "students or publish it (students get the starter: python -m coursekit starter OUT)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
