"""The results files under reports/ that the documents are rendered from and that
analysis.rerun holds to their commands: each file read once, its rows as text."""
from __future__ import annotations

import csv
import json
import os

from hri.errors import UserError

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
REPORTS = "reports"


class DocumentError(UserError):
    """A template that cannot be rendered: a bad placeholder, or a value it names is missing."""


class Results:
    """The results files under `reports`, each read once."""

    def __init__(self, reports: str):
        self.reports = reports
        self._files = {}

    def shown(self, name: str) -> str:
        """A file's path for a message: relative to the repository where it lies in it."""
        path = os.path.abspath(os.path.join(self.reports, name))
        inside = os.path.commonpath([path, ROOT]) == ROOT
        return os.path.relpath(path, ROOT) if inside else path

    def _load(self, name: str):
        if name not in self._files:
            path = os.path.join(self.reports, name)
            if not name.endswith((".csv", ".json")):
                raise DocumentError(f"{self.shown(name)}: a placeholder reads a .csv or a .json file")
            if not os.path.isfile(path):
                raise DocumentError(f"{self.shown(name)} is missing (a placeholder reads it)")
            with open(path, encoding="utf-8", newline="") as file:
                self._files[name] = json.load(file) if name.endswith(".json") else list(csv.DictReader(file))
        return self._files[name]

    def rows(self, source: str, where: str) -> tuple[list, list]:
        """(rows, column names) of `source`: 'file.csv' or 'file.json#section'."""
        name, _, section = source.partition("#")
        path = self.shown(name.strip())
        try:
            content = self._load(name.strip())
        except DocumentError as err:
            raise DocumentError(f"{where}: {err}") from None
        if isinstance(content, dict):
            if not section:
                raise DocumentError(f"{where}: {path} holds sections; name one after '#' "
                                    f"({', '.join(content)})")
            if section.strip() not in content:
                raise DocumentError(f"{where}: {path} has no section {section.strip()!r} "
                                    f"(its sections: {', '.join(content)})")
            rows = content[section.strip()]
        elif section:
            raise DocumentError(f"{where}: {path} has no sections (drop '#{section}')")
        else:
            rows = content
        if not isinstance(rows, list) or not all(isinstance(row, dict) for row in rows):
            raise DocumentError(f"{where}: {path}{'#' + section if section else ''} is not a list of rows")
        rows = [{str(key): "" if value is None else str(value) for key, value in row.items()}
                for row in rows]
        names = list(rows[0]) if rows else []
        for row in rows[1:]:
            names += [key for key in row if key not in names]
        return rows, names
