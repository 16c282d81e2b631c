"""Regenerate the demonstrations in data/ with the course's demonstrators (carlo.drivers).

    python collect_data.py                                   # all seven files
    python collect_data.py --scenario intersection --goal left [--episodes 400] [--seed 0]
    python collect_data.py --scenario intersection --driver expert --out data/expert
    python collect_data.py --scenario lanechange --goal right --evaluate --episodes 1000

Who drives, as in the course: in the intersection a person at the keyboard, the simulated
keyboard human of `carlo.drivers` (`--driver human`); in lanechange and circularroad the
course's scripted drivers (`--driver expert`). `--driver expert` in the intersection is our
path tracker, whose smooth drives are kept for comparison:

    python collect_data.py --scenario intersection --driver expert --out data/expert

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
import sys
import time

import numpy as np

import carlo
from carlo.files import write_atomically
from carlo.drivers import DRIVERS, make_driver
from carlo.scenarios.base import STEERING_LIMIT, THROTTLE_MAX, THROTTLE_MIN
from utils import data_path, goals, scenario_names

MAX_ATTEMPTS_FACTOR = 5  # give up when this many times --episodes have been tried


class ProgressBar:
    """A one-line bar on stderr, drawn only when stderr is a terminal."""

    def __init__(self, label: str, total: int, width: int = 30):
        self.label, self.total, self.width = label, total, width
        self.enabled = sys.stderr.isatty()
        self._last = -1

    def update(self, done: int):
        if not self.enabled:
            return
        filled = int(self.width * min(done, self.total) / self.total)
        if filled == self._last:
            return
        self._last = filled
        sys.stderr.write(f"\r{self.label} [{'#' * filled}{'.' * (self.width - filled)}] "
                         f"{min(done, self.total)}/{self.total}")
        sys.stderr.flush()

    def close(self):
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()


# Who drives by default: the course's demonstrators, a person at the keyboard in the
# intersection and the scripted drivers (spec sections 5 and 6) elsewhere.
DEFAULT_DRIVERS = {"intersection": "human", "lanechange": "expert", "circularroad": "expert"}


def run_first_episodes(scenario: str, goal: int, first_seed: int, num_episodes: int,
                       rng: np.random.Generator, progress=None, driver_name: str = "expert"):
    """Let the driver drive `num_episodes` envs seeded first_seed, first_seed + 1, ...

    Returns (episodes, successes): a list of (length, obs_size + 2) float64 arrays, one per
    seed in order, and a bool array of whether each succeeded. The rows hold the action as
    the driver gave it (a keyboard human's noisy keys may pass the limits; the env clips).
    """
    driver = make_driver(driver_name, scenario, np.full(num_episodes, goal), rng)
    env = carlo.CarloVectorEnv(scenario, num_envs=num_episodes, goal=goal)
    obs, _ = env.reset(seed=first_seed)
    active = np.ones(num_episodes, dtype=bool)
    success = np.zeros(num_episodes, dtype=bool)
    lengths = np.zeros(num_episodes, dtype=int)
    steps = []
    while active.any():
        actions = driver.act(obs)
        applied = np.stack([np.clip(actions[:, 0], -STEERING_LIMIT, STEERING_LIMIT),
                            np.clip(actions[:, 1], THROTTLE_MIN, THROTTLE_MAX)], axis=1)
        steps.append(np.concatenate([obs, actions], axis=1))
        lengths[active] += 1
        obs, _, terminated, truncated, info = env.step(applied)
        ended = active & (terminated | truncated)
        success[ended] = info["is_success"][ended]
        active &= ~ended
        if progress is not None:
            progress(int(np.sum(~active)))
    rows = np.stack(steps, axis=1)  # (episodes, steps, columns)
    return [rows[i, :lengths[i]] for i in range(num_episodes)], success


def collect(scenario: str, goal: str, episodes: int = 400, seed: int = 0, verbose: bool = True,
            driver: str | None = None):
    """`episodes` successful demonstrations as one (rows, obs_size + 2) float64 matrix, by
    `driver` (default: the course's demonstrator of the scenario, DEFAULT_DRIVERS).

    Returns (data, info) with info = {"dropped", "seeds_tried", "lengths"}.
    """
    goal_index = goals[scenario].index(goal)
    driver = driver or DEFAULT_DRIVERS[scenario]
    kept, lengths, dropped, tried, round_index = [], [], 0, 0, 0
    bar = ProgressBar(f"{scenario} {goal}", episodes)
    while len(kept) < episodes:
        if tried >= MAX_ATTEMPTS_FACTOR * episodes:
            bar.close()
            raise RuntimeError(f"{scenario} {goal}: only {len(kept)} of {tried} {driver} episodes "
                               f"succeeded; the driver is broken")
        missing = episodes - len(kept)
        rng = np.random.default_rng([seed, round_index])  # not the envs' streams
        done_before = len(kept)
        episode_rows, success = run_first_episodes(
            scenario, goal_index, seed + tried, missing, rng,
            progress=lambda n: bar.update(done_before + n), driver_name=driver)
        for rows, ok in zip(episode_rows, success):
            if ok:
                kept.append(rows)
                lengths.append(len(rows))
        dropped += int(np.sum(~success))
        tried += missing
        round_index += 1
    bar.close()
    data = np.concatenate(kept, axis=0).astype(np.float64)
    if verbose:
        print(f"{scenario} {goal}: {episodes} {driver} demonstrations, {len(data)} rows "
              f"(episodes of {min(lengths)}-{max(lengths)} steps); dropped {dropped} failed "
              f"episode{'s' if dropped != 1 else ''} of {tried} seeds")
    return data, {"dropped": dropped, "seeds_tried": tried, "lengths": np.array(lengths)}


def evaluate(scenario: str, goal: str, episodes: int, seed: int = 0, driver: str | None = None) -> float:
    """The driver's success rate over episodes seeded seed .. seed + episodes - 1."""
    goal_index = goals[scenario].index(goal)
    bar = ProgressBar(f"{scenario} {goal}", episodes)
    _, success = run_first_episodes(scenario, goal_index, seed, episodes,
                                    np.random.default_rng([seed, 0]), progress=bar.update,
                                    driver_name=driver or DEFAULT_DRIVERS[scenario])
    bar.close()
    return float(np.mean(success))


def save_atomically(path: str, data: np.ndarray):
    """np.save to a temporary file beside `path`, then rename it into place."""
    write_atomically(path, lambda temporary: np.save(temporary, data), ".npy")


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", choices=scenario_names,
                        help="scenario to collect (default: all)")
    parser.add_argument("--goal", help="goal of the scenario (default: every goal of it)")
    parser.add_argument("--episodes", type=int, default=400,
                        help="successful demonstrations per file, or episodes to evaluate")
    parser.add_argument("--seed", type=int, default=0, help="first episode seed")
    parser.add_argument("--driver", choices=list(DRIVERS), default=None,
                        help="who drives: 'human' (a simulated person at the keyboard; 'noisy' "
                             "is its old name) or 'expert' (the scripted driver; in the "
                             "intersection a path tracker). Default: the course's demonstrator, "
                             "the human in the intersection and the scripted drivers elsewhere")
    parser.add_argument("--out", default="data", help="folder the .npy files go to")
    parser.add_argument("--all", action="store_true", help="all seven files (the default)")
    parser.add_argument("--evaluate", action="store_true",
                        help="only print the driver's success rate; write nothing")
    args = parser.parse_args(argv)
    if args.all and (args.scenario or args.goal):
        parser.error("--all regenerates every file: give it without --scenario and --goal")
    if args.goal is not None and args.scenario is None:
        parser.error(f"--goal {args.goal!r} needs --scenario")
    if args.goal is not None and args.goal not in goals[args.scenario]:
        parser.error(f"unknown goal {args.goal!r} for scenario {args.scenario!r}: choose one of "
                     f"{', '.join(goals[args.scenario])}")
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
    for scenario, goal in jobs:
        if args.evaluate:
            rate = evaluate(scenario, goal, args.episodes, args.seed, args.driver)
            prefix = f"{scenario} {goal}: " if len(jobs) > 1 else ""
            print(f"{prefix}Success Rate = {rate}")
        else:
            data, _ = collect(scenario, goal, args.episodes, args.seed, driver=args.driver)
            path = data_path(scenario, goal, args.out)
            save_atomically(path, data)
            print(f"  wrote {path}")
    if len(jobs) > 1:
        print(f"done in {time.perf_counter() - started:.1f} s")


if __name__ == "__main__":
    main()
