"""The errors the library raises for the scripts to report, and the one place that turns
them into what a user sees: `<script>: error: <message>` on stderr and an exit code.

The library never ends the process; a script runs its main body under `reported` (or
calls `exit_on`) so that a problem the user can fix reads as one line, not a traceback.
In the student's starter, a part not yet written reads as one line too, with exit code 3
(UNFILLED_PART_CODE).
"""
from __future__ import annotations

import contextlib
import os
import sys

# The exit code of a script that stops at a part of the assignment not yet written: apart
# from 1 (a run that failed) and 2 (a usage error), so that a caller can tell them apart.
UNFILLED_PART_CODE = 3


class UserError(Exception):
    """A problem the user can fix (a missing file, a bad value, a diverged run): the script
    prints `<script>: error: <message>` and exits with `code` (2 by default, as argparse
    does for usage errors)."""

    def __init__(self, message: str, code: int = 2):
        super().__init__(message)
        self.code = code


class Stopped(Exception):
    """Work stopped on request (Ctrl-C, SIGTERM) after saving what it had: the script
    prints `message` as it is and exits with `code` (128 + the signal's number, as shells
    report: 130 after Ctrl-C, 143 after SIGTERM)."""

    def __init__(self, message: str, code: int):
        super().__init__(message)
        self.code = code


def script_name() -> str:
    return os.path.basename(sys.argv[0]) or "python"


def error_line(err: Exception, script: str | None = None) -> str:
    """What a script prints for `err`: a Stopped's message as it is, anything else as
    `<script>: error: <message>` (`script`: the running script's name by default)."""
    if isinstance(err, Stopped):
        return str(err)
    return f"{script or script_name()}: error: {err}"


def exit_on(err: Exception):
    """Report `err` as the scripts do and end the process."""
    print(error_line(err), file=sys.stderr)
    sys.exit(getattr(err, "code", 2))


def fail(message: str, code: int = 2):
    """A script's shorthand for `exit_on(UserError(message, code))`."""
    exit_on(UserError(message, code))


def unfilled_line(error: BaseException) -> str | None:
    """What a script says where `error` is the starter's NotImplementedError of a part not
    yet written (`Problem 2(ii) is not filled in yet: ...`), else None."""
    from hri.parts import unfilled_part

    found = unfilled_part(error)
    if found is None:
        return None
    part, function = found
    return (f"Problem {part.number} is not filled in yet: {function} in {part.file} "
            f"(part {part.id}: write it in the frame \"Your code starts here\")")


@contextlib.contextmanager
def reported():
    """`with reported(): main()` turns a UserError or Stopped into its line and exit code,
    and a part of the starter not yet written into its line and UNFILLED_PART_CODE. Any
    other exception, a NotImplementedError of another origin included, goes on as it is."""
    try:
        yield
    except (UserError, Stopped) as err:
        exit_on(err)
    except NotImplementedError as err:
        line = unfilled_line(err)
        if line is None:
            raise
        exit_on(UserError(line, UNFILLED_PART_CODE))
