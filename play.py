"""Drive a CARLO scenario with the arrow keys, at twice real time.

    python play.py --scenario intersection
    python play.py --scenario intersection --record data/human    # keep your drives

Up/Down: throttle +-1.5; Left/Right: steer (+-0.5 in the intersection, +-0.15 in the
others); releasing a key sets its control back to 0. Episodes follow one another until
--episodes are done or the window is closed ('q' closes it). Each one starts when you
press an arrow key anew (one held through the end of the drive before does not count):
until then the car stands still and its clock does not run. While it runs the window says
which drive it is and the time it has left. Each one's outcome is printed, with how many
remain. Needs a display; without one it says so and exits with status 2.

--record DIR keeps every drive that succeeds as a demonstration: its rows (the
observation at each step, then the [steering, throttle] the keys gave at that step, as
collect_data.py writes them) are appended to DIR/<scenario>_<goal>.npy, where the goal is
the target the car reached (intersection, lanechange) or, in circularroad, the lane the car
ended the 200 steps in. The file is rewritten atomically right after each drive, so
closing the window or Ctrl-C loses no finished drive. Collisions, time-outs and drives cut
short are not recorded.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile

import numpy as np

import carlo
from carlo.files import save_array
from carlo.keyboard import DriverWait, open_driving_window
from carlo.rendering import NoDisplayError
from utils import check_goal_argument, goal_help, goals, read_demonstration_file

SPEEDUP = 2  # each step of dt = 0.1 s is shown for 0.05 s


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", required=True, choices=list(carlo.SCENARIOS),
                        help="which scenario to drive in")
    parser.add_argument("--goal", default="all",
                        help="the goal that counts as success ('all': any target; default all): "
                             + goal_help())
    parser.add_argument("--seed", type=int, default=0,
                        help="seed of the first episode's start; the next ones follow from it")
    parser.add_argument("--episodes", type=int, default=0,
                        help="number of episodes (default 0: until the window is closed)")
    parser.add_argument("--max-steps", type=int, default=0,
                        help="stop after this many steps in all (default 0: no limit)")
    parser.add_argument("--log-controls", action="store_true",
                        help="print one line per step: 'step K steering=S throttle=T'")
    parser.add_argument("--record", metavar="DIR", default=None,
                        help="append each successful drive, as demonstration rows (observation, "
                             "then steering and throttle), to DIR/<scenario>_<goal>.npy: the "
                             "goal is the target reached, in circularroad the lane the drive "
                             "ended in; DIR is created if missing")
    args = parser.parse_args(argv)
    check_goal_argument(parser, args.scenario, args.goal)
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


# ---- recording drives ----------------------------------------------------------------------
class RecordError(Exception):
    """A recording folder or file that cannot be used; the message is one line."""


def reached_goal_name(scenario: str, env, info: dict, obs) -> str | None:
    """The goal a finished, successful drive counts for: the target the car reached, or in
    circularroad (no targets) the lane it ended in. None when the drive did not succeed."""
    if not info["is_success"]:
        return None
    reached = env.goal_reached(obs, info)
    return env.goals[reached] if reached >= 0 else None


def check_record_dir(folder: str):
    """Create `folder` if missing and make sure a file can be written in it (RecordError)."""
    try:
        os.makedirs(folder, exist_ok=True)
        handle, probe = tempfile.mkstemp(dir=folder, prefix=".play-record-check.")
        os.close(handle)
        os.remove(probe)
    except OSError as err:
        raise RecordError(f"cannot record to {folder}: {err.strerror or err}") from None


def count_drives(scenario: str, data: np.ndarray) -> int | None:
    """The drives stacked in a demonstration matrix, or None where they cannot be told
    apart (utils.split_drives only splits intersection files)."""
    from utils import split_drives

    try:
        return len(split_drives(scenario, data))
    except ValueError:
        return None


def load_recording(scenario: str, path: str) -> np.ndarray | None:
    """The rows already in `path` (None if there is no such file); RecordError if the file
    is not a demonstration matrix of this scenario."""
    if not os.path.exists(path):
        return None
    try:
        return read_demonstration_file(scenario, path)
    except ValueError as err:
        raise RecordError(f"cannot append to {path}: {err}") from None


def append_drive(scenario: str, path: str, rows) -> tuple[int, int | None]:
    """Append one drive's rows to the demonstration file `path` (created if missing),
    writing it atomically. Returns (rows now in the file, drives now in it or None where
    the scenario's drives cannot be counted in a stacked file)."""
    rows = np.asarray(rows, dtype=np.float64)
    existing = load_recording(scenario, path)
    data = rows if existing is None else np.concatenate([existing, rows], axis=0)
    try:
        save_array(path, data)
    except OSError as err:
        raise RecordError(f"cannot write {path}: {err.strerror or err}") from None
    return len(data), count_drives(scenario, data)


class Recorder:
    """Appends successful drives to DIR/<scenario>_<goal>.npy and says what it did."""

    def __init__(self, scenario: str, folder: str):
        from utils import data_path

        check_record_dir(folder)
        self.scenario, self.folder = scenario, folder
        self.paths = {goal: data_path(scenario, goal, folder)
                      for goal in carlo.SCENARIOS[scenario].goals}
        # Rows each file held before this run (drives of other scenarios than the
        # intersection cannot be counted in a stacked file, so the run counts its own).
        self.rows_before = {}
        for goal, path in self.paths.items():
            data = load_recording(scenario, path)
            self.rows_before[goal] = 0 if data is None else len(data)
        self.drives_this_run = dict.fromkeys(self.paths, 0)

    def record(self, drive: int, goal: str, rows) -> str:
        path = self.paths[goal]
        _, drives = append_drive(self.scenario, path, rows)
        self.drives_this_run[goal] += 1
        if drives is None:
            drives = self.drives_this_run[goal]
            count = f"{drives} drive{'s' if drives != 1 else ''}"
            if self.rows_before[goal]:
                count += (f" this run, after {self.rows_before[goal]} earlier rows whose "
                          f"drives a {self.scenario} file cannot tell apart")
        else:
            count = f"{drives} drive{'s' if drives != 1 else ''}"
        return f"drive {drive}: {goal}, {len(rows)} steps -> {path} ({count})"


def headless_command(scenario: str) -> str:
    """A command that shows the scenario without a display: a test script's --visualize,
    which writes an animated GIF (IL in the intersection, ILDIST elsewhere)."""
    script = "test_il.py" if scenario == "intersection" else "test_ildist.py"
    return f"`python {script} --scenario {scenario} --goal {goals[scenario][0]} --visualize`"


def main(argv=None) -> int:
    args = parse_args(argv)
    recorder = None
    if args.record is not None:
        try:
            recorder = Recorder(args.scenario, args.record)
        except RecordError as err:
            print(f"play.py: {err}", file=sys.stderr)
            return 2
    env = carlo.SCENARIOS[args.scenario](args.goal)
    obs, _ = env.reset(seed=args.seed)
    try:
        renderer, controller = open_driving_window(env, f"CARLO: {args.scenario}", SPEEDUP / env.dt)
    except NoDisplayError as err:
        print(f"play.py: {err}; to watch the scenario headless, {headless_command(args.scenario)} "
              "draws a trained policy's drives into a GIF", file=sys.stderr)
        return 2
    drives = DriverWait(env, renderer, controller, args.episodes)
    print(drives.introduction(), flush=True)
    total_steps, episode, status, last = 0, 0, 0, None
    try:
        while not controller.closed and (args.episodes == 0 or episode < args.episodes):
            if episode > 0:
                obs, _ = env.reset()
                renderer.set_world(env.world)
            if not drives.wait(episode + 1, last):  # a drive never started is not counted
                break
            episode += 1
            steps, done, info, rows = 0, False, None, []
            alive = renderer.draw()  # draw() also processes the window's key events
            while alive and not done and not controller.closed:
                if args.max_steps and total_steps >= args.max_steps:
                    break
                steering, throttle = controller.steering, controller.throttle
                if recorder is not None:
                    rows.append(np.concatenate([np.asarray(obs, dtype=np.float64),
                                                [steering, throttle]]))
                obs, _, terminated, truncated, info = env.step([steering, throttle])
                steps += 1
                total_steps += 1
                if args.log_controls:
                    print(f"step {total_steps} steering={steering:g} throttle={throttle:g}",
                          flush=True)
                done = terminated or truncated
                drives.show()
                alive = renderer.draw()
            if info is not None:
                result = outcome(env, info) if done else "stopped"
                print(f"episode {episode}: {result} after {steps} steps ({steps * env.dt:.1f} s)",
                      flush=True)
                goal = reached_goal_name(args.scenario, env, info, obs) if done else None
                if recorder is not None and goal is not None:
                    try:
                        print(recorder.record(episode, goal, np.stack(rows)), flush=True)
                    except RecordError as err:
                        print(f"play.py: {err}", file=sys.stderr)
                        status = 2
                        break
                if done:
                    print(drives.remaining(episode), flush=True)
                    last = f"Drive {episode}: {result}"
            if args.max_steps and total_steps >= args.max_steps:
                break
    except KeyboardInterrupt:
        pass
    finally:
        renderer.close()
    return status


if __name__ == "__main__":
    sys.exit(main())
