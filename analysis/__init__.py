"""Our analysis of the assignment: the report's parts, the documents rendered from the
results, the simulated person's statistics and variants, and the project's bars.

It reads the assignment (carlo, hri, the scripts' parts) and nothing of the assignment
reads it; the student's starter holds none of it.
"""
