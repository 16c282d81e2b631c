"""Drive a CARLO scenario with the arrow keys, at twice real time.

    python play.py --scenario intersection

Up/Down: throttle +-1.5; Left/Right: steer (+-0.5 in the intersection, +-0.15 in the
others); releasing a key sets its control back to 0. Episodes follow one another until
--episodes are done or the window is closed ('q' closes it). Each one's outcome is
printed. Needs a display; without one it says so and exits with status 2.
"""
from __future__ import annotations

import argparse
import sys

import carlo
from carlo.keyboard import open_driving_window
from carlo.rendering import NoDisplayError

SPEEDUP = 2  # each step of dt = 0.1 s is shown for 0.05 s


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", required=True, choices=list(carlo.SCENARIOS),
                        help="which scenario to drive in")
    parser.add_argument("--goal", default="all",
                        help="the goal that counts as success (a goal name of the scenario, "
                             "or 'all': any target; default all)")
    parser.add_argument("--seed", type=int, default=0,
                        help="seed of the first episode's start; the next ones follow from it")
    parser.add_argument("--episodes", type=int, default=0,
                        help="number of episodes (default 0: until the window is closed)")
    parser.add_argument("--max-steps", type=int, default=0,
                        help="stop after this many steps in all (default 0: no limit)")
    parser.add_argument("--log-controls", action="store_true",
                        help="print one line per step: 'step K steering=S throttle=T'")
    args = parser.parse_args(argv)
    goals = list(carlo.SCENARIOS[args.scenario].goals) + ["all"]
    if args.goal not in goals:
        parser.error(f"argument --goal: invalid choice {args.goal!r} for scenario "
                     f"{args.scenario!r} (choose from {', '.join(goals)})")
    for name in ("episodes", "max_steps"):
        if getattr(args, name) < 0:
            parser.error(f"argument --{name.replace('_', '-')}: must be >= 0, "
                         f"got {getattr(args, name)}")
    return args


def outcome(env, info: dict) -> str:
    """How a finished episode ended: collision, success (with the target reached) or time-out."""
    if info["collision"]:
        return "collision"
    if info["is_success"]:
        reached = info["reached_goal"]
        return f"success ({env.goals[reached]})" if reached >= 0 else "success"
    return "time-out"


def main(argv=None) -> int:
    args = parse_args(argv)
    env = carlo.SCENARIOS[args.scenario](args.goal)
    env.reset(seed=args.seed)
    try:
        renderer, controller = open_driving_window(env, f"CARLO: {args.scenario}", SPEEDUP / env.dt)
    except NoDisplayError as err:
        print(f"play.py: {err}", file=sys.stderr)
        return 2
    total_steps, episode = 0, 0
    try:
        while not controller.closed and (args.episodes == 0 or episode < args.episodes):
            if episode > 0:
                env.reset()
                renderer.set_world(env.world)
            episode += 1
            steps, done, info = 0, False, None
            alive = renderer.draw()  # draw() also processes the window's key events
            while alive and not done and not controller.closed:
                if args.max_steps and total_steps >= args.max_steps:
                    break
                steering, throttle = controller.steering, controller.throttle
                _, _, terminated, truncated, info = env.step([steering, throttle])
                steps += 1
                total_steps += 1
                if args.log_controls:
                    print(f"step {total_steps} steering={steering:g} throttle={throttle:g}",
                          flush=True)
                done = terminated or truncated
                alive = renderer.draw()
            if info is not None:
                result = outcome(env, info) if done else "stopped"
                print(f"episode {episode}: {result} after {steps} steps ({steps * env.dt:.1f} s)",
                      flush=True)
            if args.max_steps and total_steps >= args.max_steps:
                break
    except KeyboardInterrupt:
        pass
    finally:
        renderer.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
