"""The grader's side of the kit, which the student's starter leaves out: the hidden checks
(hidden/), grading a class (grade_all) and Gradescope's autograder (autograder)."""
