"""Shared autonomy with the shipped models of the human does what it is for (issue 11): it
lifts the simulated keyboard human and costs the scripted expert next to nothing. Each
case runs the real script, seeded, on about 100 paired episodes (the same start and the
same random numbers, alone and assisted)."""
import os
import re
import subprocess
import sys

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EPISODES = 100
# The bars are the issue's, kept here on purpose rather than imported from report.py, so
# that loosening the report's targets cannot loosen the test.
HUMAN_LIFT = 0.10  # the keyboard human assisted succeeds at least this much more often
EXPERT_COST = 0.02  # the expert assisted succeeds at most this much less often


def success_rates(scenario: str, driver: str) -> tuple[float, float]:
    result = subprocess.run(
        [sys.executable, os.path.join(REPO, "shared_autonomy.py"), "--scenario", scenario,
         "--driver", driver, "--episodes", str(EPISODES)],
        capture_output=True, text=True, cwd=REPO, timeout=300,
        env={**os.environ, "TF_CPP_MIN_LOG_LEVEL": "3"})
    assert result.returncode == 0, result.stderr[-2000:]
    print(result.stdout)
    assert "models of the human: policies/human" in result.stdout  # the shipped default
    alone = re.search(r"^Success Rate \(human alone\) = ([0-9.]+)$", result.stdout, re.M)
    assisted = re.search(r"^Success Rate \(with assistance\) = ([0-9.]+)$", result.stdout, re.M)
    return float(alone.group(1)), float(assisted.group(1))


@pytest.mark.parametrize("scenario", ["lanechange", "circularroad"])
def test_assistance_lifts_the_keyboard_human(scenario):
    alone, assisted = success_rates(scenario, "human")
    assert assisted - alone >= HUMAN_LIFT


@pytest.mark.parametrize("scenario", ["lanechange", "circularroad"])
def test_assistance_costs_the_expert_almost_nothing(scenario):
    alone, assisted = success_rates(scenario, "expert")
    assert assisted - alone >= -EXPERT_COST
