"""Partial credit by rate: a policy check below its bar pays in proportion to how close its
success rate comes (coursekit.checks.policies.credit), from the fraction the check records
in the grader's process, through the report plugin's outcome, to results.json, check's
lines, grade's summary and grade-all's grades.csv. A check not marked for partial credit,
or one that fails other than by its verdict, earns 0 whatever it recorded.
"""
from __future__ import annotations

import csv
import json
import os
import re

import numpy as np
import pytest

from coursekit.check import report_lines
from coursekit.checks import policies, support
from coursekit.checks.report import FRACTION, PARTIAL_CREDIT
from coursekit.checks.support import CheckFailed
from coursekit.grade import result_entry, summary_lines, write_results
from coursekit.grader import grade_all
from hri.evaluation import RolloutResult
from conftest import ROOT, check_outcomes

HIGH_BAR = 0.98  # the hidden bar of IL and CoIL (hri.targets)


def episodes(successes: int, count: int = 100) -> RolloutResult:
    success = np.arange(count) < successes
    return RolloutResult("intersection", "left", np.arange(count), success,
                         np.where(success, 0, -1), np.zeros(count, bool), np.full(count, 50))


class ConstantPolicySandbox:
    """A sandbox whose IL policy for the intersection gives one action for every observation."""

    def __init__(self, tree):
        self.tree = tree

    def call(self, op, arrays, **params):
        if not arrays:
            return {"inputs": [[None, 5]], "outputs": [[None, 2]]}, []
        return {}, [np.tile([0.0, 0.5], (len(arrays[0]), 1))]


def hidden_check(tmp_path, monkeypatch, successes: int):
    """policies.success on 100 episodes of which `successes` succeed: (the properties it
    recorded, the CheckFailed it raised or None)."""
    (tmp_path / "policies").mkdir(exist_ok=True)
    (tmp_path / "policies" / "intersection_left_IL.keras").write_bytes(b"")
    monkeypatch.setattr(support, "require_policy_reads_observations", lambda *args: None)
    monkeypatch.setattr(policies, "rollout", lambda *args, **kwargs: episodes(successes))
    recorded = []
    try:
        policies.success(ConstantPolicySandbox(str(tmp_path)), "IL", "intersection", "left",
                         range(100), HIGH_BAR, lambda key, value: recorded.append((key, value)))
    except CheckFailed as failed:
        return dict(recorded), failed
    return dict(recorded), None


def test_94_of_100_against_098_earns_part_of_the_points(tmp_path, monkeypatch):
    recorded, failed = hidden_check(tmp_path, monkeypatch, 94)
    assert failed is not None and "succeeded in 94 of 100 episodes" in str(failed)
    assert 0.5 < recorded[FRACTION] < 1
    assert f"it earns {recorded[FRACTION]:.0%} of the points" in str(failed)
    entry = result_entry(catalog_entry(2), {"passed": False, "fraction": recorded[FRACTION]})
    assert 1 < entry["score"] < 2 and entry["status"] == "failed"


def test_at_the_bar_full_points(tmp_path, monkeypatch):
    recorded, failed = hidden_check(tmp_path, monkeypatch, 98)
    assert failed is None and FRACTION not in recorded
    assert recorded["note"].startswith("succeeded in 98 of 100 episodes")


def test_far_below_the_bar_nothing(tmp_path, monkeypatch):
    recorded, failed = hidden_check(tmp_path, monkeypatch, 40)
    assert failed is not None and recorded[FRACTION] == 0
    assert result_entry(catalog_entry(2), {"passed": False, "fraction": 0.0})["score"] == 0


def test_credit_is_linear_from_half_the_bar_to_the_bar():
    assert policies.credit(HIGH_BAR, HIGH_BAR) == 1 and policies.credit(1.0, HIGH_BAR) == 1
    assert policies.credit(HIGH_BAR / 2, HIGH_BAR) == 0 and policies.credit(0.0, HIGH_BAR) == 0
    assert policies.credit(0.75 * HIGH_BAR, HIGH_BAR) == pytest.approx(0.5)
    rates = np.linspace(0, 1, 101)
    assert np.all(np.diff([policies.credit(rate, 0.5) for rate in rates]) >= 0)


def test_every_policy_check_is_marked_for_partial_credit():
    for param in policies.parameters(2):
        (mark,) = param.marks
        assert mark.name == "graded" and mark.kwargs[PARTIAL_CREDIT] is True, param.id


