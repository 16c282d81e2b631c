"""Problems 2(ii)-(iv), 3(i): score the behavior-cloning policy of a scenario and goal.

    python test_il.py --scenario intersection --goal left [--visualize]
    python test_il.py --scenario intersection --goal straight --kind DAgger

Runs 100 seeded episodes in lockstep (one model call per step for the whole batch) and
prints the course's `Success Rate = X` line with a 95% Wilson interval. With `--goal all`
any target counts, and the script says which targets the policy reached (Problem 3(i)).
`--kind DAgger` scores train_dagger.py's policy instead (the same network, trained by DAgger).
"""
import os

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")  # keep TensorFlow's start-up chatter out

from hri.errors import reported
from hri.evaluation import (evaluation_parser, gif_path, il_act, load_checked_policy,
                        parse_test_args, rollout, show_episodes, summary_lines,
                        visualize_line)

if __name__ == "__main__":
    with reported():
        parser = evaluation_parser(__doc__.splitlines()[0])
        parser.add_argument("--kind", choices=("IL", "DAgger"), default="IL",
                            help="which behaviour-cloning network: train_il.py's (IL, the default) "
                                 "or train_dagger.py's (DAgger)")
        args = parse_test_args(parser)
        if args.visualize:
            print(visualize_line(args), flush=True)
        model = load_checked_policy(args, args.kind)

        # The policy: observation in, [steering, throttle] out.
        act = il_act(model, args.scenario)

        if args.visualize:
            result, gif = show_episodes(args.scenario, args.goal, act, args.episodes, args.seed,
                                        gif_path("test_il" if args.kind == "IL" else "test_dagger",
                                                 args.scenario, args.goal))
        else:
            result, gif = rollout(args.scenario, args.goal, act, args.episodes, args.seed), None
        print("\n".join(summary_lines(result)))
        if gif:
            print(f"Animation written to {gif}")
