"""Intent inference with the shipped ILDIST policies reads a person (issue 9, item 4): the
simulated keyboard human in every scenario, and the keyboard human's demonstrations, with
the script's own (the course's) rule. Each runs the real script, seeded."""
import os
import re
import subprocess
import sys

import pytest

from hri import targets
from hri.human_variants import VARIANTS, collect_variant

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ACCURACY = re.compile(r"^Accuracy = ([0-9.]+)$", re.MULTILINE)
EPISODES = 300
# The bars of hri.targets: the simulated keyboard human read right in every scenario (300
# episodes), and a person's recorded intersection drives.
DEMONSTRATIONS_TARGET = targets.find(targets.INTENT, "human", "intersection", targets.RECORDED).bar


def target(scenario: str) -> float:
    return targets.find(targets.INTENT, "human", scenario).bar


def accuracy(*args) -> float:
    result = subprocess.run([sys.executable, os.path.join(REPO, "intent_inference.py"), *args],
                            capture_output=True, text=True, cwd=REPO, timeout=300,
                            env={**os.environ, "TF_CPP_MIN_LOG_LEVEL": "3"})
    assert result.returncode == 0, result.stderr[-2000:]
    found = ACCURACY.search(result.stdout)
    assert found, result.stdout
    print(result.stdout)
    return float(found.group(1))


@pytest.mark.parametrize("scenario", ["intersection", "lanechange", "circularroad"])
def test_the_simulated_keyboard_human_is_read(scenario):
    assert accuracy("--scenario", scenario, "--driver", "human",
                    "--episodes", str(EPISODES)) >= target(scenario)


def test_the_other_rule_reads_the_simulated_keyboard_human_in_the_intersection():
    assert accuracy("--scenario", "intersection", "--driver", "human", "--episodes",
                    str(EPISODES), "--rule", "loglik") >= target("intersection")


def test_the_keyboard_human_s_demonstrations_are_read():
    assert accuracy("--scenario", "intersection", "--demonstrations", "data") >= DEMONSTRATIONS_TARGET


def test_another_person_s_demonstrations_are_read(tmp_path):
    """The course's drives are read by networks trained on our person: so must the drives of
    the person bench.human_variants finds hardest to read, the slow late turner."""
    collect_variant(VARIANTS["slow-late-turner"].traits, str(tmp_path), seed=0)
    assert accuracy("--scenario", "intersection", "--demonstrations", str(tmp_path)) >= DEMONSTRATIONS_TARGET
