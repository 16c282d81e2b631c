"""A pytest plugin that writes each graded check's outcome to a JSON file, for the grader.

    python -m pytest ... -p coursekit.checks.report --report-json OUT.json

OUT.json maps each check's node id to {"passed": bool, "output": what the student reads}:
a failed check's message (no traceback), or the note a passed check recorded with
`record_property("note", ...)`. A failed check also says whether the grader is at fault
("grader_error"), decided by the type of its exception (`output_of`), never by its text.
A check whose `graded` mark says `partial_credit=True`, failed by its verdict, may also
hold "fraction", the share of its points it earns (`record_property("fraction", x)`, x in
[0, 1]). The check computes it in this process from what it measured; the submission's
code runs only in the sandbox and cannot set it.

`collect(paths)` lists the graded checks without running them, with their points, part,
problem and name.
"""
from __future__ import annotations

import json
import math
import os

import pytest

from carlo.files import write_atomically

OUTPUT_LIMIT = 1500  # characters of a check's output
GRADER_ERROR = "not graded: the grader's own error, not the submission's"
# The `graded` mark's keyword of a check that may pay part of its points, and the property
# that says how much
PARTIAL_CREDIT, FRACTION = "partial_credit", "fraction"


def pytest_addoption(parser):
    parser.addoption("--report-json", default=None, metavar="PATH",
                     help="write each check's outcome to PATH (JSON)")
    parser.addoption("--select", default=None, metavar="P,Q",
                     help="run only the checks of these parts (ids) or problems (2(iv)); "
                          "'policies' names every policy's check")


def chosen(part: str | None, number: str, selection: set[str]) -> bool:
    """Whether a check of `part` (None: a policy's) and problem `number` is in `selection`
    (part ids, problems, 'policies')."""
    return part in selection or number in selection or (part is None and "policies" in selection)


def pytest_collection_modifyitems(config, items):
    value = config.getoption("--select")
    if not value:
        return
    selection = set(value.split(","))
    marks = [item.get_closest_marker("graded") for item in items]
    keep = [item for item, mark in zip(items, marks) if mark is not None
            and chosen(mark.kwargs.get("part"), mark.kwargs.get("number"), selection)]
    dropped = [item for item in items if item not in keep]
    if dropped:
        config.hook.pytest_deselected(items=dropped)
        items[:] = keep


# The grader's own verdicts begin so; a submission's text that does is quoted (submitted_text)
RESERVED_PREFIXES = ("not graded",)


def submitted_text(text: str) -> str:
    """A message that carries the submission's words, never mistaken for the grader's own
    verdict: one that begins as the grader's do is marked as the submission's."""
    text = text.strip()
    if text.lower().startswith(RESERVED_PREFIXES):
        return f"the submission's own text: {text}"
    return text


def output_of(excinfo) -> tuple[str, bool]:
    """What a failed check says (its message, without a traceback), and whether the grader
    is at fault. That is decided by the exception's type, which only the grader's code sets:
    a check's verdict (CheckFailed, an assert) and a sandbox call that gave no answer
    (SandboxError) are the submission's; anything else raised in the check is the grader's
    own error. No text decides it: a submission's message that reads like the grader's is
    still the submission's."""
    from coursekit.checks.support import CheckFailed
    from coursekit.sandbox import SandboxError

    err = excinfo.value
    if isinstance(err, (CheckFailed, SandboxError)):
        return submitted_text(str(err))[:OUTPUT_LIMIT], False
    if isinstance(err, AssertionError):
        return submitted_text(str(err).split("\nassert ")[0])[:OUTPUT_LIMIT], False
    if excinfo.errisinstance(pytest.skip.Exception):
        return f"skipped: {err}".strip()[:OUTPUT_LIMIT], False
    # the check itself broke: say so rather than blame the submission
    return f"{GRADER_ERROR} ({type(err).__name__}: {err})".strip()[:OUTPUT_LIMIT], True


