"""The results files' cheap rows, measured again and held to what the files say.

    python -m analysis.documents --check --rerun

`python -m analysis.documents --check` holds the documents to the results files; this holds the
results files to their commands. Each entry of RERUNS names the rows of `reports/` that one
command writes and remakes them as that command does (the report's rows through the same
functions `report.py` calls, with its defaults; a bench's CSV by running the bench into a
scratch folder); the check compares them cell by cell and names each cell that differs. A
row is rerun when it is cheap, under about CHEAP_SECONDS of a 2-core CPU; the rows that are
not are listed in NOT_RERUN with what their command costs, so every results file is one or
the other.
"""
from __future__ import annotations

import contextlib
import csv
import json
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from typing import Callable

from analysis.results import REPORTS, ROOT, Results

CHEAP_SECONDS = 20


@dataclass
class Rerun:
    """Rows one command writes, and how to measure them again."""
    sources: tuple  # the files ('file.csv') or sections ('file.json#section') it remakes
    command: str  # the command that wrote them, as a person runs it
    remake: Callable[[], dict]  # {source: [row, ...]}, each cell as the file holds it (text)


def _report_args():
    """`python report.py`'s arguments, as results.json's rows were measured."""
    from analysis.report.arguments import report_arguments

    return report_arguments([])


def _quiet(message: str):
    pass


def _report_rows(**frames) -> dict:
    from analysis.report.tables import table_rows

    return {f"results.json#{section}": table_rows(frame) for section, frame in frames.items()}


def _demonstrations() -> dict:
    from analysis.report import evaluations, tables

    return _report_rows(demonstrations=tables.demonstration_table(
        evaluations.load_demonstrations(_report_args(), _quiet)))


def _training() -> dict:
    from analysis.report import evaluations, tables

    return _report_rows(training=tables.training_table(evaluations.training_logs(_report_args().policy_dir)))


def _benches() -> dict:
    from analysis.report import tables

    curves, rounds, setting = tables.learning_curve_tables(_report_args().bench_dir)
    return _report_rows(learning_curves=curves, dagger=rounds, learning_curves_setting=setting)


def _drivers() -> dict:
    from analysis.report import evaluations, tables

    args = _report_args()
    humans = evaluations.evaluate_humans(args, _quiet)
    return _report_rows(experts=tables.expert_table(evaluations.evaluate_experts(args, _quiet)),
                        humans=tables.expert_table(humans), human_rates=tables.human_rates(humans))


def _assistance() -> dict:
    from hri.parts import assignment_part
    from analysis.report import evaluations, tables

    runs = evaluations.evaluate_assistance(_report_args(), _quiet,
                                           assignment_part("goal_posterior", "shared_autonomy.py"),
                                           assignment_part("robot_action", "shared_autonomy.py"))
    return _report_rows(assistance=tables.assistance_table(runs))


def _bench_csv(module: str, name: str) -> Callable[[], dict]:
    """`python -m <module> --csv <scratch>/<name>`'s rows, as the bench writes reports/<name>."""
    def remake() -> dict:
        with tempfile.TemporaryDirectory() as folder:
            path = os.path.join(folder, name)
            done = subprocess.run([sys.executable, "-m", module, "--csv", path],
                                  cwd=ROOT, capture_output=True, text=True)
            if done.returncode != 0:
                raise RuntimeError(f"python -m {module} failed: {done.stderr.strip()[-500:]}")
            with open(path, encoding="utf-8", newline="") as file:
                return {name: list(csv.DictReader(file))}
    return remake


