"""The project's targets: the one table of the bars that the report, the tests, the benches,
the grader's hidden policy checks and the train scripts' driving check
(hri.evaluation.DrivingCheck) hold the results to.

Each row names who is measured (a policy kind, or a simulated driver), the scenario, the
goal, what is measured and the bar. The handout sets no bar (it asks for the success rates
to be reported); these are the project's own:

- success rate: a shipped policy over seeded episodes (`evaluation.rollout`, the loop of
  test_il.py, test_ildist.py and test_coil.py); CoIL's goal is the command u, IL's "all"
  succeeds at any target. The scripted experts, in every scenario and goal, likewise.
  Goal "another person's drives": each goal's policy, the default command trained on a
  person's intersection files other than ours (the course's); the learning-curve benches
  draw this bar as the line a policy must reach on N drives.
- intent accuracy: the share of episodes whose overall prediction is the driver's goal
  (`intent_inference.py --driver D`, the course's rule), or of recorded drives
  (`--demonstrations DIR`, goal "recorded drives").
- assistance lift: assisted minus alone success, over paired episodes
  (`shared_autonomy.py --driver human`), at least the bar.
- assistance cost: alone minus assisted success (`--driver expert`), at most the bar.
"""
from __future__ import annotations

from dataclasses import dataclass

SUCCESS = "success rate"
INTENT = "intent accuracy"
LIFT = "assistance lift"
COST = "assistance cost"
MEASURES = (SUCCESS, INTENT, LIFT, COST)
EVERY = "every"  # a row for every scenario or every goal
RECORDED = "recorded drives"  # intent accuracy over recorded demonstrations
OTHER_PERSON = "another person's drives"  # the default recipe trained on a held-out person's files


@dataclass(frozen=True)
class Target:
    who: str  # a policy kind (IL, ILDIST, CoIL) or a driver (expert, human)
    scenario: str  # a scenario, or EVERY
    goal: str  # a goal name, "all" (IL: any target), EVERY, or RECORDED
    measure: str  # one of MEASURES
    bar: float

    @property
    def at_most(self) -> bool:
        """True where the result must stay at or below the bar (a cost)."""
        return self.measure == COST

    def met(self, value: float) -> bool:
        """Whether `value` (a rate, an accuracy, or assisted minus alone) meets the bar."""
        return value >= -self.bar if self.at_most else value >= self.bar

    def text(self) -> str:
        """'>= 0.98', 'lift >= 0.15', 'cost <= 0.02': the bar as the report's tables show it."""
        if self.measure == LIFT:
            return f"lift >= {self.bar:.2f}"
        if self.measure == COST:
            return f"cost <= {self.bar:.2f}"
        return f">= {self.bar:.2f}"


def _rows(who, scenario, goals, measure, bar):
    return [Target(who, scenario, goal, measure, bar) for goal in goals]


INTERSECTION = ("left", "straight", "right")
TARGETS: tuple[Target, ...] = tuple(
    _rows("IL", "intersection", INTERSECTION, SUCCESS, 0.98)
    + _rows("IL", "intersection", ["all"], SUCCESS, 0.90)
    + _rows("ILDIST", "intersection", INTERSECTION, SUCCESS, 0.95)
    + _rows("ILDIST", "lanechange", ("left", "right"), SUCCESS, 0.99)
    + _rows("ILDIST", "circularroad", ("inner", "outer"), SUCCESS, 0.95)
    + _rows("CoIL", "intersection", INTERSECTION, SUCCESS, 0.98)
    + [Target(kind, "intersection", OTHER_PERSON, SUCCESS, 0.95) for kind in ("IL", "ILDIST", "CoIL")]
    + _rows("expert", EVERY, [EVERY], SUCCESS, 0.99)
    # Intent: the shipped ILDIST networks read the simulated keyboard human in every
    # scenario, the expert in lanechange (in the intersection they model the keyboard
    # human, not the path tracker), and the keyboard human's recorded drives.
    + _rows("expert", "lanechange", [EVERY], INTENT, 0.95)
    + [Target("human", scenario, EVERY, INTENT, 0.95)
       for scenario in ("intersection", "lanechange", "circularroad")]
    + _rows("human", "intersection", [RECORDED], INTENT, 0.90)
    # ... and every simulated person's recorded drives, by the course's rule, the people the
    # networks learnt from and those held out (carlo.people; bench.intent_people).
    + _rows("people", "intersection", [RECORDED], INTENT, 0.98)
    # Shared autonomy: it lifts the simulated keyboard human and costs the expert little.
    + [Target("human", scenario, EVERY, LIFT, 0.15) for scenario in ("lanechange", "circularroad")]
    + [Target("expert", scenario, EVERY, COST, 0.02) for scenario in ("lanechange", "circularroad")]
)


def targets(measure: str, who: str | None = None) -> list[Target]:
    """The rows of one measure (and one policy kind or driver), in the table's order."""
    return [t for t in TARGETS if t.measure == measure and who in (None, t.who)]


def find(measure: str, who: str, scenario: str, goal: str = EVERY) -> Target | None:
    """The row for (measure, who, scenario, goal), or None where no bar is set."""
    for t in TARGETS:
        if (t.measure, t.who, t.goal) == (measure, who, goal) and t.scenario in (scenario, EVERY):
            return t
    return None


def policy_targets() -> list[Target]:
    """The shipped imitation policies' success bars (IL, ILDIST, CoIL), in the table's order."""
    return [t for t in targets(SUCCESS) if t.who in ("IL", "ILDIST", "CoIL") and t.goal != OTHER_PERSON]
