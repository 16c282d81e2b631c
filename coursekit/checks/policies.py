"""The submitted policies' checks, written once for the visible and the hidden ones: each
policy file drives seeded episodes of its scenario (hri.evaluation.rollout, the loop of the
test scripts); the simulator and the scoring run here, only the network in the sandbox."""
from __future__ import annotations

import pytest

from coursekit.checks import support
from coursekit.checks.support import graded, require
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


def parameters(points: float, by_problem: dict | None = None):
    """pytest parameters (kind, scenario, goal), one per policy, each worth `points` (or
    `by_problem[its problem]`)."""
    by_problem = by_problem or {}
    return [pytest.param(kind, scenario, goal,
                         marks=graded(by_problem.get(number, points), number=number),
                         id=f"{kind}-{scenario}-{goal}")
            for kind, scenario, goal, number in POLICIES]


def success(sandbox, kind: str, scenario: str, goal: str, seeds, bar: float, record_property):
    """The policy's action changes with its observation (a constant one earns nothing) and
    its success rate over `seeds` may be at `bar` (support.meets)."""
    name = policy_name(scenario, goal, kind)
    command = goals[scenario].index(goal) if kind == "CoIL" else None
    act = support.policy_act(sandbox, name, kind, scenario, command)
    # a constant action drives some episodes (straight ahead), and earns nothing
    support.require_policy_reads_observations(act, scenario, goal, name, seeds[0])
    result = rollout(scenario, goal, act, len(seeds), seed=list(seeds))
    line = support.success_line(result, bar)
    require(support.meets(result, bar), f"policies/{name}.keras {line}"
            + (f", commanded u = {command} ({goal})" if command is not None else ""))
    record_property("note", line)
