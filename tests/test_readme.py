"""The README's claims that a test can hold: its results table is report.py's."""
import os
import re

import report

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def summary_block(path: str) -> str:
    text = open(path, encoding="utf-8").read()
    found = re.search(re.escape(report.SUMMARY_START) + r"\n(.*?)\n" + re.escape(report.SUMMARY_END),
                      text, re.S)
    assert found, f"{path} has no summary table between the report's markers"
    return found.group(1)


def test_the_readme_results_table_is_the_reports():
    """`python report.py` writes the table into reports/results.md; the README carries the
    same lines (copy them over after rerunning the report)."""
    readme = summary_block(os.path.join(ROOT, "README.md"))
    results = summary_block(os.path.join(ROOT, "reports", "results.md"))
    assert readme == results
