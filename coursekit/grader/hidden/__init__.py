"""The grader's hidden checks: more inputs and the policies on the grader's own seeds.

Not in the starter (coursekit.starter leaves this folder out), shown to students after the
due date (results.json's `after_due_date`), and, when the grader runs as root, readable by
root alone (coursekit.grade). Their references are the solution's own functions and data,
read from the grader's tree, never from the submission.
"""
