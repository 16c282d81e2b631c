"""The solution markers of the assignment files, and the starter's text made from them.

In the solution, the lines a student writes stand between two whole-line comments:

    # BEGIN SOLUTION 2(ii) il_loss
    ...the solution's lines...
    # END SOLUTION

tagged with the handout's problem number and the part's id (hri.parts.PARTS, the one
table of the parts). `find_regions` reads them and refuses, with the file and the line, a
marker that is malformed, unpaired, nested, unknown, in another file than its part's, or
outside its part's functions; `starter_text` replaces each region with the course's frame
and a `raise NotImplementedError(...)` that hri.parts.unfilled_part recognizes, so the
file still imports and a script that reaches the part says which one it is.
"""
from __future__ import annotations

import ast
import io
import json
import re
import tokenize
from dataclasses import dataclass

from hri.parts import PART_IDS, PARTS, Part, unfilled_message

FRAME_START = "######### Your code starts here #########"
FRAME_END = "########## Your code ends here ##########"
BEGIN = re.compile(r"(?P<indent>[ \t]*)# BEGIN SOLUTION (?P<number>\S+) (?P<id>\S+)[ \t]*")
END = re.compile(r"(?P<indent>[ \t]*)# END SOLUTION[ \t]*")
# A whole-line comment that mentions a marker's words: it must then be one of the two forms.
MARKER_LIKE = re.compile(r"[ \t]*#.*\b(BEGIN|END)\s+SOLUTION\b", re.IGNORECASE)
LINE_WIDTH = 99  # where the starter's raise wraps its message


class MarkerError(ValueError):
    """A marker the starter cannot use; the message names the file and the line."""


@dataclass(frozen=True)
class Region:
    """The lines of one part in one function: `begin` and `end` are the marker lines
    (1-based), `lines` the solution's lines between them."""
    part: Part
    function: str
    begin: int
    end: int
    indent: str
    lines: tuple[str, ...]


def marker_lines(text: str, file: str) -> dict[int, str]:
    """The whole-line comments of the Python source `text` that are, or try to be, solution
    markers: line number (1-based) -> the line. A docstring that shows a marker is text,
    not a marker."""
    found = {}
    try:
        for token in tokenize.generate_tokens(io.StringIO(text).readline):
            if (token.type == tokenize.COMMENT and not token.line[:token.start[1]].strip()
                    and MARKER_LIKE.match(token.line)):
                found[token.start[0]] = token.line.rstrip("\r\n")
    except (tokenize.TokenError, SyntaxError) as err:
        raise MarkerError(f"{file}: does not parse ({err})") from None
    return found


def find_regions(text: str, file: str) -> list[Region]:
    """The marked regions of the assignment file `file` (its name, as hri.parts.PARTS gives
    it) whose source is `text`. Raises MarkerError for a marker that cannot be used, and
    where a function of the file's parts has no region."""
    lines = text.splitlines()
    markers = marker_lines(text, file)
    functions = _functions_by_line(text, file, markers)
    regions, open_at, open_match = [], None, None
    for number, line in sorted(markers.items()):
        where = f"{file}:{number}"
        begin, end = BEGIN.fullmatch(line), END.fullmatch(line)
        if begin:
            if open_at is not None:
                raise MarkerError(f"{where}: BEGIN SOLUTION inside the region opened at line "
                                  f"{open_at}: regions do not nest (close it with END SOLUTION first)")
            part = _known_part(begin["id"], begin["number"], file, where)
            open_at, open_match = number, (begin, part)
        elif end:
            if open_at is None:
                raise MarkerError(f"{where}: END SOLUTION without a BEGIN SOLUTION before it")
            begin_match, part = open_match
            function = functions.get(open_at)
            if function is None or functions.get(number) != function:
                raise MarkerError(f"{file}:{open_at}: the region of {part.id} must lie inside "
                                  f"one function, {' or '.join(part.functions)}")
            if function not in part.functions:
                raise MarkerError(f"{file}:{open_at}: the region of {part.id} is in {function}; "
                                  f"{part.id} is {' and '.join(part.functions)}")
            twin = next((r for r in regions if r.part == part and r.function == function), None)
            if twin is not None:
                raise MarkerError(f"{file}:{open_at}: a second region of {part.id} in {function} "
                                  f"(the first begins at line {twin.begin})")
            regions.append(Region(part, function, open_at, number, begin_match["indent"],
                                  tuple(lines[open_at:number - 1])))
            open_at = open_match = None
        else:
            raise MarkerError(f"{where}: a malformed marker {line.strip()!r}: write "
                              "'# BEGIN SOLUTION <number> <part id>' or '# END SOLUTION', "
                              "each alone on its line")
    if open_at is not None:
        raise MarkerError(f"{file}:{open_at}: BEGIN SOLUTION without an END SOLUTION after it")
    for part in (p for p in PARTS if p.file == file):
        for function in part.functions:
            if not any(r.part == part and r.function == function for r in regions):
                raise MarkerError(f"{file}: no region of {part.id} in {function}: mark its lines "
                                  f"with '# BEGIN SOLUTION {part.number} {part.id}' ... "
                                  "'# END SOLUTION'")
    return regions


