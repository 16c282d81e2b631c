"""Problem 3(ii)-(iii): score the conditional (branched) imitation policy of a scenario.

    python test_coil.py --scenario intersection --goal left
    python test_coil.py --scenario intersection --visualize

The network takes the observation and a high-level command u (the goal index) and drives
with the head of that command. `--goal G` commands G in every episode and prints the
course's `Success Rate = X` with a 95% Wilson interval. `--goal all` (the default) runs the
same seeds once per goal, commanding that goal, and prints each goal's line and then the
overall rate.

With `--visualize` and a display, the arrow keys choose the command as you watch (left =
0, up = 1, right = 2, down = 3, clipped to the last goal), starting from --goal (left for
'all'), and the window says the command the policy follows; since you pick the branch,
reaching any target counts as a success, and the script says which targets were reached.
Headless, it writes a GIF in which the command is --goal (with --goal all, episode i
commands goal i mod the number of goals), written in each picture.
"""
import os

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")  # keep TensorFlow's start-up chatter out

from hri.errors import reported
from hri.evaluation import (coil_act, combine, evaluation_parser, gif_path, load_checked_policy,
                        parse_test_args, rollout, show_episodes, summary_lines, visualize_line)
from utils import goals


def command_text(names, u: int) -> str:
    """What the picture says of the command the policy follows: 'command u = 1 (straight)'."""
    return f"command u = {u} ({names[u]})"


if __name__ == "__main__":
    with reported():
        args = parse_test_args(evaluation_parser(__doc__.splitlines()[0], goal_default="all"))
        names = goals[args.scenario]
        if args.visualize:
            from carlo.rendering import display_available

            window = display_available()
            print(visualize_line(args), flush=True)
            if window:
                from carlo.keyboard import GoalController

                print(f"In the window the arrow keys pick the command ({GoalController.keys_text(names)}); "
                      "q quits.", flush=True)
        model = load_checked_policy(args, "CoIL")

        if args.visualize:
            if window:
                # A window: the arrow keys pick the branch at every step, starting from --goal.
                start = names.index(args.goal) if args.goal in names else 0
                keys = {}

                def attach(figure):
                    keys["goals"] = GoalController(figure, len(names))
                    start_key = {goal: key for key, goal in GoalController.KEY_GOALS.items()}[start]
                    keys["goals"].key_pressed(start_key)

                act = coil_act(model, args.scenario, lambda: keys["goals"].goal)
                # The user picks the branch, so reaching any target counts.
                episode_goals, on_window, on_episode = "all", attach, None

                def caption():  # the command the arrow keys chose: the branch the policy follows
                    return command_text(names, keys["goals"].goal)
            else:
                # Headless: the command is --goal; with 'all', episodes cycle through the goals.
                command = {"u": 0}
                act = coil_act(model, args.scenario, lambda: command["u"])
                episode_goals = ([names[i % len(names)] for i in range(args.episodes)]
                                 if args.goal == "all" else args.goal)
                on_window, on_episode = None, lambda i, goal_index: command.update(u=goal_index)

                def caption():
                    return command_text(names, command["u"])
            result, gif = show_episodes(args.scenario, episode_goals, act, args.episodes, args.seed,
                                        gif_path("test_coil", args.scenario, args.goal),
                                        on_window=on_window, on_episode=on_episode,
                                        headless=not window,
                                        caption=caption)
            print("\n".join(summary_lines(result)))
            if gif:
                print(f"Animation written to {gif}")
        else:
            commanded = names if args.goal == "all" else [args.goal]
            results = []
            for goal in commanded:  # command u = the goal, in every episode
                act = coil_act(model, args.scenario, names.index(goal))
                results.append(rollout(args.scenario, goal, act, args.episodes, args.seed))
                if args.goal == "all":
                    print(f"Goal {goal}: " + "; ".join(summary_lines(results[-1], terms=False)))
            print("\n".join(summary_lines(combine(results) if args.goal == "all" else results[0])))
