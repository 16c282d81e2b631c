"""Problems 2(iv), 2(x), 3(iii) and 4(iv): the submitted policies drive their scenario."""
import pytest

from coursekit.checks import policies

# The handout asks to see "at least a few" successes of 10 episodes; the check asks a
# policy to succeed about half the time, on the first seeds the test scripts run, and pays
# part of its point below that (policies.credit).
BAR = 0.5
SEEDS = range(50)


@pytest.mark.parametrize("kind, scenario, goal", policies.parameters(1))
def test_policy_succeeds_often(sandbox, record_property, kind, scenario, goal):
    """{kind} policy, {scenario} {goal}: loads, and succeeds about half the time on seeds 0-49"""
    policies.success(sandbox, kind, scenario, goal, SEEDS, BAR, record_property)
