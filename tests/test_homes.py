"""Three products share the repository, each in its own home:

- the assignment: carlo/, hri/ (the library, the project's bars in hri.targets among it),
  utils.py and the scripts a student runs;
- the course kit, coursekit/: the student's side (check, submit, the visible checks and the
  grading they run) and the grader's side, coursekit/grader/ (hidden checks, grade-all, the
  autograder);
- our analysis: analysis/ (the report's parts, the documents, the simulated person's
  statistics and variants), bench/ and report.py.

Arrows: the assignment imports neither the kit nor the analysis; the kit's student side
imports neither the grader's side nor the analysis; the grader's side does not import the
analysis. The starter holds the
assignment and the kit's student side, every module of it reached from its scripts or from
`python -m coursekit check/submit`, and nothing else.
"""
import os
import subprocess
import sys

import pytest

from import_graph import ROOT, imported_modules, reached, tree_modules

ASSIGNMENT, KIT, GRADER, ANALYSIS = "the assignment", "the kit's student side", "the grader's side", "the analysis"


def shipped_scripts() -> set:
    """The root files the starter ships: coursekit.starter's copies and the five files."""
    from coursekit.starter import COPIED
    from hri.parts import ASSIGNMENT_FILES
    return {name[:-len(".py")] for name in COPIED + ASSIGNMENT_FILES if name.endswith(".py")}


def home(module: str) -> str:
    top = module.split(".")[0]
    if top in ("carlo", "hri") or module in shipped_scripts():
        return ASSIGNMENT
    if module == "coursekit.grader" or module.startswith("coursekit.grader."):
        return GRADER
    if top == "coursekit":
        return KIT
    if top in ("analysis", "bench") or module == "report":
        return ANALYSIS
    raise AssertionError(f"{module} has no home: place it in the assignment, the kit or the analysis")


MODULES = tree_modules(ROOT)


def test_every_module_has_a_home_and_each_home_is_there():
    homes = {module: home(module) for module in MODULES}
    assert set(homes.values()) == {ASSIGNMENT, KIT, GRADER, ANALYSIS}
    assert homes["utils"] == homes["train_il"] == homes["hri.intent"] == ASSIGNMENT
    assert homes["coursekit.check"] == KIT and homes["coursekit.grader.hidden.grader"] == GRADER
    assert homes["analysis.report.tables"] == homes["report"] == homes["bench.bench_sim"] == ANALYSIS


@pytest.mark.parametrize("module", sorted(MODULES))
def test_the_arrows_between_the_homes(module):
    allowed = {ASSIGNMENT: {ASSIGNMENT}, KIT: {ASSIGNMENT, KIT}, GRADER: {ASSIGNMENT, KIT, GRADER},
               ANALYSIS: {ASSIGNMENT, KIT, GRADER, ANALYSIS}}[home(module)]
    wrong = sorted(target for target in imported_modules(module, MODULES)
                   if home(target) not in allowed)
    assert not wrong, f"{module} ({home(module)}) imports {', '.join(wrong)}"


def test_the_arrows_are_read_where_they_go():
    """The graph sees a lazy import and a package's submodule."""
    assert "analysis.rerun" in imported_modules("analysis.documents", MODULES)  # inside a function
    assert "hri.targets" in imported_modules("coursekit.grader.hidden.test_policies", MODULES)
    assert home("coursekit.grader.hidden.test_policies") == GRADER


# ---- the starter -----------------------------------------------------------------------
@pytest.fixture(scope="module")
def starter(tmp_path_factory):
    from coursekit.starter import make_starter
    return make_starter(str(tmp_path_factory.mktemp("homes") / "starter"))


def starter_entries(tree: str, modules: dict) -> set:
    """Where a student's run starts: the root scripts, `python -m coursekit check` and
    `submit`, the checks that pytest collects and the sandbox's worker."""
    entries = {name for name, path in modules.items() if "." not in name
               and not path.endswith("__init__.py")}
    entries |= {"coursekit.__main__", "coursekit.check", "coursekit.submit", "coursekit.worker"}
    checks = os.path.join(tree, "coursekit", "checks")
    entries |= {f"coursekit.checks.{name[:-len('.py')]}" for name in os.listdir(checks)
                if name.startswith("test_") or name == "conftest.py"}
    return entries


def test_every_module_of_the_starter_is_reached_and_none_of_the_analysis_or_grader(starter):
    modules = tree_modules(starter)
    unreached = sorted(set(modules) - reached(starter_entries(starter, modules), modules))
    assert not unreached, f"the starter holds modules that nothing a student runs reaches: {unreached}"
    foreign = sorted(module for module in modules if home(module) not in (ASSIGNMENT, KIT))
    assert not foreign, f"the starter holds {foreign}"
    assert {"coursekit.check", "coursekit.submit", "coursekit.worker", "hri.intent", "carlo.drivers",
            "train_il", "utils"} <= set(modules)
    assert not os.path.exists(os.path.join(starter, "analysis"))
    assert not os.path.exists(os.path.join(starter, "coursekit", "grader"))


def test_the_follower_finds_what_nothing_reaches(starter, tmp_path):
    """A module that nothing imports is found: the check above can fail."""
    modules = tree_modules(starter)
    modules["hri.stray"] = str(tmp_path / "stray.py")
    assert "hri.stray" not in reached(starter_entries(starter, modules), modules)


def test_the_starter_says_a_grader_command_is_not_in_it(starter):
    ran = subprocess.run([sys.executable, "-m", "coursekit", "grade-all", "x", "--out", "y"],
                         cwd=starter, capture_output=True, text=True, timeout=60)
    assert ran.returncode == 2, ran.stderr
    assert ran.stderr.strip() == ("python -m coursekit: error: the command 'grade-all' is not in this "
                                  "copy of the kit (the grader's side, coursekit/grader/, which a "
                                  "student's tree leaves out): coursekit/grader/grade_all.py is missing")
