"""The hidden checks' own inputs and references: seeds the starter never uses, the
solution's functions and the grader's networks, all from the grader's tree."""
from __future__ import annotations

import os

from coursekit.checks.support import ROOT
from hri.parts import assignment_part

# The starter's scripts draw seeds from 0 up (the test scripts' episodes, the report's
# 1000, collect_data's drives) and from 1,000,000 (shared_autonomy --record); the grader's
# episodes start far above both.
EPISODE_SEEDS = range(40_000_000, 40_000_100)
INTENT_SEED = 40_100_000  # the first of the intent and assistance runs' episodes
INPUT_SEED = 7_531  # the hidden checks' arrays
# The grader's networks: the solution's shipped ILDIST policies, the intersection's (models
# of the simulated person) for intent and the lanechange models of the simulated human
# for the robot (shared_autonomy.py's default).
INTENT_NETWORKS = os.path.join(ROOT, "policies")
HUMAN_MODELS = os.path.join(ROOT, "policies", "human")


def reference(name: str, script: str):
    """The solution's own `name` of `script`, from the grader's tree (never the submission's)."""
    return assignment_part(name, script, root=ROOT)