def starter_text(text: str, file: str, blank: set[str] | None = None) -> str:
    """The starter's version of the assignment file `file` whose source is `text`: the
    region of every part in `blank` (default: all) replaced by the course's frame and a
    raise, the other regions kept as they are; no marker lines are left."""
    regions = find_regions(text, file)
    lines = text.splitlines(keepends=True)
    newline = "\n"
    for region in reversed(regions):  # from the end, so earlier line numbers stay valid
        if blank is None or region.part.id in blank:
            body = frame(region.indent, unfilled_message(region.part, region.function))
        else:
            body = [line if line.endswith(newline) else line + newline
                    for line in lines[region.begin:region.end - 1]]
        lines[region.begin - 1:region.end] = body
    result = "".join(lines)
    try:
        compile(result, file, "exec")
    except SyntaxError as err:
        raise MarkerError(f"{file}:{err.lineno}: the starter's text would not parse ({err.msg}): "
                          "does a region hold a whole statement?") from None
    return result


def frame(indent: str, message: str) -> list[str]:
    """The course's frame around a raise of `message`, at `indent`, as lines."""
    opening = f"{indent}raise NotImplementedError("
    width = LINE_WIDTH - len(opening) - 3  # the quotes and the closing parenthesis
    chunks = [""]
    for word in re.findall(r"\S+\s*", message):  # each word with the spaces after it
        if chunks[-1] and len(chunks[-1]) + len(word.rstrip()) > width:
            chunks.append("")
        chunks[-1] += word
    literals = [json.dumps(chunk) for chunk in chunks]
    raise_lines = [opening + literals[0]]
    raise_lines += [" " * len(opening) + literal for literal in literals[1:]]
    raise_lines[-1] += ")"
    return [f"{indent}{FRAME_START}\n", *(line + "\n" for line in raise_lines),
            f"{indent}{FRAME_END}\n"]


def unwritten_parts(text: str, file: str) -> list[tuple[Part, str]]:
    """(part, function) for each function of `file`'s parts that still holds the starter's
    raise, in `text` (a student's file). A file that does not parse gives none."""
    try:
        tree = ast.parse(text)
    except SyntaxError:
        return []
    found = []
    for node in ast.walk(tree):
        if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        for part in PARTS:
            if part.file != file or node.name not in part.functions:
                continue
            message = unfilled_message(part, node.name)
            if any(_raises(statement, message) for statement in ast.walk(node)):
                found.append((part, node.name))
    return found


def _raises(node: ast.AST, message: str) -> bool:
    """Whether `node` is `raise NotImplementedError(message)`."""
    if not isinstance(node, ast.Raise) or not isinstance(node.exc, ast.Call):
        return False
    call = node.exc
    return (isinstance(call.func, ast.Name) and call.func.id == "NotImplementedError"
            and len(call.args) == 1 and isinstance(call.args[0], ast.Constant)
            and call.args[0].value == message)


def _known_part(part_id: str, number: str, file: str, where: str) -> Part:
    part = PART_IDS.get(part_id)
    if part is None:
        raise MarkerError(f"{where}: unknown part {part_id!r}: the parts are "
                          f"{', '.join(PART_IDS)} (hri/parts.py)")
    if part.file != file:
        raise MarkerError(f"{where}: part {part_id} belongs in {part.file}, not {file}")
    if part.number != number:
        raise MarkerError(f"{where}: part {part_id} is Problem {part.number}, not {number}")
    return part


def _functions_by_line(text: str, file: str, markers: dict[int, str]) -> dict[int, str]:
    """For each line of `text`, the innermost function (def) around it, where there is one."""
    try:
        tree = ast.parse(text, file)
    except SyntaxError as err:
        raise MarkerError(f"{file}:{err.lineno}: does not parse ({err.msg})") from None
    owner: dict[int, tuple[int, str]] = {}  # line -> (the def's first line, its name)
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for line in range(node.lineno, node.end_lineno + 1):
                if line not in owner or owner[line][0] < node.lineno:  # the innermost def
                    owner[line] = (node.lineno, node.name)
    # A comment after a function's last statement lies outside its end_lineno: the marker
    # that closes a region is such a comment, so it belongs to the def of the line above it.
    for number in sorted(markers):
        if number not in owner and number - 1 in owner:
            owner[number] = owner[number - 1]
    return {line: name for line, (_, name) in owner.items()}
