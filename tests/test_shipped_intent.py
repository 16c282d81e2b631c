"""Intent inference with the shipped ILDIST policies reads a person (issue 9, item 4): the
simulated keyboard human in every scenario, and the keyboard human's demonstrations, with
the script's own (the course's) rule. Each runs the real script in-process, seeded; one
run of the 300 simulated episodes per scenario is scored by both rules (the run keeps each
step's score under either, hri.intent.IntentResult)."""
import re

import pytest

import train_ildist
from conftest import run_main
from hri import targets
from hri import intent
from analysis.human_variants import collect_variant
from carlo.people import HELD_OUT, VARIANTS

# slow: 300 episodes a scenario; one worker runs them (the session's run is shared)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("shipped_intent")]

ACCURACY = re.compile(r"^Accuracy = ([0-9.]+)$", re.MULTILINE)
EPISODES = 300
# The bars of hri.targets: the simulated keyboard human read right in every scenario (300
# episodes), and a person's recorded intersection drives.
DEMONSTRATIONS_TARGET = targets.find(targets.INTENT, "human", "intersection", targets.RECORDED).bar
PEOPLE_TARGET = targets.find(targets.INTENT, "people", "intersection", targets.RECORDED).bar


def target(scenario: str) -> float:
    return targets.find(targets.INTENT, "human", scenario).bar


def accuracy(*args) -> float:
    """The Accuracy line `intent_inference.py ARGS` prints."""
    result = run_main("intent_inference.py", *args)
    assert result.returncode == 0, result.stderr[-2000:]
    found = ACCURACY.search(result.stdout)
    assert found, result.stdout
    print(result.stdout)
    return float(found.group(1))


@pytest.fixture(scope="session")
def simulated_human_runs():
    """{scenario: (the accuracy the script prints, its run)}: `intent_inference.py
    --scenario S --driver human --episodes 300`, the run kept from the library's hands."""
    runs = {}
    with pytest.MonkeyPatch.context() as patch:
        kept = []

        def keep(*args, **kwargs):
            # the script hands gaussian_nll for --rule loglik alone; the run here keeps both
            # rules' scores, as the report's does
            kwargs["gaussian_nll"] = kwargs.get("gaussian_nll") or train_ildist.gaussian_nll
            kept.append(run(*args, **kwargs))
            return kept[-1]

        run = intent.run_intent_inference
        patch.setattr(intent, "run_intent_inference", keep)  # the script imports it by name
        for scenario in ("intersection", "lanechange", "circularroad"):
            printed = accuracy("--scenario", scenario, "--driver", "human", "--episodes", str(EPISODES))
            runs[scenario] = printed, kept.pop()
    return runs


@pytest.mark.parametrize("scenario", ["intersection", "lanechange", "circularroad"])
def test_the_simulated_keyboard_human_is_read(scenario, simulated_human_runs):
    printed, result = simulated_human_runs[scenario]
    assert len(result.goals) == EPISODES and result.rule == "posterior"
    assert printed == round(result.accuracy, 4)
    assert printed >= target(scenario)


def test_the_other_rule_reads_the_simulated_keyboard_human_in_the_intersection(simulated_human_runs):
    """What `--rule loglik` prints for the same 300 episodes: its predictions from the
    same steps (test_intent checks that rescoring a run equals the other rule's run)."""
    _, result = simulated_human_runs["intersection"]
    predictions = result.predictions_by("loglik")
    assert round(float((predictions == result.goals).mean()), 4) >= target("intersection")


def test_the_keyboard_human_s_demonstrations_are_read():
    assert accuracy("--scenario", "intersection", "--demonstrations", "data") >= DEMONSTRATIONS_TARGET


@pytest.mark.parametrize("traits", [VARIANTS["slow-late-turner"].traits, HELD_OUT["very-late-turner"].traits],
                         ids=["slow-late-turner", "very-late-turner (held out)"])
def test_other_people_s_demonstrations_are_read(traits, tmp_path):
    """Every simulated person is read by the course's rule (bench.intent_people): the one the
    networks learnt from that was hardest to read before they learnt from people, the slow
    late turner (other drives than theirs), and the held-out person who turns latest."""
    collect_variant(traits, str(tmp_path), seed=0)
    assert accuracy("--scenario", "intersection", "--demonstrations", str(tmp_path)) >= PEOPLE_TARGET
