"""bench.hold_up: the live check's driver (Up held, no steering) without a window. With
the shipped Gaussian policies at least two of the live test's three drives must read as
straight by the course's rule, the live test's bar. A driver holding Up reaches 12-13 m/s
before the crossing, as only the hurried person of the training people does (carlo.people),
so what the networks say there rests on few drives: it depends on the training seed and the
drives (without the hurried person, the people's networks read most such drives as
left: going straight, everyone else brakes for the crossing). (That the car holding Up
goes straight from these starts, test_play_record.straight_drive checks.)"""
import re

from conftest import run_main


def test_holding_up_reads_as_straight_with_the_shipped_policies():
    result = run_main("-m", "bench.hold_up", "--episodes", "3")
    assert result.returncode == 0, result.stderr[-2000:]
    verdicts = re.findall(r"^episode seed \d+: posterior sums .* -> (\w+);", result.stdout, re.M)
    assert len(verdicts) == 3, result.stdout
    assert verdicts.count("straight") >= 2, result.stdout
