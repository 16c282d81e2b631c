"""The results report: every number and figure of the write-up, measured and drawn anew.

    python report.py [--episodes 1000] [--seed 0] [--out reports] [--quick]
                     [--policy-dir policies] [--data-dir data] [--bench-dir reports]

Headless and seeded, through the other scripts' public functions (no text parsing):

- the shipped policies (IL, ILDIST, CoIL): `evaluation.rollout`, the loop of test_il.py,
  test_ildist.py and test_coil.py, on seeds seed .. seed+episodes-1 and on held-out starts;
  next to each intersection policy the same kind trained on the path tracker's
  demonstrations, from `<policy-dir>/expert` (the same default commands, run with
  `--data-dir <data-dir>/expert --policy-dir <policy-dir>/expert`), "not shipped" where absent;
- the drivers of `carlo.drivers` as `collect_data.py --driver D --evaluate` scores them:
  the scripted experts (the path tracker in the intersection) and the simulated keyboard
  human, whose drives are the intersection's demonstrations;
- the demonstrations of `<data-dir>` and, in the intersection, the path tracker's of
  `<data-dir>/expert`;
- intent inference with simulated drivers (`intent.run_intent_inference`), and
  over the recorded intersection drives (`intent.py`), each by both rules of `intent.RULES`
  (summed posteriors, the course's; summed log-likelihoods) with how far before the
  crossing each knows the goal;
- shared autonomy, each episode alone and assisted (`assistance.run_shared_autonomy`);
- beyond the handout, the learning curves and DAgger, read from the CSVs that `python -m
  bench.learning_curves` and `python -m bench.dagger_vs_bc` write into `<bench-dir>` (the
  report does not rerun them; where they are missing it says so, on stderr and in the text).

It writes `<out>/results.md` (tables with 95% Wilson intervals, built with pandas),
`<out>/results.json` (every table's cells, {section: [row, ...]}) and the
PNG figures it links to: the demonstrations' paths, the policies' and drivers' rollouts
over the map (successes and failures apart), the training-loss curves from
`<policy-dir>/*.csv`, goal probabilities over time, when each intent rule knows the goal,
and the shared-autonomy paths alone and assisted. A policy that is absent is reported as
"not trained". Every file is written atomically, and the same arguments give the same
files (no clock time goes into them; progress and timings go to stderr). `--quick` runs 20
episodes everywhere, for a smoke test.
"""
from __future__ import annotations

import argparse
import logging
import os
import sys
import time

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")  # keep TensorFlow's start-up chatter out

from analysis.report import evaluations, figures, markdown, tables, write_text  # noqa: E402
from analysis.report.arguments import DEFAULT_EPISODES, QUICK_EPISODES, report_arguments  # noqa: E402
from analysis.report.markdown import SUMMARY_END, SUMMARY_START  # noqa: E402,F401 (the README's markers)
import intent_inference  # noqa: E402 (the assignment's parts the report hands to the library)
import shared_autonomy  # noqa: E402
import train_ildist  # noqa: E402 (its gaussian_nll: the 'loglik' rule's log P(a | o, g))



# ---- progress -----------------------------------------------------------------------------
class Progress:
    """Timestamped lines on stderr: what is being measured, and the answer."""

    def __init__(self):
        self.start = time.perf_counter()

    def __call__(self, message: str):
        print(f"report [{time.perf_counter() - self.start:6.1f} s] {message}", file=sys.stderr, flush=True)


# ---- the command line ---------------------------------------------------------------------
def parse_args(argv=None) -> argparse.Namespace:
    return report_arguments(argv, description=__doc__.split("\n\n")[0])


def command_line(args) -> str:
    parts = ["python report.py"]
    if args.quick:
        parts.append("--quick")
    if args.episodes != (QUICK_EPISODES if args.quick else DEFAULT_EPISODES):
        parts.append(f"--episodes {args.episodes}")
    if args.seed != 0:
        parts.append(f"--seed {args.seed}")
    for option, value, default in (("--policy-dir", args.policy_dir, "policies"),
                                   ("--data-dir", args.data_dir, "data"),
                                   ("--bench-dir", args.bench_dir, "reports")):
        if value != default:
            parts.append(f"{option} {value}")
    return " ".join(parts)


