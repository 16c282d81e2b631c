"""The project's modules and their imports, read from the source with `ast` (imports inside
functions included: a lazy import is a dependency all the same), for any tree: the
checkout, or a starter made from it. tests/test_layers.py and tests/test_homes.py read it."""
from __future__ import annotations

import ast
import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SKIPPED = {"tests", ".git", "__pycache__", ".pytest_cache"}


def package_modules(package: str, root: str = ROOT) -> dict:
    """{'carlo.scenarios.base': path, ...}: every module of the package folder `package`."""
    modules = {}
    for folder, dirs, files in os.walk(os.path.join(root, package)):
        dirs[:] = sorted(d for d in dirs if d not in SKIPPED)
        for name in files:
            if name.endswith(".py"):
                path = os.path.join(folder, name)
                parts = os.path.relpath(path, root)[:-len(".py")].split(os.sep)
                if parts[-1] == "__init__":
                    parts.pop()
                modules[".".join(parts)] = path
    return modules


def tree_modules(root: str = ROOT) -> dict:
    """{module: path} of every module of a tree: its root files and its packages' modules
    (tests/ aside)."""
    modules = {}
    for entry in sorted(os.listdir(root)):
        path = os.path.join(root, entry)
        if entry.endswith(".py") and os.path.isfile(path):
            modules[entry[:-len(".py")]] = path
        elif entry not in SKIPPED and os.path.isfile(os.path.join(path, "__init__.py")):
            modules.update(package_modules(entry, root))
    return modules


def imported_names(module: str, path: str) -> set:
    """The absolute names of what `module` imports, anywhere in it. `from P import N`
    gives P.N (a submodule, or a name that P defines) as well as P."""
    with open(path, encoding="utf-8") as source:
        tree = ast.parse(source.read(), path)
    package = module if path.endswith("__init__.py") else module.rpartition(".")[0]
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                parent = ".".join(base + ([node.module] if node.module else []))
            else:
                parent = node.module
            names.add(parent)
            names.update(f"{parent}.{alias.name}" for alias in node.names)
    return names


def imported_modules(module: str, modules: dict) -> set:
    """The modules of `modules` that `module` imports (a package's __init__ with each of
    its submodules that it names)."""
    found = set()
    for name in imported_names(module, modules[module]):
        parts = name.split(".")
        found.update(".".join(parts[:end]) for end in range(1, len(parts) + 1)
                     if ".".join(parts[:end]) in modules)
    return found - {module}


def reached(entries, modules: dict) -> set:
    """The modules that `entries` import, and those they import, and so on (entries too)."""
    seen, todo = set(), [entry for entry in entries if entry in modules]
    while todo:
        module = todo.pop()
        if module not in seen:
            seen.add(module)
            todo.extend(imported_modules(module, modules) - seen)
    return seen


def has_main_block(source: str) -> bool:
    """Whether a module's source holds an `if __name__ == "__main__":` block at its top level."""
    for node in ast.parse(source).body:
        test = getattr(node, "test", None) if isinstance(node, ast.If) else None
        if (isinstance(test, ast.Compare) and isinstance(test.left, ast.Name)
                and test.left.id == "__name__" and len(test.ops) == 1
                and isinstance(test.ops[0], ast.Eq) and len(test.comparators) == 1
                and isinstance(test.comparators[0], ast.Constant)
                and test.comparators[0].value == "__main__"):
            return True
    return False


def find_cycle(graph: dict) -> list | None:
    """One circle of imports as [a, b, ..., a], or None."""
    visiting, done = [], set()

    def visit(module):
        if module in visiting:
            return visiting[visiting.index(module):] + [module]
        if module in done:
            return None
        visiting.append(module)
        for target in sorted(graph[module]):
            cycle = visit(target)
            if cycle:
                return cycle
        visiting.pop()
        done.add(module)
        return None

    for module in sorted(graph):
        cycle = visit(module)
        if cycle:
            return cycle
    return None
