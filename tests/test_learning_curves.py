"""bench/learning_curves.py --quick end to end in a temporary folder, the findings files of
the learning-curve and DAgger benches, and the --drives option of the train scripts
(training_data.first_drives) that they train with."""
import os
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from conftest import run_main
from hri import train_args, training_data
from analysis.report import findings
import utils

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.path.join(REPO, "data")
REPORTS = os.path.join(REPO, "reports")


@pytest.mark.slow
def test_quick_learning_curves_write_the_csv_and_the_figure(tmp_path):
    """A process of its own: the bench starts worker processes (one here, the suite's other
    workers using the other cores). One goal and two policies: the Gaussian's path and
    CoIL's command path, on both data sources."""
    env = dict(os.environ, TF_CPP_MIN_LOG_LEVEL="3")
    result = subprocess.run([sys.executable, "-m", "bench.learning_curves", "--quick", "--workers", "1",
                             "--kinds", "ILDIST", "CoIL", "--goals", "left", "--out", str(tmp_path)],
                            cwd=REPO, env=env, capture_output=True, text=True, timeout=240)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    table = pd.read_csv(tmp_path / "learning_curves.csv")
    # Every policy and data source has its point on the goal asked for.
    assert len(table) == 2 * 2
    assert set(zip(table["kind"], table["source"])) == {(kind, source) for kind in ("ILDIST", "CoIL")
                                                       for source in ("human", "expert")}
    assert set(table["goal"]) == {"left"}
    for column in ("median", "min", "max"):
        assert table[column].between(0, 1).all()
    assert (table["min"] <= table["median"]).all() and (table["median"] <= table["max"]).all()
    assert (table["drives"] == 10).all() and (table["rows"] > 10 * 50).all()
    assert (tmp_path / "learning_curves.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # ILDIST and CoIL once each, on each source's first 10 drives.
    assert "4 training runs" in result.stdout and "4 runs in" in result.stdout
    # the findings, from the CSV alone; --findings-only writes them again, the same
    written = (tmp_path / "learning_curves.md").read_text()
    assert written == findings.learning_curves_markdown(table)
    (tmp_path / "learning_curves.md").unlink()
    again = run_main("-m", "bench.learning_curves", "--findings-only", "--out", str(tmp_path))
    assert again.returncode == 0, again.stderr
    assert (tmp_path / "learning_curves.md").read_text() == written


@pytest.mark.parametrize("name, render", [("learning_curves", findings.learning_curves_markdown),
                                          ("dagger", findings.dagger_markdown)])
def test_the_shipped_findings_are_their_csvs(name, render):
    """reports/<name>.md is what its bench renders from reports/<name>.csv
    (`python -m bench.<bench> --findings-only` writes it again)."""
    with open(os.path.join(REPORTS, f"{name}.md"), encoding="utf-8") as file:
        assert file.read() == render(pd.read_csv(os.path.join(REPORTS, f"{name}.csv")))


def test_findings_helpers():
    assert findings.first_reaching([0.9, 0.96, 0.94, 0.97], 0.95) == 1
    assert findings.stays_from([0.9, 0.96, 0.94, 0.97], 0.95) == 3
    assert findings.stays_from([0.96, 0.94], 0.95) is None
    assert findings.first_reaching([0.1], 0.95) is None


def test_first_drives_keeps_whole_drives_in_order():
    part = utils.load_data("intersection", "straight", DATA)
    rows = np.concatenate([part["x_train"], part["y_train"]], axis=1)
    drives = utils.split_drives("intersection", rows)
    first = training_data.first_drives("intersection", part, 3, "the file")
    np.testing.assert_array_equal(np.concatenate([first["x_train"], first["y_train"]], axis=1),
                                  np.concatenate(drives[:3]))
    with pytest.raises(ValueError, match="--drives 401: the file holds only 400 drives"):
        training_data.first_drives("intersection", part, 401, "the file")


def test_load_with_drives_uses_that_many_of_each_goal():
    args = SimpleNamespace(scenario="intersection", goal="all", data_dir=DATA, seed=0, drives=2)
    demos = training_data.load(args)
    assert [len(drives) for drives in demos.drives.values()] == [2, 2, 2]
    notes = demos.without_stopping_drives().summary()
    assert notes.count("of 2 drives") == 3  # the recipe's line, per goal
    assert set(np.unique(demos.goal_indices())) == {0, 1, 2}


def test_drives_must_be_positive_and_in_the_intersection(capsys):
    with pytest.raises(SystemExit):
        train_args.parse_args("IL", "x", 1, 1e-3, 1, argv=["--scenario", "intersection", "--goal", "left",
                                                           "--drives", "0"])
    assert "--drives: must be at least 1" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        train_args.parse_args("IL", "x", 1, 1e-3, 1, argv=["--scenario", "lanechange", "--goal", "left",
                                                           "--drives", "5"])
    assert "only the intersection's files can be split" in capsys.readouterr().err
