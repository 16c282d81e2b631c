"""The documents, rendered from their templates and the results files the commands write.

    python -m analysis.documents            # write README.md and docs/: answers, human_driving, training
    python -m analysis.documents --check    # print where they differ from a fresh rendering; exit 1
    python -m analysis.documents --check --rerun   # and hold the results files' cheap rows to
                                              # their commands, measured again (analysis.rerun)

A template (`docs/templates/<name>.md`) is the document's text with placeholders where a
measured figure goes, each read from a file a command wrote under `reports/`. So a figure
changes only when its command reruns, and a test fails where a document is not rendered
again. A placeholder is a list of fields, separated by `|`, in double braces:

    {{ results.json#summary | policy=IL | goal=intersection all (any target) | target }}
    {{ learning_curves.csv | source=human | kind=IL | goal=left | drives=10 | median:.3f }}
    {{ table results.json#assistance | scenario=lanechange | driver | alone | assisted }}
    {{ count human_statistics.csv | within=yes }}

- The first field is the file, relative to `reports/`: a CSV file, or a JSON file of
  sections `{"section": [row, ...]}` with the section after `#` (`report.py` writes
  `results.json` so, one section per table of `results.md`).
- A field `column=value` keeps the rows whose column holds exactly `value` (runs of spaces
  count as one; the first `=` after a column's name splits), `column!=value` those whose
  column does not. Several such fields must all hold.
- A cell: one more field, the column to show; the fields must keep exactly one row.
- A table (the first field starts with `table`): the kept rows as a markdown table of the
  columns named (none: every column, in the file's order), on lines of its own.
- A count (the first field starts with `count`): how many rows are kept.
- A column may be followed by a format, `column:.3f` (a number, as Python's format() shows
  it) or `column:code` (the value in backticks), and in a table by a header,
  `column as header`. A field that names a column as a whole is that column.

A file, section, row or column that is missing is an error that names it, never a blank.
The template's first lines, an HTML comment for its editors, become a one-line note in
the document that it is rendered.
"""
from __future__ import annotations

import argparse
import difflib
import os
import re
import sys
from dataclasses import dataclass, field

from analysis.results import REPORTS, ROOT, DocumentError, Results
from carlo.files import write_atomically
from hri.errors import reported

TEMPLATES = os.path.join("docs", "templates")
# Each document and the template it is rendered from.
DOCUMENTS = {
    "README.md": os.path.join(TEMPLATES, "README.md"),
    os.path.join("docs", "answers.md"): os.path.join(TEMPLATES, "answers.md"),
    os.path.join("docs", "human_driving.md"): os.path.join(TEMPLATES, "human_driving.md"),
    os.path.join("docs", "training.md"): os.path.join(TEMPLATES, "training.md"),
}
PLACEHOLDER = re.compile(r"\{\{(.*?)\}\}", re.S)
LEADING_COMMENT = re.compile(r"\A\s*<!--.*?-->[ \t]*\n", re.S)
FORMAT = re.compile(r"code|[<>=^]?[+\- ]?\d*(,)?(\.\d+)?[dfFeEgG%]?")
NOTE = "<!-- Rendered from {template} by `python -m analysis.documents`: edit the template, not this file. -->\n"


@dataclass
class Column:
    name: str
    spec: str = ""  # a format() spec, "code", or "" (the value as written)
    header: str = ""

    def show(self, value: str, where: str) -> str:
        if self.spec == "code":
            return f"`{value}`"
        if not self.spec:
            return value
        try:
            number = float(value)
            if self.spec.endswith("d"):
                if number != int(number):
                    raise ValueError
                number = int(number)
            return format(number, self.spec)
        except ValueError:
            raise DocumentError(f"{where}: column {self.name!r} holds {value!r}, which format "
                                f"{self.spec!r} cannot show") from None


@dataclass
class Placeholder:
    source: str  # the file under reports/, and "#section" for a JSON file
    fields: list = field(default_factory=list)  # the rest, as written (spaces collapsed)
    kind: str = "cell"  # "cell", "table" or "count"
    text: str = ""  # as written, for the errors


