"""Regenerate the demonstrations in data/ with the course's demonstrators (carlo.drivers).

    python collect_data.py                                   # all seven files
    python collect_data.py --scenario intersection --goal left [--episodes 400] [--seed 0]
    python collect_data.py --scenario intersection --driver expert --out data/expert
    python collect_data.py --scenario lanechange --goal right --evaluate --episodes 1000
    python collect_data.py --scenario intersection --driver people --seed 100000   # data/people

Who drives, as in the course: in the intersection a person at the keyboard, the simulated
keyboard human of `carlo.drivers` (`--driver human`); in lanechange and circularroad the
course's scripted drivers (`--driver expert`). `--driver expert` in the intersection is our
path tracker, whose smooth drives are kept for comparison:

    python collect_data.py --scenario intersection --driver expert --out data/expert

`--driver people` (the intersection only) is several people in equal shares
(`carlo.people.TRAINING_PEOPLE`: ours and the variants), person i from seed + 1000 i; their
drives (by default into data/people) are what the intersection's Gaussian policies learn
from, so that they know how differently people drive. The shipped files start at seed 100000,
away from the seeds whose drives the benches read.

Each file `<out>/<scenario>_<goal>.npy` is one float64 matrix, a row per time step: the
observation, then `[steering, throttle]` as the driver gave it (the scripted drivers stay
within the action limits; the keyboard human's noisy keys may pass them, and the car clips
them), episodes one after another in seed order. That is the course's format.

How episodes are run: the driver drives `carlo.CarloVectorEnv` with one sub-env per
episode, seeded `seed, seed + 1, ...`, in lockstep until every sub-env has ended; only each
sub-env's first episode is kept. Failed episodes (a collision, or the time limit without
success) are dropped and replaced by the next seeds until `--episodes` successful ones are
in hand; the script says how many it dropped. The driver's noise comes from a generator
seeded by (seed, round), so the same seed gives a byte-identical file.
"""
from __future__ import annotations

import argparse
import time

from carlo.collection import collect, evaluate
from carlo.drivers import DRIVERS
from carlo.files import save_array
from carlo.people import PEOPLE_DATA_DIR, collect_people
from utils import check_goal_argument, data_path, goal_help, goals, progress_bar, scenario_names


PEOPLE = "people"  # --driver: the training people of carlo.people, in equal shares


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", choices=scenario_names,
                        help="scenario to collect (default: all)")
    parser.add_argument("--goal", help="goal of the scenario (default: every goal of it): "
                                       + goal_help(allow_all=False))
    parser.add_argument("--episodes", type=int, default=400,
                        help="successful demonstrations per file, or episodes to evaluate")
    parser.add_argument("--seed", type=int, default=0, help="first episode seed")
    parser.add_argument("--driver", choices=[*DRIVERS, PEOPLE], default=None,
                        help="who drives: 'human' (a simulated person at the keyboard), "
                             "'expert' (the scripted driver; in the intersection a path "
                             "tracker) or 'people' (the intersection only: several simulated "
                             "people in equal shares). Default: the course's demonstrator, the "
                             "human in the intersection and the scripted drivers elsewhere")
    parser.add_argument("--out", default=None,
                        help="folder the .npy files go to (default data; data/people for "
                             "--driver people)")
    parser.add_argument("--all", action="store_true", help="all seven files (the default)")
    parser.add_argument("--evaluate", action="store_true",
                        help="only print the driver's success rate; write nothing")
    args = parser.parse_args(argv)
    if args.all and (args.scenario or args.goal):
        parser.error("--all regenerates every file: give it without --scenario and --goal")
    if args.goal is not None and args.scenario is None:
        parser.error(f"--goal {args.goal!r} needs --scenario")
    if args.goal is not None:
        check_goal_argument(parser, args.scenario, args.goal, allow_all=False)
    if args.driver == PEOPLE and args.scenario != "intersection":
        parser.error("--driver people drives the intersection only: give --scenario intersection")
    if args.driver == PEOPLE and args.evaluate:
        parser.error("--evaluate measures one driver: evaluate a person with --driver human")
    if args.out is None:
        args.out = PEOPLE_DATA_DIR if args.driver == PEOPLE else "data"
    if args.episodes < 1:
        parser.error(f"--episodes must be at least 1, got {args.episodes}")
    if args.seed < 0:
        parser.error(f"--seed must be a non-negative integer, got {args.seed}")
    return args


def main(argv=None):
    args = parse_args(argv)
    scenarios = [args.scenario] if args.scenario else scenario_names
    jobs = [(s, g) for s in scenarios for g in ([args.goal] if args.goal else goals[s])]
    started = time.perf_counter()
    if args.evaluate:
        driver = {"human": "the simulated keyboard human", "expert": "the scripted expert",
                  None: "the course's demonstrator"}.get(args.driver, args.driver)
        print(f"Success Rate: the share of {args.episodes} episodes (seeds {args.seed}.."
              f"{args.seed + args.episodes - 1}) that end in success with {driver} at the wheel: the "
              "goal reached (circularroad: the goal lane at the end) without a collision within "
              "200 steps")
    for scenario, goal in jobs:
        if args.evaluate:
            with progress_bar(f"{scenario} {goal} episodes", args.episodes) as bar:
                rate = evaluate(scenario, goal, args.episodes, args.seed, args.driver,
                                progress=lambda n: bar.update(n - bar.n))
            prefix = f"{scenario} {goal}: " if len(jobs) > 1 else ""
            print(f"{prefix}Success Rate = {rate}")
        else:
            with progress_bar(f"{scenario} {goal} demonstrations", args.episodes) as bar:
                if args.driver == PEOPLE:
                    data, _ = collect_people(goal, args.episodes, args.seed, verbose=False,
                                             progress=lambda n: bar.update(n - bar.n))
                else:
                    data, _ = collect(scenario, goal, args.episodes, args.seed, driver=args.driver,
                                      progress=lambda n: bar.update(n - bar.n))
            path = data_path(scenario, goal, args.out)
            save_array(path, data)
            print(f"  wrote {path}")
    if len(jobs) > 1:
        print(f"done in {time.perf_counter() - started:.1f} s")


if __name__ == "__main__":
    main()
