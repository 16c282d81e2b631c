"""The results files stay current (analysis.rerun): the cheap rows are measured again with the
commands that wrote them and held to the files, cell by cell; every results file is rerun
or says why not."""
import json
import os
import shutil

import pytest

from analysis import documents, rerun

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
REPORTS = os.path.join(ROOT, "reports")


def test_every_results_file_is_rerun_or_says_why_not():
    rerun_sources = [source for entry in rerun.RERUNS for source in entry.sources]
    assert len(rerun_sources) == len(set(rerun_sources)), "a source rerun twice"
    left = set(rerun.results_sources(REPORTS)) - set(rerun_sources) - set(rerun.NOT_RERUN)
    assert not left, f"results neither rerun nor listed in analysis.rerun.NOT_RERUN: {sorted(left)}"
    assert not set(rerun_sources) & set(rerun.NOT_RERUN)


def test_a_stale_cell_is_named_with_its_command(tmp_path, capsys):
    """A copy of the shipped reports with one training row's loss changed."""
    reports = tmp_path / "reports"
    shutil.copytree(REPORTS, reports, ignore=shutil.ignore_patterns("*.png"))
    results = json.loads((reports / "results.json").read_text())
    shipped = results["training"][0]["final loss"]
    results["training"][0]["final loss"] = "0.5"
    (reports / "results.json").write_text(json.dumps(results))
    assert rerun.check(reports=str(reports), only=["results.json#training"]) == 1
    out = capsys.readouterr().out
    assert (f"reports/results.json#training row 1, final loss: the file says '0.5', "
            f"`python report.py` gives {shipped!r}") in out
    assert "rerun them and `python -m analysis.documents`" in out


def test_rerun_goes_with_check_only(capsys):
    with pytest.raises(SystemExit) as raised:
        documents.main(["--rerun"])
    assert raised.value.code == 2
    assert "argument --rerun: checks the results files; use it with --check" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.skipif(not os.environ.get("HRI_RERUN"),
                    reason="reruns every cheap results row (about 100 s, and exact only on the CPU "
                           "that wrote them): HRI_RERUN=1, or python -m analysis.documents --check --rerun")
def test_the_cheap_rows_of_every_results_file_are_what_their_commands_give(capsys):
    """`python -m analysis.documents --check --rerun`'s half that measures."""
    differing = rerun.check()
    assert differing == 0, capsys.readouterr().out