def parse(text: str, where: str = "template") -> Placeholder:
    """A placeholder's text (inside the braces) as a Placeholder. Which fields choose rows
    and which name columns is settled against the file (`split_fields`)."""
    fields = [" ".join(part.split()) for part in text.split("|")]
    shown = "{{ " + " | ".join(fields) + " }}"
    error = lambda message: DocumentError(f"{where}: {shown}: {message}")  # noqa: E731
    source, rest = fields[0], fields[1:]
    kind = source.split(" ", 1)[0] if source.split(" ", 1)[0] in ("table", "count") else "cell"
    if kind != "cell":
        source = source[len(kind):].strip()
    if not source:
        raise error(f"names no file (the first field: a file under {REPORTS}/)")
    if "" in rest:
        raise error("has an empty field")
    return Placeholder(source, rest, kind, shown)


def split_fields(placeholder: Placeholder, names: list, where: str) -> tuple[list, list]:
    """([(column, value, keep)], [Column]): the fields that choose rows and those that name
    columns. A field that names a column whole is a column; else one whose text before an
    `=` names a column chooses rows; else it is a column with a format or a header."""
    filters, columns = [], []
    for part in placeholder.fields:
        if part in names:
            columns.append(Column(part))
            continue
        cuts = [(i, part[:i].strip()) for i, char in enumerate(part) if char == "="
                and (part[:i].strip() in names or part[:i].endswith("!") and part[:i - 1].strip() in names)]
        if cuts:
            i, column = cuts[0]
            keep = column in names  # else `column!=value`: drop those rows
            filters.append((column if keep else column[:-1].strip(), part[i + 1:].strip(), keep))
        elif "=" in part:
            column = part.split("=", 1)[0].strip()
            raise DocumentError(f"{where}: no column {column!r} (its columns: {', '.join(names)})")
        else:
            columns.append(resolve(Column(part), names, where))
    if placeholder.kind == "cell" and len(columns) != 1:
        raise DocumentError(f"{where}: a cell names one column after its column=value fields, "
                            f"not {len(columns)} (a table starts with 'table')")
    if placeholder.kind == "count" and columns:
        raise DocumentError(f"{where}: a count takes column=value fields only")
    return filters, columns


def resolve(column: Column, names: list, where: str) -> Column:
    """The column as the file names it: the whole field if it is a column's name, else
    `name[:spec][ as header]`."""
    if column.name in names:
        return column
    text, header = column.name, ""
    if " as " in text:
        text, header = (part.strip() for part in text.rsplit(" as ", 1))
    name, spec = text, ""
    if text not in names and ":" in text:
        name, spec = (part.strip() for part in text.rsplit(":", 1))
        if not FORMAT.fullmatch(spec):
            raise DocumentError(f"{where}: {spec!r} is no format (a format() spec such as .3f, "
                                "or code)")
    if name not in names:
        raise DocumentError(f"{where}: no column {name!r} (its columns: {', '.join(names)})")
    return Column(name, spec, header)


def markdown_table(headers: list, rows: list) -> str:
    """GitHub markdown, as report.py writes its tables ('|' escaped)."""
    escape = lambda value: str(value).replace("|", "\\|").replace("\n", " ")  # noqa: E731
    cells = lambda values: "| " + " | ".join(escape(v) for v in values) + " |"  # noqa: E731
    return "\n".join([cells(headers), "|" + "|".join("---" for _ in headers) + "|"]
                     + [cells(row) for row in rows])


def fill(placeholder: Placeholder, results: Results, where: str) -> str:
    """The text a placeholder stands for."""
    where = f"{where}: {placeholder.text}"
    rows, names = results.rows(placeholder.source, where)
    filters, columns = split_fields(placeholder, names, where)
    for column, value, keep in filters:
        kept = [row for row in rows if (" ".join(row.get(column, "").split()) == value) == keep]
        if not kept:
            values = sorted({" ".join(row.get(column, "").split()) for row in rows})
            raise DocumentError(f"{where}: no row with {column}{'=' if keep else '!='}{value!r} among "
                                f"those kept so far ({column} holds: {', '.join(map(repr, values))})")
        rows = kept
    if placeholder.kind == "count":
        return str(len(rows))
    if placeholder.kind == "table":
        columns = columns or [Column(name) for name in names]
        body = [[column.show(row.get(column.name, ""), where) for column in columns] for row in rows]
        return markdown_table([column.header or column.name for column in columns], body)
    if len(rows) != 1:
        raise DocumentError(f"{where}: picks {len(rows)} rows, not one: add a column=value field")
    return columns[0].show(rows[0].get(columns[0].name, ""), where)


