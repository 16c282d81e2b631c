"""The checks' options and fixtures: the submission, staged, and the sandbox that runs it.

    python -m pytest coursekit/checks --submission DIR_OR_ZIP [--call-timeout S]

`--submission` is a folder or a zip holding the five assignment files and policies/
(default: this tree, a student's own). It is staged onto a fresh starter (coursekit.grade)
before anything runs; `--staged` says the path is such a staged tree already (the grader
stages once for all its part processes).
"""
from __future__ import annotations

from coursekit.checks.options import (add_marker, add_options, numpy_sandbox,  # noqa: F401
                                      sandbox, sandbox_base, staged_tree)


def pytest_addoption(parser):
    add_options(parser)


def pytest_configure(config):
    add_marker(config)
