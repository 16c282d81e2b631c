"""Problems 2(iv), 2(x), 3(iii) and 4(iv), hidden: the submitted policies on the grader's
own seeds, against the project's bars (hri.targets); a policy below its bar earns
part of the points, by its rate (policies.credit)."""
import pytest

from coursekit.checks import policies
from coursekit.grader.hidden.grader import EPISODE_SEEDS
from hri import targets


@pytest.mark.parametrize("kind, scenario, goal", policies.parameters(2, {"4(iv)": 1}))
def test_policy_meets_the_bar_on_grader_seeds(sandbox, record_property, kind, scenario, goal):
    """{kind} policy, {scenario} {goal}: meets the project's bar on 100 grader seeds"""
    bar = targets.find(targets.SUCCESS, kind, scenario, goal).bar
    policies.success(sandbox, kind, scenario, goal, EPISODE_SEEDS, bar, record_property)
