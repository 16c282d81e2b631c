"""bench/hold_up.py: the live check's driver (Up held, no steering) without a window. With
the shipped Gaussian policies every one of the live test's three drives must read as
straight by the course's rule (docs/answers.md, Problem 2: the 600-epoch networks failed
this)."""
import re
import subprocess
import sys

from conftest import ROOT


def test_holding_up_reads_as_straight_with_the_shipped_policies():
    result = subprocess.run([sys.executable, "bench/hold_up.py", "--episodes", "3"], cwd=ROOT,
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    verdicts = re.findall(r"^episode seed \d+: posterior sums .* -> (\w+);", result.stdout, re.M)
    assert verdicts == ["straight"] * 3, result.stdout