def render(template: str, results: Results, name: str = "template") -> str:
    """The document a template's text renders to. `name` (the template's path) heads the
    note that replaces its leading comment, and every error."""
    comment = LEADING_COMMENT.match(template)
    skipped = comment.end() if comment else 0
    text, note = template[skipped:], NOTE.format(template=name) if comment else ""
    first_line = template.count("\n", 0, skipped) + 1
    pieces, position = [], 0

    def literal(end: int):
        piece = text[position:end]
        for brace in ("{{", "}}"):
            if brace in piece:
                line = first_line + text.count("\n", 0, position + piece.index(brace))
                raise DocumentError(f"{name} line {line}: an unmatched {brace!r}")
        pieces.append(piece)

    for match in PLACEHOLDER.finditer(text):
        where = f"{name} line {first_line + text.count(chr(10), 0, match.start())}"
        placeholder = parse(match.group(1), where)
        if placeholder.kind == "table":
            starts_line = match.start() == 0 or text[match.start() - 1] == "\n"
            ends_line = match.end() == len(text) or text[match.end()] == "\n"
            if not (starts_line and ends_line):
                raise DocumentError(f"{where}: {placeholder.text}: a table stands on lines of its own")
        literal(match.start())
        pieces.append(fill(placeholder, results, where))
        position = match.end()
    literal(len(text))
    return note + "".join(pieces)


def render_document(document: str, root: str = ROOT, results: Results | None = None) -> str:
    """A document's text as rendered from its template (DOCUMENTS[document])."""
    template = DOCUMENTS[document]
    path = os.path.join(root, template)
    if not os.path.isfile(path):
        raise DocumentError(f"{template} is missing (the template of {document})")
    with open(path, encoding="utf-8") as file:
        return render(file.read(), results or Results(os.path.join(root, REPORTS)), template)


def rendered_documents(root: str = ROOT, reports: str | None = None) -> dict:
    """{document path (relative to root): its text as rendered from its template}."""
    results = Results(reports or os.path.join(root, REPORTS))
    return {document: render_document(document, root, results) for document in DOCUMENTS}


def first_difference(expected: str, actual: str) -> str | None:
    """'line N: expected ... / found ...' where two texts first differ, or None."""
    if expected == actual:
        return None
    wanted, found = expected.splitlines(), actual.splitlines()
    for number, (a, b) in enumerate(zip(wanted, found), 1):
        if a != b:
            return f"line {number}: the template renders {a!r}, the file has {b!r}"
    number = min(len(wanted), len(found)) + 1
    if len(wanted) != len(found):
        return (f"line {number}: the template renders {len(wanted)} lines, the file has "
                f"{len(found)}")
    return "the line endings differ"


def write_text(path: str, text: str):
    def write(temporary):
        with open(temporary, "w", encoding="utf-8", newline="\n") as file:
            file.write(text)
    write_atomically(path, write)


def update(root: str = ROOT, check: bool = False, reports: str | None = None) -> int:
    """Render every document; write those that changed (atomically), or with `check`
    write nothing and print where each differs. Returns the number that differ(ed)."""
    differing = 0
    for document, text in rendered_documents(root, reports).items():
        path = os.path.join(root, document)
        current = None
        if os.path.exists(path):
            with open(path, encoding="utf-8", newline="") as file:
                current = file.read()
        if current == text:
            print(f"{document} is up to date")
            continue
        differing += 1
        if check:
            print(f"{document} differs from the rendering of {DOCUMENTS[document]}:")
            sys.stdout.writelines(difflib.unified_diff(
                (current or "").splitlines(True), text.splitlines(True),
                f"{document} (as it is)", f"{document} (rendered)", n=1))
        else:
            write_text(path, text)
            print(f"wrote {document}")
    if check and differing:
        print(f"{differing} document(s) differ: `python -m analysis.documents` renders them")
    return differing


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m analysis.documents",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true",
                        help="write nothing: print where each document differs from its "
                             "rendering, and exit 1 if one does")
    parser.add_argument("--rerun", action="store_true",
                        help="with --check: also measure the results files' cheap rows again with "
                             "the commands that wrote them, and exit 1 if a cell differs (analysis.rerun)")
    args = parser.parse_args(argv)
    if args.rerun and not args.check:
        parser.error("argument --rerun: checks the results files; use it with --check")
    with reported():
        differing = update(check=args.check)
        if args.rerun:
            from analysis import rerun  # the commands load TensorFlow; the renderer does not

            differing += rerun.check()
        return 1 if differing and args.check else 0


if __name__ == "__main__":
    sys.exit(main())
