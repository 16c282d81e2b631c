"""The results report that `report.py` writes: what it measures (evaluations), its tables
and results.json (tables), its figures (figures) and the prose of results.md (markdown)."""
from __future__ import annotations

from carlo.files import write_atomically


def write_text(path: str, text: str):
    """Write `text` atomically: a temporary file beside `path`, then a rename."""
    def write(temporary):
        with open(temporary, "w", encoding="utf-8") as file:
            file.write(text)
    write_atomically(path, write)
