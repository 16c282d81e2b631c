"""The figures of issue 3: expert success over 1000 seeded episodes per goal, and the
size, episode lengths, speeds and regeneration time of the shipped demonstrations.

    python -m bench.bench_experts [--episodes 1000] [--seeds 0 10000] [--data data]
"""
import argparse
import os
import time

import numpy as np

from carlo import collection
from utils import goals



def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=1000, help="episodes per goal and seed")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 10000],
                        help="first seed of each batch of episodes")
    parser.add_argument("--data", default="data", help="folder of the shipped files")
    args = parser.parse_args()

    print(f"expert success over {args.episodes} seeded episodes per goal")
    for scenario, names in goals.items():
        for goal in names:
            rates = [collection.evaluate(scenario, goal, args.episodes, seed) for seed in args.seeds]
            print(f"  {scenario:13s} {goal:9s} " + "  ".join(
                f"seeds {s}..{s + args.episodes - 1}: {r:.3f}" for s, r in zip(args.seeds, rates)))

    print("regenerating every file (400 episodes, seed 0), compared with the shipped ones")
    started = time.perf_counter()
    for scenario, names in goals.items():
        for goal in names:
            data, info = collection.collect(scenario, goal, verbose=False)
            path = os.path.join(args.data, f"{scenario}_{goal}.npy")
            same = os.path.exists(path) and np.array_equal(np.load(path), data)
            speed = data[:, collection.SCENARIOS[scenario].column("speed")]
            print(f"  {scenario}_{goal}: {len(data)} rows, episodes {info['lengths'].min()}-"
                  f"{info['lengths'].max()} steps, speed {speed.min():.1f}-{speed.max():.1f} m/s "
                  f"(95% below {np.percentile(speed, 95):.1f}), dropped {info['dropped']}, "
                  f"{'identical to' if same else 'DIFFERS from'} {path}")
    print(f"  all seven in {time.perf_counter() - started:.1f} s")


if __name__ == "__main__":
    main()
