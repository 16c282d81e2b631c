"""carlo/ is a layer of its own: its modules import one another without a circle, and
import nothing of the project above them (the scripts and their libraries) nor of
TensorFlow. Read from the source with `ast`, imports inside functions included: a lazy
import is a dependency all the same."""
import ast
import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CARLO = os.path.join(ROOT, "carlo")
LEARNING = ("tensorflow", "keras")


def carlo_modules() -> dict:
    """{'carlo.scenarios.base': path, ...}: every module of the carlo package."""
    modules = {}
    for folder, _, files in os.walk(CARLO):
        for name in files:
            if name.endswith(".py"):
                path = os.path.join(folder, name)
                parts = os.path.relpath(path, ROOT)[:-len(".py")].split(os.sep)
                if parts[-1] == "__init__":
                    parts.pop()
                modules[".".join(parts)] = path
    return modules


def imported_names(module: str, path: str) -> set:
    """The absolute names of what `module` imports, anywhere in it. `from P import N`
    gives P.N (a submodule, or a name that P defines) as well as P."""
    with open(path) as source:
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


def import_graph() -> dict:
    """{module: set of the carlo modules it imports}."""
    modules = carlo_modules()
    return {module: {name for name in imported_names(module, path)
                     if name in modules and name != module}
            for module, path in modules.items()}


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


def project_top_level_names() -> set:
    """The project's own modules and packages beside carlo: the scripts and libraries."""
    names = set()
    for entry in os.listdir(ROOT):
        path = os.path.join(ROOT, entry)
        if entry.endswith(".py"):
            names.add(entry[:-len(".py")])
        elif os.path.isfile(os.path.join(path, "__init__.py")) and entry != "carlo":
            names.add(entry)
    return names


def test_the_graph_sees_lazy_and_relative_imports():
    graph = import_graph()
    assert "carlo.rendering" in graph["carlo.keyboard"]  # from .rendering import ...
    assert "carlo.scenarios.base" in graph["carlo.keyboard"]  # from .scenarios.base ...
    assert "carlo.rendering" in graph["carlo.scenarios.base"]  # inside render()
    assert "carlo.scenarios.base" in graph["carlo.scenarios"]  # from .base import ...


def test_find_cycle_finds_one():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


def test_carlo_imports_form_no_circle():
    cycle = find_cycle(import_graph())
    assert cycle is None, "carlo imports in a circle: " + " -> ".join(cycle)


@pytest.mark.parametrize("module", sorted(carlo_modules()))
def test_carlo_imports_nothing_of_the_project_above_it_nor_learning(module):
    above = project_top_level_names()
    assert {"hri", "utils"} <= above  # what the check covers
    names = imported_names(module, carlo_modules()[module])
    wrong = sorted(name for name in names
                   if name.split(".")[0] in above or name.split(".")[0] in LEARNING)
    assert not wrong, f"{module} imports {', '.join(wrong)}"


# ---- the floors above carlo: scripts use the library, never another script ---------------
SCRIPT_PATTERNS = ("train_", "test_")
SCRIPTS = {"intent_inference", "shared_autonomy", "play", "collect_data", "report"}


def is_script(name: str) -> bool:
    return name in SCRIPTS or name.startswith(SCRIPT_PATTERNS)


def top_level_modules() -> dict:
    """{name: path} of the .py files at the repository's root and in bench/."""
    found = {entry[:-len(".py")]: os.path.join(ROOT, entry)
             for entry in os.listdir(ROOT) if entry.endswith(".py")}
    bench = os.path.join(ROOT, "bench")
    found.update({f"bench/{entry[:-len('.py')]}": os.path.join(bench, entry)
                  for entry in os.listdir(bench) if entry.endswith(".py")})
    return found


@pytest.mark.parametrize("module", sorted(top_level_modules()))
def test_no_script_or_library_imports_a_script(module):
    """What two scripts share lives in a library module; a script another one imports has
    become a library and belongs there (bench/ is held to the same rule)."""
    names = imported_names(module, top_level_modules()[module])
    scripts = {name for name in project_top_level_names() if is_script(name)}
    assert {"train_il", "report", "shared_autonomy"} <= scripts  # what the check covers
    wrong = sorted(name for name in names if name.split(".")[0] in scripts)
    assert not wrong, f"{module} imports the script(s) {', '.join(wrong)}"
