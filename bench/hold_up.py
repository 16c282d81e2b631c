"""What the goals' Gaussian policies make of a driver who only holds Up (the live check of
tests/test_keyboard_wait.py, without a window).

    python -m bench.hold_up [--policy-dir policies] [--episodes 3] [--seed 0]

Each episode (seeds seed, seed + 1, ...) drives the intersection with the action [0, 1.5]
held from the first step, as a person holding the Up key does, which goes straight
through. For the steps that intent inference counts (those approaching the crossing) it
prints the sum of each goal's posterior P(g | o, a) (the course's rule), the summed
log-likelihoods, and per stretch of y - iy the mean posterior and what the goals'
networks predict there: throttle and steering, mean and standard deviation.
"""
from __future__ import annotations

import argparse
import os
import sys

import numpy as np

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")

import carlo  # noqa: E402
from hri import intent  # noqa: E402
from carlo.scenarios.base import KEYBOARD_THROTTLE_LIMIT  # noqa: E402
from hri.goal_policies import load_goal_policies  # noqa: E402
from hri.parts import assignment_part  # noqa: E402

SCENARIO = "intersection"
HELD = np.array([0.0, KEYBOARD_THROTTLE_LIMIT])  # no steering key, Up held
STRETCHES = ((-15, -8), (-8, 0), (0, 5))  # y - iy, metres


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy-dir", default="policies", help="the goals' ILDIST networks")
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    policies = load_goal_policies(SCENARIO, args.policy_dir)
    names = policies.goal_names
    for seed in range(args.seed, args.seed + args.episodes):
        env = carlo.CarloVectorEnv(SCENARIO, 1, goal=["straight"])
        obs, _ = env.reset(seed=seed)
        seen = []
        while True:  # until the car reaches a target, collides or the time is up
            seen.append(obs[0].copy())
            obs, _, terminated, truncated, _ = env.step(HELD[None, :])
            if terminated[0] or truncated[0]:
                break
        seen = np.array(seen)
        actions = np.repeat(HELD[None, :], len(seen), axis=0)
        counted = intent.scored_steps(SCENARIO, seen)
        means, covariances = policies.gaussians(seen[counted].astype(np.float32))
        log_likelihood = intent.log_likelihoods(actions[counted], means, covariances,
                                                assignment_part("gaussian_nll"))
        posterior = assignment_part("goal_posterior")(actions[counted], means, covariances)
        print(f"episode seed {seed}: posterior sums "
              + ", ".join(f"{n} {v:.1f}" for n, v in zip(names, posterior.sum(axis=0)))
              + f" -> {names[int(np.argmax(posterior.sum(axis=0)))]}; log-likelihood sums "
              + ", ".join(f"{n} {v:.0f}" for n, v in zip(names, log_likelihood.sum(axis=0))))
        offset = intent.crossing_offsets(SCENARIO, seen)[counted]
        for low, high in STRETCHES:
            rows = (offset >= low) & (offset < high)
            if not rows.any():
                continue
            spread = np.sqrt(np.diagonal(covariances[rows], axis1=2, axis2=3)).mean(axis=0)
            mean = means[rows].mean(axis=0)
            print(f"  y - iy in [{low}, {high}), speed {seen[counted][rows, 2].mean():.1f} m/s: " + "; ".join(
                f"{n} P {posterior[rows, g].mean():.2f}, throttle {mean[g, 1]:+.2f} +- {spread[g, 1]:.2f}, "
                f"steering {mean[g, 0]:+.3f} +- {spread[g, 0]:.3f}" for g, n in enumerate(names)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
