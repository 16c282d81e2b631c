"""The submitted policies' checks, written once for the visible and the hidden ones: each
policy file drives seeded episodes of its scenario (hri.evaluation.rollout, the loop of the
test scripts); the simulator and the scoring run here, only the network in the sandbox."""
from __future__ import annotations

import pytest

from coursekit.checks import support
from coursekit.checks.report import FRACTION, PARTIAL_CREDIT
from coursekit.checks.support import CheckFailed, graded
from hri.evaluation import rollout
from hri.policy_files import policy_name
from utils import goals

# Each policy the handout asks for, and its problem: (kind, scenario, goal, problem).
POLICIES = (
    [("IL", "intersection", goal, "2(iv)") for goal in goals["intersection"]]
    + [("ILDIST", "intersection", goal, "2(x)") for goal in goals["intersection"]]
    + [("CoIL", "intersection", goal, "3(iii)") for goal in goals["intersection"]]
    + [("ILDIST", "lanechange", goal, "4(iv)") for goal in goals["lanechange"]]
)


# A policy below its bar earns part of its points, in proportion to its success rate
# between CREDIT_FLOOR of the bar (none) and the bar (all): a TA's scale, on which a policy
# a few episodes short of the bar loses a few hundredths of the points, and one that
# succeeds at half the bar's rate or less, far from driving its goal, earns nothing.
CREDIT_FLOOR = 0.5


def parameters(points: float, by_problem: dict | None = None):
    """pytest parameters (kind, scenario, goal), one per policy, each worth `points` (or
    `by_problem[its problem]`), paid in part below the bar (credit)."""
    by_problem = by_problem or {}
    return [pytest.param(kind, scenario, goal,
                         marks=graded(by_problem.get(number, points), number=number)(
                             **{PARTIAL_CREDIT: True}),
                         id=f"{kind}-{scenario}-{goal}")
            for kind, scenario, goal, number in POLICIES]


def credit(rate: float, bar: float) -> float:
    """The share of a policy check's points that a success rate earns: 0 at CREDIT_FLOOR of
    the bar or below, rising in proportion to the rate, to 1 at the bar and above."""
    floor = CREDIT_FLOOR * bar
    return min(1.0, max(0.0, (rate - floor) / (bar - floor)))


def success(sandbox, kind: str, scenario: str, goal: str, seeds, bar: float, record_property):
    """The policy's action changes with its observation (a constant one earns nothing) and
    its success rate over `seeds` may be at `bar` (support.meets): all the points. Below,
    the check fails with the share of the points that its rate earns (credit)."""
    name = policy_name(scenario, goal, kind)
    command = goals[scenario].index(goal) if kind == "CoIL" else None
    act = support.policy_act(sandbox, name, kind, scenario, command)
    # a constant action drives some episodes (straight ahead), and earns nothing
    support.require_policy_reads_observations(act, scenario, goal, name, seeds[0])
    result = rollout(scenario, goal, act, len(seeds), seed=list(seeds))
    line = support.success_line(result, bar)
    if not support.meets(result, bar):
        # computed here, in the grader's process, from the episodes it ran
        fraction = credit(result.success_rate, bar)
        record_property(FRACTION, fraction)
        commanded = f", commanded u = {command} ({goal})" if command is not None else ""
        raise CheckFailed(f"policies/{name}.keras {line}{commanded}: it earns {fraction:.0%} of "
                          f"the points (all at the bar, none at a rate of {CREDIT_FLOOR * bar:.2f} "
                          "or below)")
    record_property("note", line)
