"""How fast the simulator steps, against the course's pure-Python step (issue 2, item 5).

Prints
  (a) the course's intersection step (tests/course_reference.py), in microseconds;
  (b) our scalar step of each scenario, and how many times faster than the course's it is
      (target: 10x for the intersection);
  (c) our batched step of each scenario with N envs (default 1000), in env-steps per
      second, and how many times the course's per-env-step rate that is (target: 1000x
      for the intersection).

Method: time.perf_counter; a warm-up first; each figure is the median over repeats. The
scalar figures time `step` alone (resets happen between the timed calls); the batched
figure includes its autoresets, as a rollout would. Actions are one seeded stream:
steering N(0, 0.15) and throttle U(-1, 1.5), the same for the course and for us.

    python -m bench.bench_sim [--seed 0] [--num-envs 1000] [--repeats 7]
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

import carlo

# The course's step is a test oracle: it lives with the tests.
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "tests"))
from course_reference import CourseIntersection  # noqa: E402

SCALAR_TARGET, BATCHED_TARGET = 10.0, 1000.0


def action_stream(rng: np.random.Generator, shape: tuple) -> np.ndarray:
    steering = rng.normal(0.0, 0.15, shape)
    throttle = rng.uniform(-1.0, 1.5, shape)
    return np.stack([steering, throttle], axis=-1)


def clocks() -> np.ndarray:
    """(wall, cpu) now: perf_counter, and this process's CPU time, which other load on a
    shared machine does not inflate."""
    return np.array([time.perf_counter(), time.process_time()])


def time_scalar_steps(env, actions: np.ndarray, seed: int, done_of) -> np.ndarray:
    """(wall, cpu) seconds per `env.step` over the given actions, resets excluded."""
    env_seed = seed
    env.reset(seed=env_seed)
    in_resets = np.zeros(2)
    start = clocks()
    for action in actions:
        if done_of(env.step(action)):
            env_seed += 1
            reset_start = clocks()
            env.reset(seed=env_seed)
            in_resets += clocks() - reset_start
    return (clocks() - start - in_resets) / len(actions)


def median_over_repeats(measure, repeats: int) -> np.ndarray:
    return np.median([measure(k) for k in range(repeats)], axis=0)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0, help="seed of the actions and the episodes")
    parser.add_argument("--num-envs", type=int, default=1000, help="N of the batched step")
    parser.add_argument("--repeats", type=int, default=7, help="repeats; the median is reported")
    parser.add_argument("--course-steps", type=int, default=600, help="course steps per repeat")
    parser.add_argument("--scalar-steps", type=int, default=3000, help="scalar steps per repeat")
    parser.add_argument("--batched-steps", type=int, default=200, help="batched steps per repeat")
    args = parser.parse_args()
    if min(args.num_envs, args.repeats, args.course_steps, args.scalar_steps, args.batched_steps) < 1:
        parser.error("--num-envs, --repeats and the step counts must be at least 1")

    rng = np.random.default_rng(args.seed)
    load = ", load average %.1f" % os.getloadavg()[0] if hasattr(os, "getloadavg") else ""
    print(f"numpy {np.__version__}, {os.cpu_count()} CPUs{load}; medians of {args.repeats} "
          "repeats; wall = perf_counter, [cpu] = process_time (what other load leaves alone)")

    # (a) the course's step.
    course = CourseIntersection(goal=1)
    course_actions = action_stream(rng, (args.repeats + 1, args.course_steps))
    time_scalar_steps(course, course_actions[-1][:200], args.seed, lambda r: r[2])  # warm-up
    course_step = median_over_repeats(
        lambda k: time_scalar_steps(course, course_actions[k], args.seed + 1000 * k, lambda r: r[2]),
        args.repeats)
    course_rate = 1.0 / course_step
    print(f"(a) course intersection step (pure Python, tests/course_reference.py): "
          f"{course_step[0] * 1e6:.1f} us [{course_step[1] * 1e6:.1f} us], "
          f"{course_rate[0]:,.0f} env-steps/s [{course_rate[1]:,.0f}]")

    # (b) our scalar step.
    print("(b) our scalar step, the Gymnasium env (the N = 1 case of the batched step):")
    scalar_actions = action_stream(rng, (args.repeats + 1, args.scalar_steps))
    for name, cls in carlo.SCENARIOS.items():
        env = cls(goal=0)
        time_scalar_steps(env, scalar_actions[-1][:300], args.seed, lambda r: r[2] or r[3])
        step = median_over_repeats(
            lambda k: time_scalar_steps(env, scalar_actions[k], args.seed + 1000 * k,
                                        lambda r: r[2] or r[3]), args.repeats)
        ratio = course_step / step
        target = (f"  target >= {SCALAR_TARGET:.0f}x: {'met' if ratio[0] >= SCALAR_TARGET else 'MISSED'}"
                  if name == "intersection" else "")
        print(f"    {name:13s} {step[0] * 1e6:7.1f} us [{step[1] * 1e6:7.1f} us]  "
              f"{ratio[0]:5.1f}x [{ratio[1]:5.1f}x] the course's step{target}")

    # (c) our batched step.
    print(f"(c) our batched step, N = {args.num_envs} (autoresets included):")
    batched_actions = action_stream(rng, (args.batched_steps, args.num_envs))
    for name in carlo.SCENARIOS:
        vec = carlo.CarloVectorEnv(name, num_envs=args.num_envs, goal=0)
        vec.reset(seed=args.seed)
        for action in batched_actions[:20]:  # warm-up
            vec.step(action)

        def measure(_):
            start = clocks()
            for action in batched_actions:
                vec.step(action)
            return (clocks() - start) / args.batched_steps

        step = median_over_repeats(measure, args.repeats)
        rate = args.num_envs / step
        ratio = rate / course_rate
        target = (f"  target >= {BATCHED_TARGET:.0f}x: {'met' if ratio[0] >= BATCHED_TARGET else 'MISSED'}"
                  if name == "intersection" else "")
        print(f"    {name:13s} {rate[0]:10,.0f} env-steps/s [{rate[1]:10,.0f}]  "
              f"{ratio[0]:5.0f}x [{ratio[1]:5.0f}x] the course's rate{target}")


if __name__ == "__main__":
    main()
