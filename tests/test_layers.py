"""The layers, read from the layout: a `.py` file at the root with an
`if __name__ == "__main__":` block is a script, `utils.py` the course's tables, `hri/` the
library, `carlo/` the simulator, `analysis/` our analysis and `bench/` the benches (the
homes of the three products: tests/test_homes.py). Arrows point down only:

- carlo/ imports one another without a circle, and nothing of the project above it (the
  scripts, utils, the library) nor of TensorFlow;
- the library and the analysis import no root file but utils;
- a script imports no other script but the five assignment files, whose parts the report
  and the tests read;
- a bench imports no other bench and no script (it reads the assignment's parts with
  hri.parts.assignment_part, as the library gets them: by argument, never by import);
- the root holds only scripts and utils.py.

Read from the source with `ast`, imports inside functions included: a lazy import is a
dependency all the same."""
import functools
import os

import pytest

from import_graph import find_cycle, has_main_block, imported_names, package_modules

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LEARNING = ("tensorflow", "keras")
TABLES = "utils"  # utils.py: the course's tables and data loading
# The handout's five files: the parts a student fills in, which others may import.
ASSIGNMENT_FILES = {"train_il", "train_ildist", "train_coil", "intent_inference", "shared_autonomy"}


def carlo_modules() -> dict:
    return package_modules("carlo")


def import_graph() -> dict:
    """{module: set of the carlo modules it imports}."""
    modules = carlo_modules()
    return {module: {name for name in imported_names(module, path)
                     if name in modules and name != module}
            for module, path in modules.items()}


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


# ---- the floors above carlo -------------------------------------------------------------
def root_files() -> dict:
    """{name: path} of the .py files at the repository's root."""
    return {entry[:-len(".py")]: os.path.join(ROOT, entry)
            for entry in sorted(os.listdir(ROOT)) if entry.endswith(".py")}


@functools.cache
def root_scripts() -> dict:
    """{name: path} of the root files somebody runs: those with a `__main__` block."""
    scripts = {}
    for name, path in root_files().items():
        with open(path) as source:
            if has_main_block(source.read()):
                scripts[name] = path
    return scripts


def bench_modules() -> dict:
    """{'bench.name': path} of the benches (bench/__init__.py aside)."""
    return {module: path for module, path in package_modules("bench").items() if module != "bench"}


def root_imports(module: str, path: str) -> set:
    """The root files that `module` imports, by name."""
    return {name.split(".")[0] for name in imported_names(module, path)} & set(root_files())


def test_the_layout_reads_the_layers():
    assert has_main_block('import sys\nif __name__ == "__main__":\n    sys.exit(0)\n')
    assert not has_main_block('def f():\n    if __name__ == "__main__":\n        pass\n')
    assert not has_main_block('if __name__ != "__main__":\n    pass\n')
    scripts = root_scripts()
    assert ASSIGNMENT_FILES | {"report", "play", "collect_data", "test_il"} <= set(scripts)
    assert TABLES in root_files() and TABLES not in scripts
    assert {"hri.intent", "hri.assistance", "hri.evaluation"} <= set(package_modules("hri"))
    assert "bench.human_statistics" in bench_modules()


LIBRARIES = {**package_modules("hri"), **package_modules("analysis")}


@pytest.mark.parametrize("module", sorted(LIBRARIES))
def test_the_library_imports_no_root_file_but_utils(module):
    """The library and the analysis get the assignment's parts by argument (the analysis
    with hri.parts.assignment_part), never by import."""
    wrong = sorted(root_imports(module, LIBRARIES[module]) - {TABLES})
    assert not wrong, f"{module} imports the root file(s) {', '.join(wrong)}"


@pytest.mark.parametrize("module", sorted(root_scripts()))
def test_a_script_imports_no_other_script_but_the_assignment_files(module):
    """What two scripts share lives in the library; a script another one imports has become
    a library and belongs there. The assignment files' parts may be imported."""
    imported = root_imports(module, root_scripts()[module]) & set(root_scripts())
    wrong = sorted(imported - ASSIGNMENT_FILES - {module})
    assert not wrong, f"{module} imports the script(s) {', '.join(wrong)}"


@pytest.mark.parametrize("module", sorted(bench_modules()))
def test_a_bench_imports_no_other_bench_nor_a_script(module):
    """What a bench and a test share lives in the library."""
    benches = bench_modules()
    stems = {name.split(".", 1)[1] for name in benches}
    imported = set()
    for name in imported_names(module, benches[module]):
        parts = name.split(".")
        if parts[0] == "bench" and len(parts) > 1:
            imported.add(parts[1])
        elif parts[0] in stems:  # imported through a sys.path edit
            imported.add(parts[0])
    wrong = sorted(imported & stems - {module.split(".", 1)[1]})
    assert not wrong, f"{module} imports the bench(es) {', '.join(wrong)}"
    scripts = root_imports(module, benches[module]) & set(root_scripts())
    assert not scripts, f"{module} imports the script(s) {', '.join(sorted(scripts))}"


@pytest.mark.parametrize("name", sorted(root_files()))
def test_the_root_holds_only_scripts_and_utils(name):
    """A library module at the root belongs in hri/."""
    assert name == TABLES or name in root_scripts(), \
        f"{name}.py sits at the root without an `if __name__ == \"__main__\":` block"
