"""The errors the library raises for the scripts to report, and the one place that turns
them into what a user sees: `<script>: error: <message>` on stderr and an exit code.

The library never ends the process; a script runs its main body under `reported` (or
calls `exit_on`) so that a problem the user can fix reads as one line, not a traceback.
"""
from __future__ import annotations

import contextlib
import os
import sys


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


@contextlib.contextmanager
def reported():
    """`with reported(): main()` turns a UserError or Stopped into its line and exit code."""
    try:
        yield
    except (UserError, Stopped) as err:
        exit_on(err)
