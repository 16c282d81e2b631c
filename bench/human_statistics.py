"""Every statistic of the course's human intersection demonstrations, measured on ours.

    python -m bench.human_statistics [--data-dir data] [--csv reports/human_statistics.csv]

reads `<data-dir>/intersection_{left,straight,right}.npy` and prints, section by section
and row for row in the order of the course's figures (the table FIGURES of
analysis/human_statistics.py), each statistic: ours, the course's figure, and whether ours
lands within the course's spread ("ok") or not ("OFF"). The same rows go to the CSV
(default reports/human_statistics.csv): section, statistic, goal, ours (as printed),
course (the course's figure), within (the window ours must lie in), verdict (ok or OFF),
and ours as numbers (ours_value, and ours_value_high for a range). The figures and the
rule for a row's verdict are in `analysis.human_statistics`.
"""
from __future__ import annotations

import argparse
import math
import sys

from carlo.files import write_atomically
from hri.errors import UserError
from analysis.human_statistics import GOALS, Row, drive_statistics, load_drives

CSV = "reports/human_statistics.csv"


def format_table(rows: list[Row]) -> list[str]:
    lines, section = [], None
    width = max(len(r.statistic) for r in rows)
    for r in rows:
        if r.section != section:
            section = r.section
            lines.append(f"{section}")
            lines.append(f"  {'statistic':{width}s}  {'goal':8s}  {'ours':>17s}  "
                         f"{'course':>15s}  {'within':24s}  verdict")
        lines.append(f"  {r.statistic:{width}s}  {r.goal:8s}  {r.ours_text():>17s}  "
                     f"{r.course:>15s}  {r.within:24s}  {'ok' if r.ok else 'OFF'}")
    landed = sum(r.ok for r in rows)
    lines.append(f"{landed} of {len(rows)} rows within the course's spread")
    return lines


def rows_frame(rows: list[Row]):
    import pandas as pd
    return pd.DataFrame({
        "section": [r.section for r in rows], "statistic": [r.statistic for r in rows],
        "goal": [r.goal for r in rows], "ours": [r.ours_text() for r in rows],
        "course": [r.course for r in rows], "within": [r.within for r in rows],
        "verdict": ["ok" if r.ok else "OFF" for r in rows],
        "ours_value": [r.ours[0] if isinstance(r.ours, tuple) else r.ours for r in rows],
        "ours_value_high": [r.ours[1] if isinstance(r.ours, tuple) else math.nan for r in rows],
    })


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data-dir", default="data", help="folder of intersection_<goal>.npy")
    parser.add_argument("--csv", default=CSV, help=f"the CSV the table goes to (default {CSV})")
    args = parser.parse_args(argv)
    try:
        drives = load_drives(args.data_dir)
    except UserError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    rows = drive_statistics(drives)
    counts = ", ".join(f"{g} {len(drives[g])}" for g in GOALS)
    print(f"intersection demonstrations in {args.data_dir} (drives: {counts}) against the "
          "course's human drives")
    print("\n".join(format_table(rows)))
    frame = rows_frame(rows)
    write_atomically(args.csv, lambda path: frame.to_csv(path, index=False), suffix=".csv")
    print(f"wrote {args.csv}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
