"""The documents are their templates rendered from the shipped results (analysis.documents), and
the placeholder syntax does what its docstring says, failing loudly where a value is
missing."""
import json
import os
import re
import subprocess
import sys

import pytest

from analysis import documents
from analysis.documents import DocumentError, Results, render

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.mark.parametrize("document", sorted(documents.DOCUMENTS))
def test_the_committed_document_is_its_template_rendered_from_the_shipped_results(document):
    """Rerun `python -m analysis.documents` after a results file or a template changes."""
    rendered = documents.render_document(document)
    with open(os.path.join(ROOT, document), encoding="utf-8", newline="") as file:
        committed = file.read()
    difference = documents.first_difference(rendered, committed)
    assert difference is None, (f"{document} is not what {documents.DOCUMENTS[document]} renders "
                                f"(python -m analysis.documents): {difference}")


# The issue's limits on the documents' sizes, in bytes (kept here, not read from the code).
SIZE_LIMITS = {"README.md": 8 * 1024, os.path.join("docs", "answers.md"): 40 * 1024,
               os.path.join("docs", "human_driving.md"): 12 * 1024}
# What history looks like in a document (git keeps it): a commit, a session, "today's".
HISTORY = re.compile(r"commit [0-9a-f]{7}|\bsessions?\b|today's", re.I)


def committed(document: str) -> str:
    with open(os.path.join(ROOT, document), encoding="utf-8") as file:
        return file.read()


@pytest.mark.parametrize("document", sorted(SIZE_LIMITS))
def test_the_document_is_within_its_size(document):
    size = len(committed(document).encode("utf-8"))
    assert size <= SIZE_LIMITS[document], f"{document} is {size} bytes, over {SIZE_LIMITS[document]}"


@pytest.mark.parametrize("document", sorted(documents.DOCUMENTS))
def test_the_document_tells_no_history(document):
    for template_or_document in (document, documents.DOCUMENTS[document]):
        found = [(number, line) for number, line in enumerate(committed(template_or_document).splitlines(), 1)
                 if HISTORY.search(line)]
        assert not found, f"{template_or_document} tells history (git keeps it): {found[:3]}"


@pytest.mark.parametrize("document", sorted(documents.DOCUMENTS))
def test_the_document_s_links_lead_to_files(document):
    folder = os.path.dirname(os.path.join(ROOT, document))
    links = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", committed(document))
    local = [link for link in links if not re.match(r"[a-z]+:", link)]
    broken = [link for link in local if not os.path.exists(os.path.join(folder, link))]
    assert not broken, f"{document} links to files that are missing: {broken}"


# ---- the syntax, on small files ----------------------------------------------------------
@pytest.fixture
def reports(tmp_path):
    folder = tmp_path / "reports"
    folder.mkdir()
    (folder / "results.json").write_text(json.dumps({
        "summary": [{"policy": "IL", "goal": "left", "success": "1.000", "95%": "[0.996, 1.000]",
                 "at >= 5 m": "0.634"},
                    {"policy": "IL", "goal": "all  (any)", "success": "0.980", "95%": "[0.969, 0.987]"},
                    {"policy": "CoIL", "goal": "left", "success": "1.000", "95%": "[0.996, 1.000]"}],
        "run": [{"episodes": 1000}]}))
    (folder / "curves.csv").write_text("kind,drives,median,command\n"
                                       "IL,10,0.93667,python a.py\n"
                                       "IL,25,0.85,python b.py --x 1\n"
                                       "CoIL,10,0.9,python c.py | d\n")
    return Results(str(folder))


def test_a_cell_of_a_json_section_and_of_a_csv(reports):
    text = ("IL all: {{ results.json#summary | policy=IL | goal=all (any) | success }};"
            " {{ curves.csv | kind=IL | drives=10 | median:.3f }} of "
            "{{results.json#run|episodes}} episodes")
    assert render(text, reports) == "IL all: 0.980; 0.937 of 1000 episodes"


def test_a_placeholder_may_span_lines_and_keeps_the_text_around_it(reports):
    text = "a {{ curves.csv\n   | kind=CoIL\n   | median }} b\n"
    assert render(text, reports) == "a 0.9 b\n"


