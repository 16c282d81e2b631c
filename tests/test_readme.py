"""The README's claims that a test can hold: its results table is the report's, the
commands it names exist, and play runs at the speed it says. (That its figures are the
results files' is tests/test_documents.py's check.)"""
import os
import re

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def read(*path: str) -> str:
    with open(os.path.join(ROOT, *path), encoding="utf-8") as file:
        return file.read()


def results_table(text: str) -> list[str]:
    """The lines of the first markdown table under the '## Results' heading."""
    section = text.split("\n## Results\n", 1)[1].split("\n## ", 1)[0]
    lines = section.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("| "))
    end = next((i for i in range(start, len(lines)) if not lines[i].startswith("|")), len(lines))
    return lines[start:end]


def test_the_readme_results_table_is_the_reports():
    """`python report.py` writes the summary table into reports/results.md and its rows into
    reports/results.json, which the README's table is rendered from: the two agree."""
    table = results_table(read("README.md"))
    results = read("reports", "results.md").splitlines()
    assert len(table) > 2
    found = [i for i, line in enumerate(results) if line == table[0]]
    assert any(results[i:i + len(table)] == table for i in found), \
        "the README's results table is not reports/results.md's summary table"


def test_the_scripts_and_benches_the_readme_names_exist():
    text = read("README.md")
    scripts = set(re.findall(r"python ([\w/]+\.py)", text)) | set(re.findall(r"\./([\w]+\.sh)", text))
    benches = set(re.findall(r"python -m bench\.(\w+)", text))
    assert scripts and benches
    missing = sorted(name for name in scripts if not os.path.isfile(os.path.join(ROOT, name)))
    missing += sorted(f"bench/{name}.py" for name in benches
                      if not os.path.isfile(os.path.join(ROOT, "bench", f"{name}.py")))
    assert not missing, f"the README names commands whose files are missing: {missing}"


def test_the_readme_says_play_runs_at_the_speed_it_shows(monkeypatch, capsys):
    """play.py's window shows one step of dt each frame, and its frames come 1/fps s apart
    (WorldRenderer's frame wait; tests/test_play_window.py times it live): dt * fps is
    the speed, which the README's 'Drive and record' gives."""
    import play
    from carlo.rendering import NoDisplayError

    speeds = []

    def open_window(env, title, fps):
        speeds.append(env.dt * fps)
        raise NoDisplayError("no window in this test")

    monkeypatch.setattr(play, "open_driving_window", open_window)
    assert play.main(["--scenario", "lanechange"]) == 2
    capsys.readouterr()
    assert speeds == [pytest.approx(2.0)]
    section = read("README.md").split("\n## Drive and record\n", 1)[1].split("\n## ", 1)[0]
    assert "Play runs at twice real time" in " ".join(section.split())
