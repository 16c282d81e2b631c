"""The grader's visible checks: pytest tests that judge a submission part by part.

    python -m pytest coursekit/checks --submission DIR_OR_ZIP
    python -m coursekit check [PART]          (in a student's tree: on its own files)

Each check module holds one group of parts, graded in a process of its own by
`python -m coursekit grade`; the grader's hidden checks (coursekit/grader/hidden, not in the
starter) add to the same groups. A check never imports the submission: it asks the
sandbox (coursekit.sandbox) to run the submission's function on the grader's inputs and
judges the answer here.

The points (the handout gives none), 100 in all:
- the code, 69: what the handout teaches. The Gaussian policy weighs most (18: a network
  whose covariance is positive definite by construction, and the likelihood, the heart of
  Problem 2); behavior cloning and CoIL 12 each, CoIL's share on the branching (its loss
  and step repeat behavior cloning's); the goal posterior 11 (Bayes' rule, computed so
  that it survives underflow), checked with three goals where the course runs it (the
  intersection), and with two in a check of its own of 1 point (visible and hidden each);
  shared autonomy 16, mostly the robot's action with its clip (Problem 4(v)), its
  posterior 4 as it repeats intent inference's, both checked with two goals (lanechange
  and circularroad, where it runs).
- the policies, 31: the success rates the handout asks students to report (2(iv), 2(x),
  3(iii), 4(iv)); 1 point each for driving at all (about half of 50 episodes) and 2 for
  the project's bar on the grader's seeds (1 in lanechange, whose networks serve shared
  autonomy more than driving). They reward tuning time as much as understanding, so they
  weigh less than the code.
- Every point needs behaviour that a constant answer lacks, so that a constant, zero or
  uniform answer of any kind scores 0 of 100: every model check trains the network briefly
  (support.FIT_STEPS of the grader's loss) and requires its loss on rows the training did
  not see to fall and its action to vary with the observation as a network's does
  (support.require_learns: frozen networks, ones that ignore the observation and ones with
  kernels near 0 fail); every policy check first requires the action to change with the
  observation; a posterior's normalization is one 1-point check of each posterior part,
  and the others judge it up to normalization (each row divided by its sum), so that a
  slip costs the property it breaks; a hard decision (one goal's one-hot) fails them too.
- The visible checks carry 44 of the points, each on worked examples that a student can
  redo; the hidden ones check the same properties again on inputs drawn from the grader's
  own seeds (coursekit/grader/hidden/grader.py), never on a worked example, so that an
  answer hard-coded on the worked examples earns their points alone. Every property that a
  docstring of the assignment's files says the checks require has a visible check, and
  each part runs as the scripts run it (a loss or a step traced with an unknown batch
  size, as training's compiled epoch traces it), so that check and grade fail alike.
- A policy check below its bar pays part of its points, in proportion to the success rate
  between half the bar and the bar (coursekit.checks.policies.credit; docs/grading.md).
"""

# Each group: its name, what it covers, and the module that holds its checks (in
# coursekit/checks and, with the same name, in coursekit/grader/hidden).
GROUPS = (
    ("2(ii)", "behavior cloning: train_il.py", "test_behavior_cloning.py"),
    ("2(viii)", "the Gaussian policy: train_ildist.py", "test_gaussian_policy.py"),
    ("3(ii)", "conditional imitation: train_coil.py", "test_conditional.py"),
    ("4(ii)", "intent inference: intent_inference.py", "test_intent.py"),
    ("4(vi)", "shared autonomy: shared_autonomy.py", "test_shared_autonomy.py"),
    ("policies", "the submitted policies: policies/", "test_policies.py"),
)
