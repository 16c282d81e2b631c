"""Shared autonomy with the shipped models of the human does what it is for (issue 11): it
lifts the simulated keyboard human and costs the scripted expert next to nothing. Each
case runs the real script in-process, seeded, on about 100 paired episodes (the same start
and the same random numbers, alone and assisted)."""
import re

import pytest

from conftest import run_main
from hri import targets

pytestmark = pytest.mark.slow
EPISODES = 100


def success_rates(scenario: str, driver: str) -> tuple[float, float]:
    result = run_main("shared_autonomy.py", "--scenario", scenario, "--driver", driver,
                      "--episodes", str(EPISODES))
    assert result.returncode == 0, result.stderr[-2000:]
    print(result.stdout)
    assert "models of the human: policies/human" in result.stdout  # the shipped default
    alone = re.search(rf"^Success Rate \({driver} alone\) = ([0-9.]+)$", result.stdout, re.M)
    assisted = re.search(r"^Success Rate \(with assistance\) = ([0-9.]+)$", result.stdout, re.M)
    return float(alone.group(1)), float(assisted.group(1))


@pytest.mark.parametrize("scenario", ["lanechange", "circularroad"])
def test_assistance_lifts_the_keyboard_human(scenario):
    alone, assisted = success_rates(scenario, "human")
    bar = targets.find(targets.LIFT, "human", scenario)  # the keyboard human gains at least this
    assert bar.met(assisted - alone), f"lift {assisted - alone:+.3f}: the bar is {bar.text()}"


@pytest.mark.parametrize("scenario", ["lanechange", "circularroad"])
def test_assistance_costs_the_expert_almost_nothing(scenario):
    alone, assisted = success_rates(scenario, "expert")
    bar = targets.find(targets.COST, "expert", scenario)  # the expert loses at most this
    assert bar.met(assisted - alone), f"change {assisted - alone:+.3f}: the bar is {bar.text()}"