def main(argv=None) -> int:
    args = parse_args(argv)
    # Every policy file becomes its own traced tf.function (evaluation.compiled); after a few
    # dozen, TensorFlow's heuristic warns of "retracing", which one trace per function is not.
    logging.getLogger("tensorflow").setLevel(logging.ERROR)
    progress = Progress()
    os.makedirs(args.out, exist_ok=True)
    progress(f"{args.episodes} episodes per evaluation, seed {args.seed}, writing to {args.out}/")
    sections = {}

    runs = evaluations.evaluate_policies(args, progress)
    sections["policies"] = tables.policy_table(runs)
    sections["held_out"] = tables.held_out_table(runs)
    sections["targets_reached"] = tables.targets_reached_table(runs)
    sections["policy_figures"] = figures.plot_policy_rollouts(runs, args.out)
    progress("drew the policies' rollouts")

    sections["learning_curves"] = tables.learning_curve_tables(args.bench_dir)
    sections["bench_figures"] = {name: os.path.relpath(os.path.join(args.bench_dir, name), args.out)
                                 for name in ("learning_curves.png", "dagger.png")}
    if sections["learning_curves"] is None:
        sections["bench_missing"] = tables.missing_bench_line(args.bench_dir)
        print(f"report: warning: {sections['bench_missing']}; the report goes on without them",
              file=sys.stderr)

    logs = evaluations.training_logs(args.policy_dir)
    sections["training"] = tables.training_table(logs)
    sections["training_figures"] = figures.plot_training(logs, args.out)

    experts = evaluations.evaluate_experts(args, progress)
    sections["experts"] = tables.expert_table(experts)
    sections["expert_figures"] = figures.plot_expert_rollouts(experts, args.out)
    humans = evaluations.evaluate_humans(args, progress)
    sections["humans"] = tables.expert_table(humans)
    sections["summary"] = tables.summary_table(runs, experts, humans)
    sections["human_sentence"] = markdown.human_sentence(humans)
    sections["human_rates"] = tables.human_rates(humans)
    sections["human_figures"] = figures.plot_driver_rollouts(humans, args.out, "human")
    demos = evaluations.load_demonstrations(args, progress)
    sections["demonstrations"] = tables.demonstration_table(demos)
    sections["demonstration_figures"] = figures.plot_demonstrations(demos, args.out, args.quick)
    progress("drew the drivers and the demonstrations")

    intents = evaluations.evaluate_intents(args, progress, intent_inference.goal_posterior,
                                           train_ildist.gaussian_nll)
    sections["intent"] = tables.intent_table(intents)
    sections["intent_confusions"] = [(run, tables.confusion_table(run)) for run in intents
                                     if run.result is not None]
    simulated = evaluations.simulated_rule_results(intents)
    recorded = evaluations.evaluate_intent_demonstrations(args, progress,
                                                           intent_inference.goal_posterior,
                                                           train_ildist.gaussian_nll)
    sections["rules_simulated"] = tables.rule_table(simulated)
    sections["rules_recorded"] = tables.rule_table(recorded)
    sections["rule_confusions"] = [(e, tables.confusion_table(e)) for e in recorded
                                   if e.predictions is not None and e.rule == "posterior"
                                   and e.models == evaluations.SHIPPED_TRAINED_ON["intersection"]]
    sections["intent_figures"] = (figures.plot_intent_runs(intents, args.out)
                                  + figures.plot_knowing(recorded + simulated, args.out))

    assistance = evaluations.evaluate_assistance(args, progress, shared_autonomy.goal_posterior,
                                                 shared_autonomy.robot_action)
    sections["assistance"] = tables.assistance_table(assistance)
    sections["assistance_figures"] = figures.plot_assistance_runs(assistance, args.out)

    command = command_line(args)
    path = os.path.join(args.out, "results.md")
    write_text(path, markdown.build_markdown(args, command, sections))
    write_text(os.path.join(args.out, "results.json"), tables.results_json(args, command, sections))
    print(tables.markdown_table(sections["policies"]))
    print(f"wrote {path} and {sum(len(sections[k]) for k in sections if k.endswith('_figures'))} figures")
    progress("done")
    return 0


if __name__ == "__main__":
    sys.exit(main())
