"""`python -m coursekit check [PART]`: the grader's visible checks, on your own files.

Run it in your tree (the starter with your work in it). It grades the five assignment files
and policies/ as they are now, the way `python -m coursekit grade` does (each part in a
process of its own, your code in a sandbox), with the checks that ship with the starter,
and prints each part's points and what each failed check found. PART narrows it to one part
(its id: il_loss), one problem (2(ii)), one file (train_il.py) or `policies`.

The grader runs more checks than these (hidden until the due date), and runs your policies
on seeds of its own.
"""
from __future__ import annotations

import argparse
import sys

from coursekit.grade import (CALL_TIMEOUT, PART_TIMEOUT, ROOT, PreflightFailed, add_isolation_option,
                             grade, part_rows, points_text, selected_groups)

PROG = "python -m coursekit check"


def report_lines(tests: list[dict]) -> list[str]:
    """Each part's points, then each failed check of it with what it found and, where it
    earned part of its points, how many."""
    parts = part_rows(tests)
    width = max((len(label) for label in parts), default=0)
    lines = []
    for label, checks in parts.items():
        got = sum(check["score"] for check in checks)
        most = sum(check["max_score"] for check in checks)
        lines.append(f"{label:<{width}}  {points_text(got)} of {points_text(most)}")
        for check in checks:
            if check["status"] != "passed":
                earned = (f" ({points_text(check['score'])} of {points_text(check['max_score'])} points)"
                          if check["score"] > 0 else "")
                lines.append(f"    failed: {check['name'].removeprefix(label + ': ')}{earned}")
                if check["output"]:
                    lines.append(f"        {check['output']}")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    parser.add_argument("part", nargs="?", metavar="PART",
                        help="one part: its id (il_loss), its problem (2(ii)), its file "
                             "(train_il.py), or 'policies'; default: every part")
    parser.add_argument("--call-timeout", type=float, default=CALL_TIMEOUT, metavar="S",
                        help=f"seconds one call of your code may take (default {CALL_TIMEOUT:g})")
    add_isolation_option(parser)
    args = parser.parse_args(argv)
    selectors = [args.part] if args.part else None
    try:
        selected_groups(selectors)
    except ValueError as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 2
    try:
        result = grade(ROOT, part_timeout=PART_TIMEOUT, call_timeout=args.call_timeout,
                       selectors=selectors, hidden=False, isolation=args.isolation)
    except PreflightFailed as err:
        print(f"{PROG}: error: the checks cannot run here: {err}", file=sys.stderr)
        return 3
    tests = result.results["tests"]
    print("\n".join(report_lines(tests)))
    score = sum(test["score"] for test in tests)
    total = sum(test["max_score"] for test in tests)
    print(f"Visible checks: {points_text(score)} of {points_text(total)} points. The grader adds "
          "hidden checks and runs your policies on seeds of its own.")
    return 0 if all(test["status"] == "passed" for test in tests) else 1


if __name__ == "__main__":
    sys.exit(main())