def earned_fraction(item, report, excinfo) -> float | None:
    """The share of its points that a failed check earns, or None (it earns 0): only a
    check whose `graded` mark says PARTIAL_CREDIT, failed by its own verdict (CheckFailed, not a sandbox call
    that gave no answer nor the grader's error), with a FRACTION it recorded, clipped to
    [0, 1]. A passed check earns all of its points."""
    from coursekit.checks.support import CheckFailed

    mark = item.get_closest_marker("graded")
    if mark is None or mark.kwargs.get(PARTIAL_CREDIT) is not True or excinfo is None \
            or not isinstance(excinfo.value, CheckFailed):
        return None
    values = [value for key, value in report.user_properties if key == FRACTION]
    if not values or isinstance(values[-1], bool) or not isinstance(values[-1], (int, float)) \
            or not math.isfinite(values[-1]):
        return None
    return min(max(float(values[-1]), 0.0), 1.0)


class Recorder:
    def __init__(self, path: str):
        self.path = path
        self.outcomes: dict[str, dict] = {}

    @pytest.hookimpl(hookwrapper=True)
    def pytest_runtest_makereport(self, item, call):
        outcome = yield
        report = outcome.get_result()
        if report.when == "call" and report.passed:
            notes = [value for key, value in report.user_properties if key == "note"]
            self.outcomes[item.nodeid] = {"passed": True, "output": "; ".join(map(str, notes))[:OUTPUT_LIMIT]}
        elif (report.failed or report.skipped) and item.nodeid not in self.outcomes:
            if call.excinfo is not None:
                output, grader_error = output_of(call.excinfo)
            else:  # a setup or teardown that failed with no exception of its own: the grader's
                output, grader_error = f"{GRADER_ERROR} ({report.when} failed)", True
            self.outcomes[item.nodeid] = {"passed": False, "output": output,
                                          "grader_error": grader_error}
            fraction = earned_fraction(item, report, call.excinfo) if report.when == "call" else None
            if fraction:
                self.outcomes[item.nodeid][FRACTION] = fraction
        elif report.failed:  # a check that passed, then failed in its teardown
            self.outcomes[item.nodeid]["passed"] = False
        else:
            return
        self._write()  # after every check: a part killed at its limit keeps what it did

    def _write(self):
        def write(path):
            with open(path, "w", encoding="utf-8") as file:
                json.dump(self.outcomes, file, indent=1)
        write_atomically(self.path, write, ".json")


def pytest_configure(config):
    path = config.getoption("--report-json")
    if path:
        config.pluginmanager.register(Recorder(os.path.abspath(path)), "coursekit-report")


# ---- the list of graded checks -------------------------------------------------------------
class Collector:
    def __init__(self):
        self.checks = []

    def pytest_collection_modifyitems(self, items):
        for item in items:
            mark = item.get_closest_marker("graded")
            if mark is None:
                continue
            doc = (item.obj.__doc__ or item.name).strip().splitlines()[0]
            params = getattr(getattr(item, "callspec", None), "params", {})
            self.checks.append({"nodeid": item.nodeid, "points": float(mark.kwargs["points"]),
                                "part": mark.kwargs.get("part"), "number": mark.kwargs.get("number"),
                                "name": doc.format(**params), "path": str(item.path)})


def collect(paths, rootdir: str) -> list[dict]:
    """The graded checks in `paths` (files or folders), in their order, without running any."""
    import contextlib
    import io

    from unittest import mock

    collector = Collector()
    # no plugin of the environment's (hypothesis, benchmark): the checks need none
    with contextlib.redirect_stdout(io.StringIO()), \
            mock.patch.dict(os.environ, {"PYTEST_DISABLE_PLUGIN_AUTOLOAD": "1"}):
        code = pytest.main(["--collect-only", "-q", "-p", "no:cacheprovider", "-p", "no:xdist",
                            "-o", "addopts=", "--rootdir", rootdir, *paths], plugins=[collector])
    if code not in (0, pytest.ExitCode.NO_TESTS_COLLECTED):
        raise RuntimeError(f"the checks in {', '.join(paths)} could not be collected (pytest exit {code})")
    return collector.checks