def test_a_table_of_chosen_columns_formats_and_headers(reports):
    text = "before\n{{ table curves.csv | kind=IL | drives as N | median:.2f as success | command:code }}\nafter\n"
    assert render(text, reports) == ("before\n| N | success | command |\n|---|---|---|\n"
                                     "| 10 | 0.94 | `python a.py` |\n| 25 | 0.85 | `python b.py --x 1` |\nafter\n")


def test_a_table_of_every_column_escapes_the_bar(reports):
    rendered = render("{{ table curves.csv | kind=CoIL }}", reports)
    assert rendered == "| kind | drives | median | command |\n|---|---|---|---|\n| CoIL | 10 | 0.9 | python c.py \\| d |"


def test_rows_can_be_left_out_by_value(reports):
    assert render("{{ table curves.csv | kind=IL | drives!=10 | median }}", reports) == "| median |\n|---|\n| 0.85 |"
    assert render("{{ count curves.csv | kind!=IL }}", reports) == "1"


def test_a_count_of_the_kept_rows(reports):
    assert render("{{ count curves.csv | kind=IL }} of {{ count curves.csv }}", reports) == "2 of 3"


def test_a_field_that_names_a_column_whole_is_that_column(reports):
    assert render("{{ results.json#summary | policy=CoIL | 95% }}", reports) == "[0.996, 1.000]"
    assert render("{{ results.json#summary | goal=left | policy=IL | at >= 5 m }}", reports) == "0.634"
    assert render("{{ results.json#summary | at >= 5 m=0.634 | policy }}", reports) == "IL"


def test_the_leading_comment_becomes_the_note_that_the_file_is_rendered(reports):
    template = "<!-- For editors: {{ not a placeholder }}\n-->\n# Title\n{{ count curves.csv }}\n"
    rendered = render(template, reports, "docs/templates/x.md")
    assert rendered == documents.NOTE.format(template="docs/templates/x.md") + "# Title\n3\n"
    assert render("# Title\n", reports) == "# Title\n"  # no comment, no note


@pytest.mark.parametrize("template, message", [
    ("{{ missing.csv | a }}", "missing.csv is missing"),
    ("{{ results.json | policy }}", "holds sections; name one after '#' (summary, run)"),
    ("{{ results.json#nope | policy }}", "has no section 'nope' (its sections: summary, run)"),
    ("{{ curves.csv#part | kind }}", "has no sections"),
    ("{{ curves.csv | kind=IL | drives=10 | speed }}", "no column 'speed' (its columns: kind, drives, median, command)"),
    ("{{ curves.csv | speed=1 | kind }}", "no column 'speed'"),
    ("{{ curves.csv | kind=DAgger | median }}", "no row with kind='DAgger' among those kept so far (kind holds: 'CoIL', 'IL')"),
    ("{{ count curves.csv | kind=IL | kind!=IL }}", "no row with kind!='IL'"),
    ("{{ curves.csv | kind=IL | median }}", "picks 2 rows, not one"),
    ("{{ curves.csv | kind=IL | drives=10 }}", "a cell names one column"),
    ("{{ curves.csv | kind=IL | drives=10 | kind:.3f }}", "column 'kind' holds 'IL', which format '.3f' cannot show"),
    ("{{ curves.csv | kind=IL | drives=10 | median:.3q }}", "'.3q' is no format"),
    ("{{ curves.csv | kind=IL | drives=10 | median:d }}", "which format 'd' cannot show"),
    ("{{ count curves.csv | median }}", "a count takes column=value fields only"),
    ("{{ | median }}", "names no file"),
    ("{{ curves.csv || median }}", "has an empty field"),
    ("{{ other.txt | median }}", "a placeholder reads a .csv or a .json file"),
    ("text {{ table curves.csv | kind }}", "a table stands on lines of its own"),
    ("a {{ b", "an unmatched '{{'"),
    ("a }} b", "an unmatched '}}'"),
])
def test_an_error_names_what_is_missing_and_where(reports, template, message):
    with pytest.raises(DocumentError) as raised:
        render("line one\n" + template, reports, "docs/templates/t.md")
    assert message in str(raised.value)
    assert str(raised.value).startswith("docs/templates/t.md line 2")


