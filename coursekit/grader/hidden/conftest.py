"""The hidden checks take the visible checks' options and fixtures (coursekit.checks.options)."""
from coursekit.checks.options import (add_marker, add_options, numpy_sandbox,  # noqa: F401
                                      sandbox, sandbox_base, staged_tree)


def pytest_addoption(parser):
    add_options(parser)


def pytest_configure(config):
    add_marker(config)
