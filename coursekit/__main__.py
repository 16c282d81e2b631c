"""`python -m coursekit COMMAND [ARGS]`: runs the kit's command COMMAND (`--help` lists them)."""
from __future__ import annotations

import importlib
import sys

PROG = "python -m coursekit"
# Each command and the module whose main(argv) runs it; a module missing from this copy of
# the kit (the starter ships no coursekit/grader/) is said in one line.
COMMANDS = {
    "starter": ("coursekit.starter", "write the student's starter from the solution: starter OUT"),
    "check": ("coursekit.check", "run the visible checks on your files: check [PART]"),
    "submit": ("coursekit.submit", "zip the five assignment files and policies/ into submission.zip"),
    "grade": ("coursekit.grade", "grade a submission: grade SUBMISSION --out results.json"),
    "grade-all": ("coursekit.grader.grade_all", "grade a class: grade-all SUBMISSIONS --out DIR [--jobs N]"),
    "autograder": ("coursekit.grader.autograder",
                   "build Gradescope's autograder, for staff only (it holds the solution): autograder OUT.zip"),
}


def usage() -> str:
    width = max(map(len, COMMANDS))
    return "\n".join([f"usage: {PROG} COMMAND [ARGS]", "", "commands:"]
                     + [f"  {name:<{width}}  {text}" for name, (_, text) in COMMANDS.items()])


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(usage(), file=sys.stdout if argv else sys.stderr)
        return 0 if argv else 2
    command, rest = argv[0], argv[1:]
    if command not in COMMANDS:
        print(f"{PROG}: error: unknown command {command!r}: choose one of "
              f"{', '.join(COMMANDS)}", file=sys.stderr)
        return 2
    module_name = COMMANDS[command][0]
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as err:
        # The command's module or its package missing (the starter has no coursekit/grader/);
        # a module that it imports missing is not ours to hide.
        if not (err.name and (module_name + ".").startswith(err.name + ".")):
            raise
        side = (" (the grader's side, coursekit/grader/, which a student's tree leaves out)"
                if module_name.startswith("coursekit.grader.") else "")
        print(f"{PROG}: error: the command {command!r} is not in this copy of the kit"
              f"{side}: {module_name.replace('.', '/')}.py is missing", file=sys.stderr)
        return 2
    return module.main(rest)


if __name__ == "__main__":
    sys.exit(main())