REPORT = "python report.py"
RERUNS = [
    Rerun(("results.json#demonstrations",), REPORT, _demonstrations),
    Rerun(("results.json#training",), REPORT, _training),
    Rerun(("results.json#learning_curves", "results.json#dagger", "results.json#learning_curves_setting"),
          REPORT, _benches),
    Rerun(("results.json#experts", "results.json#humans", "results.json#human_rates"), REPORT, _drivers),
    Rerun(("results.json#assistance",), REPORT, _assistance),
    Rerun(("human_statistics.csv",), "python -m bench.human_statistics",
          _bench_csv("bench.human_statistics", "human_statistics.csv")),
    Rerun(("fifteen_drives.csv",), "python -m bench.fifteen_drives",
          _bench_csv("bench.fifteen_drives", "fifteen_drives.csv")),
]
# The rows not rerun, and why: what one of them costs.
NOT_RERUN = {
    "results.json#policies": "1000 episodes and 1000 held-out ones per shipped policy, 24 rows",
    "results.json#held_out": "with results.json#policies",
    "results.json#targets_reached": "with results.json#policies",
    "results.json#summary": "with results.json#policies",
    "results.json#intent": "intent inference over 1000 drives per row",
    "results.json#intent_confusion": "with results.json#intent",
    "results.json#rules_simulated": "with results.json#intent",
    "results.json#rules_recorded": "both intent rules over the 1200 recorded drives per row",
    "results.json#rules_confusion": "with results.json#rules_recorded",
    "results.json#run": "the report's settings, not a measurement",
    "human_recipe.csv": "six train commands and 3000 episodes per row (minutes)",
    "human_variants.csv": "1200 drives collected and read twice per row (minutes)",
    "learning_curves.csv": "three trainings per row, 18 rows a figure (python -m bench.learning_curves)",
    "dagger.csv": "DAgger rounds with their trainings (python -m bench.dagger_vs_bc)",
    "grade_time.csv": "wall-clock seconds, which vary from run to run",
    "grade_class.csv": "wall-clock seconds of grading a class (python -m bench.grade_class, ~15 min)",
    "suite_time.csv": "wall-clock seconds of the test suite (python -m bench.suite_time)",
    "shipped_weights.csv": "25 trainings, ~7 min (python -m bench.shipped_weights)",
    "starter_size.csv": "the starters of the commits it names (python -m bench.starter_size --root TREE ...)",
    "cpu_share.csv": "wall-clock seconds of sandbox workers side by side, as root with bubblewrap "
                     "(python -m bench.cpu_share)",
    "foreign_networks.csv": "ours and three other networks trained by the default commands, "
                            "12 trainings (python -m bench.foreign_networks --policies "
                            "IL:intersection:left ILDIST:intersection:left ILDIST:lanechange:left, "
                            "~25 min)",
    "intent_people.csv": "400 drives per goal of twelve people collected and read twice "
                         "(python -m bench.intent_people, ~2 min)",
    "intent_diagnosis.csv": "400 drives per goal of four people read twice, and nine trainings "
                            "(python -m bench.intent_diagnosis, ~10 min on one core)",
}


def results_sources(reports: str) -> list[str]:
    """Every results file under `reports`: each CSV file, and each section of a JSON file."""
    sources = []
    for name in sorted(os.listdir(reports)):
        if name.endswith(".csv"):
            sources.append(name)
        elif name.endswith(".json"):
            with open(os.path.join(reports, name), encoding="utf-8") as file:
                sources += [f"{name}#{section}" for section in json.load(file)]
    return sources


def differences(source: str, shipped: list, measured: list, command: str) -> list[str]:
    """One line per cell (or row count) where the file's rows and the command's differ."""
    where = f"{REPORTS}/{source}"
    if len(shipped) != len(measured):
        return [f"{where}: holds {len(shipped)} rows, `{command}` gives {len(measured)}"]
    found = []
    for number, (old, new) in enumerate(zip(shipped, measured), 1):
        for column in list(old) + [c for c in new if c not in old]:
            if old.get(column, "") != new.get(column, ""):
                found.append(f"{where} row {number}, {column}: the file says {old.get(column, '')!r}, "
                             f"`{command}` gives {new.get(column, '')!r}")
    return found


def check(root: str = ROOT, reports: str | None = None, only=None, out=None) -> int:
    """Rerun every entry of RERUNS (or those whose sources `only` names) from `root`, hold
    the rows to those in `reports`, and print each difference. Returns how many cells differ."""
    results = Results(reports or os.path.join(root, REPORTS))
    out = out or sys.stdout
    differing = 0
    with contextlib.chdir(root):
        for rerun in RERUNS:
            if only is not None and not set(rerun.sources) & set(only):
                continue
            print(f"rerunning {', '.join(rerun.sources)} (`{rerun.command}`)", file=out, flush=True)
            measured = rerun.remake()
            for source in rerun.sources:
                shipped, _ = results.rows(source, "rerun")
                found = differences(source, shipped, [{k: str(v) for k, v in row.items()}
                                                      for row in measured[source]], rerun.command)
                print("\n".join(found) if found else f"{REPORTS}/{source}: as measured ({len(shipped)} rows)",
                      file=out)
                differing += len(found)
    if only is None:
        for source, why in NOT_RERUN.items():
            print(f"{REPORTS}/{source}: not rerun ({why})", file=out)
    if differing:
        print(f"{differing} cell(s) differ from their commands: rerun them and `python -m analysis.documents`",
              file=out)
    return differing
