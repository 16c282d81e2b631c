"""Comments stand on the repository alone: a file that a comment, a docstring or a
document cites is in the repository, and nothing cites the course's simulator spec by
its sections (that spec is not in the repository; the facts it gave are written where
they are used: a scenario's in its env docstring, the robot's limits in utils.py).

What counts as a cited file: a token of a .py file's comments and docstrings, or of a .md
file, that contains a '/' and ends in .py, .md, .csv, .json, .npz or .keras. It must name
a file of the repository relative to the root or to the citing file's folder (a template
of docs/templates/ is rendered into docs/, so its links may be relative to docs/). Not
citations: URLs, placeholders (a token with `<`, `{`, `*` or `$`, as in
`DIR/<scenario>_<goal>.npz`; a first folder in capitals, DIR/grades.csv; pytest's
tmp_path) and the grading machine's own folder, /autograder/ (Gradescope's layout)."""
import ast
import functools
import io
import os
import re
import subprocess
import tokenize

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CITED = (".py", ".md", ".csv", ".json", ".npz", ".keras")
TOKEN = re.compile(r"[^\s`'\"()\[\],;|]+")
PLACEHOLDER = set("<>{}*$")
PLACEHOLDER_FOLDERS = ("tmp_path",)  # besides names in capitals: DIR, OUT
MACHINE_FOLDERS = ("/autograder/",)  # Gradescope's fixed layout, on the grading machine
SECTION = re.compile(r"\bspec\s+(?:#\s*)?sections?\b", re.IGNORECASE)  # also across a line break


@functools.lru_cache(maxsize=None)
def repository_files() -> frozenset:
    """The repository's files, relative to the root: git's tracked files in a checkout,
    else every file below the root but hidden folders and caches."""
    if os.path.exists(os.path.join(ROOT, ".git")):  # a folder, or a worktree's file
        listed = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True,
                                text=True, check=True).stdout
        return frozenset(path for path in listed.split("\0") if path)
    files = set()
    for folder, folders, names in os.walk(ROOT):
        folders[:] = [f for f in folders if not f.startswith(".") and f != "__pycache__"]
        files.update(os.path.relpath(os.path.join(folder, n), ROOT).replace(os.sep, "/")
                     for n in names)
    return frozenset(files)


def comments_and_docstrings(source: str, path: str) -> str:
    """The prose of a Python file: its comments and its docstrings, one per line."""
    parts = [t.string for t in tokenize.generate_tokens(io.StringIO(source).readline)
             if t.type == tokenize.COMMENT]
    for node in ast.walk(ast.parse(source, path)):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            parts.append(ast.get_docstring(node, clean=False) or "")
    return "\n".join(parts)


def prose(path: str) -> str:
    with open(os.path.join(ROOT, path), encoding="utf-8") as file:
        text = file.read()
    return comments_and_docstrings(text, path) if path.endswith(".py") else text


def cited_paths(text: str) -> list:
    """The path-like tokens of `text` that name a file (see the module docstring)."""
    cited = []
    for match in TOKEN.finditer(text):
        token = match.group().split("#", 1)[0].rstrip(".:!?")  # a link's #anchor goes
        first = token.split("/", 1)[0]
        if (token.endswith(CITED) and "/" in token and "://" not in token
                and not PLACEHOLDER & set(token) and not first.isupper()
                and first not in PLACEHOLDER_FOLDERS and not token.startswith(MACHINE_FOLDERS)):
            cited.append(token)
    return cited


def in_repository(token: str, citing: str) -> bool:
    if token.startswith(("/", "~")):  # absolute: a machine's path, in no one else's checkout
        return False
    files = repository_files()
    folder = os.path.dirname(citing)
    bases = ["", folder] + ([os.path.dirname(folder)] if os.path.basename(folder) == "templates"
                            else [])
    for base in bases:
        path = os.path.normpath(os.path.join(base, token)).replace(os.sep, "/")
        if not path.startswith("../") and path in files:
            return True
    return False


def texts():
    return [path for path in sorted(repository_files()) if path.endswith((".py", ".md"))]


def test_every_cited_file_is_in_the_repository():
    missing = [f"{path}: {token}" for path in texts() for token in cited_paths(prose(path))
               if not in_repository(token, path)]
    assert not missing, "files cited but not in the repository:\n" + "\n".join(missing)


def test_no_text_cites_the_simulator_spec_by_section():
    cited = []
    for path in texts():
        with open(os.path.join(ROOT, path), encoding="utf-8") as file:
            text = file.read()
        cited += [f"{path}:{text.count(chr(10), 0, m.start()) + 1}" for m in SECTION.finditer(text)]
    assert not cited, ("these cite a section of the course's simulator spec, which is not "
                       "in the repository; say the fact or point to the module that states "
                       "it:\n" + "\n".join(cited))


def test_the_checks_tell_a_citation_from_a_placeholder():
    assert cited_paths("see `../shared/carlo-spec.md`, /work/shared/x.md and "
                       "[the guide](docs/grading.md#sandbox).") == [
        "../shared/carlo-spec.md", "/work/shared/x.md", "docs/grading.md"]
    assert cited_paths("writes DIR/<scenario>_<goal>.npz, {out}/x.json, a/*.py, "
                       "https://example.org/a/b.md, DIR/grades.csv, tmp_path/p.keras, "
                       "/autograder/results/results.json and utils.py") == []
    assert not in_repository("../shared/carlo-spec.md", "tests/course_reference.py")
    assert not in_repository("/work/shared/course-human-data.md", "train_ildist.py")
    assert in_repository("analysis/human_statistics.py", "train_ildist.py")
    assert cited_paths("see base.py, or analysis.human_statistics") == []  # no '/'
    assert in_repository("scenarios/base.py", "carlo/agents.py")
    assert in_repository("../carlo/drivers.py", "docs/templates/human_driving.md")
    assert not in_repository("../drivers.py", "carlo/agents.py")
    assert SECTION.search("(Spec\x20section 4)") and SECTION.search("(spec\n    # sections 3-6)")
    assert not SECTION.search("a format() spec, or a section")