def test_the_line_of_an_error_counts_the_leading_comment(reports):
    with pytest.raises(DocumentError, match=r"^t\.md line 4: "):
        render("<!-- two\nlines -->\n\n{{ curves.csv | nope }}", reports, "t.md")


# ---- writing and checking ------------------------------------------------------------------
@pytest.fixture
def tree(tmp_path, reports, monkeypatch):
    """A tree with one template and its reports."""
    (tmp_path / "docs" / "templates").mkdir(parents=True)
    (tmp_path / "docs" / "templates" / "doc.md").write_text("<!-- edit me -->\nIL left: "
                                                            "{{ results.json#summary | policy=IL | goal=left | success }}\n")
    monkeypatch.setattr(documents, "DOCUMENTS", {"doc.md": os.path.join("docs", "templates", "doc.md")})
    return tmp_path


def test_update_writes_then_check_finds_nothing(tree, capsys):
    assert documents.update(str(tree)) == 1
    assert (tree / "doc.md").read_text().endswith("IL left: 1.000\n")
    assert documents.update(str(tree), check=True) == 0
    assert "doc.md is up to date" in capsys.readouterr().out


def test_check_prints_the_difference_and_writes_nothing(tree, capsys):
    (tree / "doc.md").write_text("stale\n")
    assert documents.update(str(tree), check=True) == 1
    out = capsys.readouterr().out
    assert "doc.md differs from the rendering of docs/templates/doc.md" in out
    assert "-stale" in out and "+IL left: 1.000" in out
    assert (tree / "doc.md").read_text() == "stale\n"


def test_first_difference_names_the_line():
    assert documents.first_difference("a\nb\nc\n", "a\nb\nc\n") is None
    assert documents.first_difference("a\nb\n", "a\nx\n") == "line 2: the template renders 'b', the file has 'x'"
    assert documents.first_difference("a\nb\n", "a\n").startswith("line 2: the template renders 2 lines")


def test_the_command_line_check_exits_0_on_the_shipped_tree():
    """`python -m analysis.documents --check`, as a user runs it; the renderer loads no TensorFlow."""
    done = subprocess.run([sys.executable, "-c", "import sys; from analysis import documents; "
                           "assert 'tensorflow' not in sys.modules; sys.exit(documents.main(['--check']))"],
                          cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr


# ---- the written answers answer what the handout asks (issue 29) ---------------------------
def answer(question: str) -> str:
    """A question's section of docs/templates/answers.md, from its heading to the next."""
    text = committed(documents.DOCUMENTS[os.path.join("docs", "answers.md")])
    start = text.index(f"### {question} ")
    end = text.find("\n### ", start + 1)
    return " ".join(text[start:end if end > 0 else len(text)].split())


def test_4_iii_counts_the_15_drives_of_the_simulated_person():
    text = answer("4(iii)")
    assert "{{ fifteen_drives.csv | goal=all | read right }} of {{ fifteen_drives.csv | goal=all | drives }}" in text
    assert "15 drives of the simulated person" in text and "not a person's" in text


def test_4_vii_keeps_what_the_simulation_shows_apart_from_what_only_a_person_can_say():
    text = answer("4(vii)")
    shows, person = text.index("**What the simulation shows.**"), text.index("**What only a person can say.**")
    assert shows < person
    assert ("{{ results.json#assistance | scenario=circularroad | driver=expert | robot's model of "
            "the human=ILDIST (expert data) | assisted }}") in text[shows:person]
    assert "would" not in text[shows:person], "what a person would feel goes to its own part"
    assert not re.search(r"\d\.\d\d\d", text), "4(vii)'s figures are rendered from the results files"


def test_2_iv_sets_plain_cloning_beside_the_recipe_and_2_iii_says_whose_labels_recover():
    text = answer("2(iv)")
    for variant in ("without recovery", "full recipe"):
        for goal in ("straight", "right"):
            assert f"{{{{ human_recipe.csv | variant={variant} | success_IL_{goal}:.3f }}}}" in text
    labels = answer("2(iii)")
    assert "Those labels come from our steering controller" in labels and "not from the person" in labels


def test_the_readme_says_which_trainings_repeat_bit_for_bit():
    text = " ".join(committed("README.md").split())
    assert "same data, weights and report, bit for bit" not in text  # not so on another CPU
    assert "a training run twice on one CPU" in text and "leave the shipped logs" in text
