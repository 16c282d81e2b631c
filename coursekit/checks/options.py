"""The options and fixtures that the visible and the hidden checks share (each folder's
conftest.py takes them from here, so either folder runs on its own or both together)."""
from __future__ import annotations

import os
import shutil
import tempfile

import pytest

from coursekit.sandbox import CALL_TIMEOUT, Sandbox


def add_options(parser):
    try:
        parser.addoption("--submission", default=None, metavar="PATH",
                         help="the submission to check: a folder or a .zip with the five "
                              "assignment files and policies/ (default: this tree)")
    except ValueError:  # the other folder's conftest added them already
        return
    parser.addoption("--staged", action="store_true",
                     help="--submission is a staged tree already (a starter with the "
                          "submission's files on it), as `python -m coursekit grade` makes")
    parser.addoption("--call-timeout", type=float, default=CALL_TIMEOUT, metavar="S",
                     help=f"seconds one call of the submission may take (default {CALL_TIMEOUT:g})")
    parser.addoption("--sandbox-base", default=None, metavar="DIR",
                     help="where the sandbox's own folders go (reachable by the sandbox user)")
    parser.addoption("--isolation", default=None, choices=("bwrap", "setuid", "plain"),
                     help="how the sandbox isolates the submission (default: bubblewrap where "
                          "it runs here, else setuid; plain, without isolation, for the "
                          "visible checks where neither runs)")


def add_marker(config):
    config.addinivalue_line("markers", "graded(points, part, number): a check's points, its part "
                                       "(hri.parts) and the handout's problem")


# The visible and the hidden folders each define these fixtures (a conftest's fixtures
# serve its own folder), so what they make is kept once per run, here: each is scoped to
# its package, and both packages get the same sandbox and tree.
_MADE = pytest.StashKey[dict]()


def _once(request, key, make, close=None):
    made = request.config.stash.setdefault(_MADE, {})
    if key not in made:
        made[key] = make()
        if close is not None:
            request.config.add_cleanup(lambda: close(made[key]))
    return made[key]


def _private_base():
    base = tempfile.mkdtemp(prefix="coursekit-")
    os.chmod(base, 0o711)  # the sandbox user may pass through to its own folder, not list
    return base


@pytest.fixture(scope="package")
def sandbox_base(request):
    given = request.config.getoption("--sandbox-base")
    if given:
        return given
    return _once(request, "base", _private_base, lambda base: shutil.rmtree(base, ignore_errors=True))


@pytest.fixture(scope="package")
def staged_tree(request, sandbox_base):
    """The tree the sandbox runs: the submission's files on a fresh starter."""
    from coursekit.grade import ROOT, SubmissionError, stage_submission

    path = request.config.getoption("--submission")
    if request.config.getoption("--staged"):
        return os.path.abspath(path)

    def stage():
        try:
            return stage_submission(path or ROOT, os.path.join(sandbox_base, "tree")).tree
        except SubmissionError as err:
            pytest.exit(f"--submission: {err}", returncode=2)
    return _once(request, "tree", stage)


def _sandbox(request, tree, base, tensorflow: bool):
    return _once(request, ("sandbox", tensorflow),
                 lambda: Sandbox(tree, tensorflow=tensorflow, base=base,
                                 call_timeout=request.config.getoption("--call-timeout"),
                                 isolation=request.config.getoption("--isolation")),
                 Sandbox.close)


@pytest.fixture(scope="package")
def sandbox(request, staged_tree, sandbox_base):
    """A worker with TensorFlow, for the networks, losses, training steps and policies."""
    return _sandbox(request, staged_tree, sandbox_base, tensorflow=True)


@pytest.fixture(scope="package")
def numpy_sandbox(request, staged_tree, sandbox_base):
    """A worker without TensorFlow (it starts in a fraction of the time), for the NumPy parts."""
    return _sandbox(request, staged_tree, sandbox_base, tensorflow=False)
