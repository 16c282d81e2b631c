"""How long `python -m coursekit grade-all` takes over a class of 20 (the bars: each grade
<= 60 s, the class <= 20 minutes, on 2 cores).

    python -m bench.grade_class [--jobs 1] [--out reports/grade_class.csv] [--keep DIR]

The class: the solution; the starter; each of the 12 parts left blank, the rest the
solution's (coursekit.starter.make_starter(blank={part})); five wrong answers, a line of
one part changed as tests/test_coursekit_grade.py's tricky submission changes it; and one
whose goal_posterior in intent_inference.py never returns. Each is a zip of its five files
and the solution's policies/ (the starter's: none), as `python -m coursekit submit` writes
it. grade-all grades them (coursekit.grader.grade_all.grade_class: each in a `grade` process of
its own, --jobs at a time), and a row per submission (its seconds, score and error) and one
for the class are appended to the CSV. --keep DIR keeps the class and its results there.
"""
from __future__ import annotations

import argparse
import csv
import os
import shutil
import sys
import tempfile
import time

from coursekit.grader import grade_all
from coursekit.grade import PART_TIMEOUT, ROOT
from coursekit.starter import make_starter
from coursekit.submit import submission_files, write_submission
from hri.parts import PART_IDS

GRADE_BAR, CLASS_BAR = 60.0, 20 * 60.0  # s
COLUMNS = ["date", "submission", "what", "seconds", "score", "error", "jobs", "cores"]
# name: (what it is, {file: (the solution's line, the wrong one)})
WRONG = {
    "wrong_il_loss": ("il_loss summed over the batch axis", {
        "train_il.py": ("tf.reduce_sum(tf.square(weighted), axis=1)",
                        "tf.reduce_sum(tf.square(weighted), axis=0)")}),
    "wrong_il_step": ("il_step never applies its gradients", {
        "train_il.py": ("    optimizer.apply_gradients(zip(gradients, model.trainable_variables))\n", "")}),
    "wrong_ildist_loss": ("ildist_loss without its constant", {
        "train_ildist.py": (" + math.log(2.0 * math.pi)\n", "\n")}),
    "wrong_coil_model": ("coil_model ignores the command", {
        "train_coil.py": ("ops.one_hot(u, len(goal_names))", "ops.one_hot(u * 0, len(goal_names))")}),
    "wrong_sa_robot_action": ("sa_robot_action not clipped", {
        "shared_autonomy.py": ("return np.clip(action, -limits, limits)", "return action")}),
}
HANG = ("intent_posterior never returns", {
    "intent_inference.py": ("    actions = np.asarray(actions, dtype=np.float64)\n",
                            "    while True:\n        pass\n")})


def change_lines(tree: str, changes: dict[str, tuple[str, str]]):
    """Replace, in each file of `tree`, its one solution line by the wrong one."""
    for name, (right, wrong) in changes.items():
        path = os.path.join(tree, name)
        with open(path, encoding="utf-8") as file:
            text = file.read()
        if text.count(right) != 1:
            raise SystemExit(f"bench.grade_class: error: {name} no longer holds {right.strip()!r} "
                             "once: update WRONG")
        with open(path, "w", encoding="utf-8") as file:
            file.write(text.replace(right, wrong))


def make_class(work: str) -> dict[str, str]:
    """The class's zips in work/submissions: {submission: what it is}."""
    folder = os.path.join(work, "submissions")
    os.makedirs(folder)
    trees: dict[str, tuple[str, str]] = {"solution": ("the solution", ROOT)}
    trees["starter"] = ("the starter", make_starter(os.path.join(work, "trees", "starter")))
    for part in PART_IDS:
        trees[f"blank_{part}"] = (f"{part} blank", make_starter(os.path.join(work, "trees", part),
                                                                 blank={part}))
    for name, (what, changes) in {**WRONG, "hangs": HANG}.items():
        tree = make_starter(os.path.join(work, "trees", name), blank=set())
        change_lines(tree, changes)
        trees[name] = (what, tree)
    for name, (_, tree) in trees.items():
        if name not in ("solution", "starter"):
            shutil.copytree(os.path.join(ROOT, "policies"), os.path.join(tree, "policies"))
        write_submission(tree, os.path.join(folder, name + ".zip"), submission_files(tree)[0])
    return {name: what for name, (what, _) in trees.items()}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=1, help="submissions graded at once (default 1)")
    parser.add_argument("--out", default=os.path.join(ROOT, "reports", "grade_class.csv"),
                        help="the CSV to append to (default reports/grade_class.csv)")
    parser.add_argument("--keep", default=None, metavar="DIR",
                        help="make the class and its results in DIR (new) and keep them")
    args = parser.parse_args(argv)
    if args.jobs < 1:
        parser.error(f"argument --jobs: must be at least 1, got {args.jobs}")
    if args.keep and os.path.exists(args.keep):
        parser.error(f"argument --keep: {args.keep} exists: name a new folder")
    work = os.path.abspath(args.keep) if args.keep else tempfile.mkdtemp(prefix="grade-class-")
    try:
        kinds = make_class(work)
        submissions = grade_all.submissions(os.path.join(work, "submissions"), os.path.join(work, "graded"))
        start = time.monotonic()  # the class's time: grade-all's check of the grader included
        reason = grade_all.class_preflight()
        if reason:
            raise SystemExit(f"bench.grade_class: error: the grader cannot grade here: {reason}")
        outcomes = grade_all.grade_class(submissions, os.path.join(work, "graded"), ["--no-preflight"],
                                         jobs=args.jobs, timeout=grade_all.grade_timeout(PART_TIMEOUT))
        total = time.monotonic() - start
        labels = grade_all.columns(outcomes)
        grade_all.write_grades(os.path.join(work, "graded", grade_all.CSV_NAME), outcomes, labels)
        grade_all.plot_scores(os.path.join(work, "graded", grade_all.FIGURE_NAME), outcomes, labels)
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)
    date = time.strftime("%Y-%m-%d %H:%M")
    rows = [{"date": date, "submission": outcome.student, "what": kinds[outcome.student],
             "seconds": f"{outcome.seconds:.1f}",
             "score": f"{outcome.results['score']:g}" if outcome.results else "",
             "error": outcome.error, "jobs": args.jobs, "cores": os.cpu_count()} for outcome in outcomes]
    rows.append({"date": date, "submission": "(class)", "what": f"{len(outcomes)} submissions",
                 "seconds": f"{total:.1f}", "score": "", "error": "", "jobs": args.jobs,
                 "cores": os.cpu_count()})
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    new_file = not os.path.exists(args.out)
    with open(args.out, "a", newline="", encoding="utf-8") as file:  # earlier runs stay
        writer = csv.DictWriter(file, COLUMNS)
        if new_file:
            writer.writeheader()
        writer.writerows(rows)
    for row in rows[:-1]:
        print(f"{row['submission']:<24} {row['seconds']:>6} s  score {row['score'] or '-':>4}  "
              f"{row['error'][:80]}")
    slowest = max(outcomes, key=lambda outcome: outcome.seconds)
    over = [outcome.student for outcome in outcomes if outcome.seconds > GRADE_BAR]
    print(f"the class: {total:.0f} s for {len(outcomes)} grades on {os.cpu_count()} cores, --jobs "
          f"{args.jobs} ({'within' if total <= CLASS_BAR else 'over'} the {CLASS_BAR:.0f} s bar); the "
          f"slowest grade {slowest.student} {slowest.seconds:.0f} s; over {GRADE_BAR:.0f} s: "
          f"{', '.join(over) or 'none'}")
    print(f"appended to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
