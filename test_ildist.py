"""Problems 2(viii)-(x), 4(iv): score the Gaussian policy of a scenario and goal.

    python test_ildist.py --scenario intersection --goal left [--visualize] [--sample]

The network outputs a bivariate Gaussian over [steering, throttle]: the mean in its first
two columns, then the 2x2 covariance (row-major). The car is driven with the mean, as in
the course; `--sample` draws each action from the Gaussian instead, with a generator
seeded by --seed. Prints `Success Rate = X` and a 95% Wilson interval.
"""
import os

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")  # keep TensorFlow's start-up chatter out

import numpy as np

from hri.errors import reported
from hri.evaluation import (evaluation_parser, gif_path, ildist_act, load_checked_policy,
                        parse_test_args, rollout, show_episodes, summary_lines,
                        visualize_line)

if __name__ == "__main__":
    with reported():
        parser = evaluation_parser(__doc__.splitlines()[0])
        parser.add_argument("--sample", action="store_true",
                            help="sample each action from the predicted Gaussian instead of "
                                 "driving with its mean")
        args = parse_test_args(parser)
        if args.visualize:
            print(visualize_line(args), flush=True)
        model = load_checked_policy(args, "ILDIST")

        # The policy: observation in, N(mean, covariance) out; act with the mean or a sample.
        rng = np.random.default_rng(args.seed) if args.sample else None
        act = ildist_act(model, args.scenario, rng)

        name = "test_ildist_sample" if args.sample else "test_ildist"
        if args.visualize:
            result, gif = show_episodes(args.scenario, args.goal, act, args.episodes, args.seed,
                                        gif_path(name, args.scenario, args.goal))
        else:
            result, gif = rollout(args.scenario, args.goal, act, args.episodes, args.seed), None
        print("\n".join(summary_lines(result)))
        if gif:
            print(f"Animation written to {gif}")