# ---- the plumbing: record_property -> outcome -> results.json, check's and grade's lines ----
CHECKS = '''
import pytest
from coursekit.checks.report import FRACTION, PARTIAL_CREDIT
from coursekit.checks.support import CheckFailed
from coursekit.sandbox import CallFailed

GRADED = pytest.mark.graded(points=2, part=None, number="2(iv)")
PARTIAL = GRADED(**{PARTIAL_CREDIT: True})


@PARTIAL
def test_short_of_the_bar(record_property):
    record_property(FRACTION, 0.8)
    raise CheckFailed("succeeded in 90 of 100 episodes")


@GRADED
def test_not_marked_for_partial_credit(record_property):
    record_property(FRACTION, 0.8)
    raise CheckFailed("a verdict")


@PARTIAL
@pytest.mark.parametrize("error", [CallFailed("the worker died"), TypeError("a bug of the grader's")],
                         ids=["a call that gave no answer", "the grader's own error"])
def test_failed_other_than_by_its_verdict(record_property, error):
    record_property(FRACTION, 0.8)
    raise error


@PARTIAL
@pytest.mark.parametrize("value", ["0.8", float("nan"), True])
def test_a_fraction_that_is_no_number(record_property, value):
    record_property(FRACTION, value)
    raise CheckFailed("a verdict")
'''


def catalog_entry(points: float, name: str = "IL policy, intersection left", path: str = "test_policies.py"):
    return {"nodeid": name, "points": float(points), "part": None, "number": "2(iv)",
            "name": name, "path": path}


def test_only_a_partial_credit_checks_own_verdict_carries_a_fraction(tmp_path):
    outcomes = check_outcomes(tmp_path, CHECKS)
    assert len(outcomes) == 7
    assert outcomes["test_short_of_the_bar"][FRACTION] == 0.8
    for name, outcome in outcomes.items():
        if name != "test_short_of_the_bar":
            assert FRACTION not in outcome, name
            assert result_entry(catalog_entry(2, name), outcome)["score"] == 0, name
    entry = result_entry(catalog_entry(2), outcomes["test_short_of_the_bar"])
    assert (entry["score"], entry["max_score"], entry["status"]) == (1.6, 2, "failed")


def test_partial_points_reach_results_check_grade_and_the_class_csv(tmp_path):
    tests = [result_entry(catalog_entry(2, "IL policy, intersection left"),
                          {"passed": False, "fraction": 0.8, "output": "succeeded in 90 of 100"}),
             result_entry(catalog_entry(2, "IL policy, intersection straight"), {"passed": True}),
             result_entry(catalog_entry(2, "IL policy, intersection right"),
                          {"passed": False, "output": "succeeded in 20 of 100"})]
    score = sum(test["score"] for test in tests)
    results = {"score": round(score, 4), "output": "", "tests": tests}
    path = write_results(str(tmp_path / "results.json"), results)
    with open(path, encoding="utf-8") as file:
        written = json.load(file)
    assert [test["score"] for test in written["tests"]] == [1.6, 2, 0]
    assert grade_all.valid_results(written)

    lines = report_lines(tests)
    assert lines[0] == "2(iv)  3.6 of 6"
    assert "    failed: IL policy, intersection left (1.6 of 2 points)" in lines
    assert "    failed: IL policy, intersection right" in lines
    assert summary_lines(tests) == ["2(iv)  3.6 of 6 (2 checks failed, 1 for part of its points)"]

    outcome = grade_all.Outcome("alice", written)
    csv_path = grade_all.write_grades(str(tmp_path / "grades.csv"), [outcome], grade_all.columns([outcome]))
    with open(csv_path, newline="", encoding="utf-8") as file:
        rows = list(csv.reader(file))
    assert rows[0][:3] == ["student", "2(iv)", "total"] and rows[1][:3] == ["alice", "3.6", "3.6"]


def test_the_guides_example_is_what_the_grader_pays(tmp_path, monkeypatch):
    """docs/grading.md's worked example of the scale, and check's line for it, as the
    check and result_entry compute them."""
    with open(os.path.join(ROOT, "docs", "grading.md"), encoding="utf-8") as file:
        section = file.read().split("## Partial credit for a policy", 1)[1].split("\n## ", 1)[0]
    example = re.search(r"(\d+) of (\d+) episodes against a bar of ([\d.]+) earns ([\d.]+) of "
                        r"(\d+) points", section)
    successes, episodes_run, bar, earned, points = example.groups()
    assert (int(episodes_run), float(bar)) == (100, HIGH_BAR)
    recorded, _ = hidden_check(tmp_path, monkeypatch, int(successes))
    entry = result_entry(catalog_entry(float(points)), {"passed": False, "fraction": recorded[FRACTION]})
    assert f"{entry['score']:g}" == earned
    check_line = report_lines([entry])[1]
    assert check_line.endswith(f"({earned} of {points} points)")
    assert f"({earned} of {points} points)" in section
