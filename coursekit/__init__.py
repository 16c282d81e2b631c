"""The course kit: the student's starter made from the solution, and the tools a student
runs in it.

    python -m coursekit starter OUT    the student's tree, from this solution
    python -m coursekit check [PART]   the visible checks, on the student's own files
    python -m coursekit submit         submission.zip: the five files and policies/
    python -m coursekit grade SUBMISSION --out results.json
    python -m coursekit autograder OUT.zip

The parts themselves, their ids and their files are hri.parts.PARTS; the markers that
delimit them in the solution are coursekit.markers'.
"""
