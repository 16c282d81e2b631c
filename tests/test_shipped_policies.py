"""The shipped policies in policies/ meet their targets (hri.targets), on a seeded evaluation.

Each policy drives EPISODES episodes, seeds 0..EPISODES-1 (what `python test_il.py
--episodes 300` runs), through the same batched rollout as the test scripts. The README
table uses 1000 episodes; a few hundred keep this test fast. A policy whose file is
absent is skipped, saying which file and the command that trains it.
"""
import os

import pytest

from hri import evaluation
from hri.targets import policy_targets
from utils import goals

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
POLICY_DIR = os.path.join(REPO, "policies")
EPISODES = 300
SEED = 0

# (kind, scenario, goal, target success rate): the shipped policies' rows of hri.targets.
TARGETS = [(t.who, t.scenario, t.goal, t.bar) for t in policy_targets()]


def shipped_act(kind, scenario, goal):
    policy_files = pytest.importorskip("hri.policy_files")
    path = policy_files.policy_path(POLICY_DIR, scenario, goal, kind)
    if not os.path.exists(path):
        pytest.skip(f"{os.path.relpath(path, REPO)} is not shipped "
                    f"(`{policy_files.train_command(scenario, goal, kind)}` makes it)")
    model = policy_files.load_policy(path)
    evaluation.check_model(model, scenario, kind, path)
    if kind == "IL":
        return evaluation.il_act(model, scenario)
    if kind == "ILDIST":
        return evaluation.ildist_act(model, scenario)  # drives with the mean, as test_ildist.py
    return evaluation.coil_act(model, scenario, goals[scenario].index(goal))


@pytest.mark.parametrize("kind, scenario, goal, target", TARGETS,
                         ids=[f"{k}-{s}-{g}" for k, s, g, _ in TARGETS])
def test_shipped_policy_meets_its_target(kind, scenario, goal, target):
    act = shipped_act(kind, scenario, goal)
    result = evaluation.rollout(scenario, goal, act, EPISODES, seed=SEED)
    summary = "; ".join(evaluation.summary_lines(result))
    print(f"{kind} {scenario} {goal}: {summary}")
    assert result.success_rate >= target, (
        f"{kind} {scenario} {goal}: {summary}; the target is {target}")
