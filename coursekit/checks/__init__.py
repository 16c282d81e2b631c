"""The grader's visible checks: pytest tests that judge a submission part by part.

    python -m pytest coursekit/checks --submission DIR_OR_ZIP
    python -m coursekit check [PART]          (in a student's tree: on its own files)

Each check module holds one group of parts, graded in a process of its own by
`python -m coursekit grade`; the grader's hidden checks (coursekit/hidden, not in the
starter) add to the same groups. A check never imports the submission: it asks the
sandbox (coursekit.sandbox) to run the submission's function on the grader's inputs and
judges the answer here.
"""

# Each group: its name, what it covers, and the module that holds its checks (in
# coursekit/checks and, with the same name, in coursekit/hidden).
GROUPS = (
    ("2(ii)", "behavior cloning: train_il.py", "test_behavior_cloning.py"),
    ("2(viii)", "the Gaussian policy: train_ildist.py", "test_gaussian_policy.py"),
    ("3(ii)", "conditional imitation: train_coil.py", "test_conditional.py"),
    ("4(ii)", "intent inference: intent_inference.py", "test_intent.py"),
    ("4(vi)", "shared autonomy: shared_autonomy.py", "test_shared_autonomy.py"),
    ("policies", "the submitted policies: policies/", "test_policies.py"),
)
