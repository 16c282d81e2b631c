"""The course kit: the student's starter made from the solution, the tools a student runs
in it, and the grader.

    python -m coursekit starter OUT    the student's tree, from this solution
    python -m coursekit check [PART]   the visible checks, on the student's own files
    python -m coursekit submit         submission.zip: the five files and policies/
    python -m coursekit grade SUBMISSION --out results.json
    python -m coursekit grade-all SUBMISSIONS --out DIR
    python -m coursekit autograder OUT.zip

The student's side, which the starter holds: check and submit, the visible checks
(checks/), and the grading that check runs as the grader does (grade, its sandbox and
engine, the starter it stages a submission on). The grader's side, which the starter leaves
out: grader/ (the hidden checks, grade-all, the autograder's builder).

The parts themselves, their ids and their files are hri.parts.PARTS; the markers that
delimit them in the solution are coursekit.markers'.
"""
