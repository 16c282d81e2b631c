"""The grader's environment: what requirements.txt installs, and nothing else.

The autograder pins these distributions (coursekit.grader.autograder); the worker refuses to
import any other top-level module (`guard_imports`), so that a submission which reaches for
a package the grader lacks (scipy, tensorflow_probability) fails the same way in a
student's `python -m coursekit check` as on the grader, with a message that says why. The
five files may import the standard library, those distributions, the assignment's library
(carlo, hri, utils) and one another; never the course kit, whose worker and checks are the
grader's.
"""
from __future__ import annotations

import importlib.abc
import os
import sys


def requirement_names(path: str) -> list[str]:
    """The distribution names that requirements.txt asks for."""
    from packaging.requirements import Requirement

    names = []
    with open(path, encoding="utf-8") as file:
        for line in file:
            line = line.split("#")[0].strip()
            if line:
                names.append(Requirement(line).name)
    return names


def required_distributions(path: str) -> dict:
    """{canonical name: installed distribution} of everything requirements.txt needs, its
    dependencies included (as pip would install them, for those alone). Raises ValueError
    for one that is not installed here."""
    from importlib import metadata

    from packaging.requirements import Requirement
    from packaging.utils import canonicalize_name

    found, waiting = {}, requirement_names(path)
    while waiting:
        name = canonicalize_name(waiting.pop())
        if name in found:
            continue
        try:
            found[name] = distribution = metadata.distribution(name)
        except metadata.PackageNotFoundError:
            raise ValueError(f"{name}, which requirements.txt needs, is not installed here: "
                             "pip install -r requirements.txt first") from None
        for text in distribution.requires or []:
            requirement = Requirement(text)
            if requirement.marker is None or requirement.marker.evaluate({"extra": ""}):
                waiting.append(requirement.name)
    return found


# The assignment's library, which the five files build on: the tree's own modules that they
# may import, beside one another.
LIBRARY = ("carlo", "hri", "utils")
# The course kit: the grader's code, never the submission's to import (its checks' inputs,
# the worker's own network and loss).
KIT = "coursekit"


def importable_names(tree: str) -> set[str]:
    """The top-level modules the grader's environment gives the assignment's files: the
    standard library, the required distributions', the assignment's library and the five
    files themselves. Not the course kit, nor the tree's other scripts."""
    from importlib import metadata

    from packaging.utils import canonicalize_name

    from hri.parts import ASSIGNMENT_FILES

    required = required_distributions(os.path.join(tree, "requirements.txt"))
    names = set(sys.stdlib_module_names) | set(sys.builtin_module_names)
    for module, distributions in metadata.packages_distributions().items():
        if any(canonicalize_name(d) in required for d in distributions):
            names.add(module)
    names.update(LIBRARY)
    names.update(os.path.splitext(name)[0] for name in ASSIGNMENT_FILES)
    return names - {KIT}


class ImportGuard(importlib.abc.MetaPathFinder):
    """Refuses every top-level module outside `allowed`, as the grader lacks it, and the
    course kit, which is the grader's."""

    def __init__(self, allowed: set[str], offered: list[str]):
        self.allowed = allowed
        self.offered = offered

    def find_spec(self, name, path=None, target=None):
        top = name.partition(".")[0]
        if top == KIT:
            raise ModuleNotFoundError(
                f"No module named '{name}' for the assignment's files: {KIT} is the course kit, "
                "the grader's code; they may import the standard library, what requirements.txt "
                f"installs and the assignment's library ({', '.join(LIBRARY)})", name=name)
        if top in self.allowed or top.startswith("_"):  # private helpers of allowed modules
            return None
        raise ModuleNotFoundError(
            f"No module named '{top}' in the grader's environment, which has only what "
            f"requirements.txt installs ({', '.join(self.offered)}): no scipy, no "
            "tensorflow_probability", name=top)


def guard_imports(tree: str):
    """From now on, this process imports only what the grader's environment has (where
    the tree says what that is: its requirements.txt), and never the course kit: the kit's
    modules this process has loaded (the worker's own) leave sys.modules, so that an import
    of them goes to the guard. The worker keeps what it holds of them."""
    if not os.path.isfile(os.path.join(tree, "requirements.txt")):
        return
    allowed = importable_names(tree) | {name.partition(".")[0] for name in sys.modules}
    sys.meta_path.insert(0, ImportGuard(allowed - {KIT}, requirement_names(os.path.join(tree, "requirements.txt"))))
    for name in [name for name in sys.modules if name == KIT or name.startswith(KIT + ".")]:
        del sys.modules[name]
