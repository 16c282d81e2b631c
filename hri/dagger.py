"""DAgger's machinery (Ross, Gordon and Bagnell, 2011): let a scripted expert label the
states a policy visits, and aggregate them into the demonstrations.

Behaviour cloning learns only the states the demonstrator visited; a policy that is a
little off drifts into states no demonstration shows and errs on from there (covariate
shift, Problem 2). DAgger rolls the policy out, asks the expert what it would have done in
every state the policy reached, adds those labelled states to the data and retrains.

`label_rollouts` drives a batch of seeded episodes in lockstep (`evaluation.rollout`, one
model call per step for the whole batch) and returns the visited states with the
expert's labels, in the demonstration format (observation, then [steering, throttle]).
With `beta` > 0 each step's executed action is the expert's with probability `beta` and
the policy's otherwise, as DAgger's mixture policy beta pi* + (1 - beta) pi_hat; the
label is the expert's either way. `beta_schedule` is Ross et al.'s beta_i = p^i.

The labeller is `carlo.drivers`' expert without its demonstration noise: the action it
means, E[a | o, g], which is also what a squared-error policy learns from noisy labels.
"""
from __future__ import annotations

import math

import numpy as np

from hri import evaluation
from hri.errors import Stopped, UserError, error_line
import utils
from carlo.drivers import make_driver

# Labellers: the scripted drivers of carlo.drivers that can label any state. The keyboard
# human is not one: its keys depend on what it saw and pressed before (its reaction delay,
# its model of its own keys), which a policy's rollout does not give it.
LABELLERS = ("expert",)
# A first guess of a rollout's length, to size the first batch of episodes (the shortest
# successful drives take about 60 steps; a crash may come sooner, a stall takes 200).
TYPICAL_STEPS = 100


def beta_schedule(p: float, rounds: int) -> list[float]:
    """beta of rounds 1..rounds: p^i (Ross et al.'s beta_i = p^(i-1), counted from their
    first round, which here is the behaviour cloning on the initial drives, round 0)."""
    return [p ** i for i in range(1, rounds + 1)]


def label_rollouts(scenario: str, goal: str, act, labels: int, seed, beta: float = 0.0,
                   labeller: str = "expert") -> dict:
    """At least `labels` states visited by the mixture of `act` and the expert, with the
    expert's labels, in whole drives.

    The episodes' seeds (10,000 and more, apart from the evaluation seeds 0..999) and the
    mixture's coin flips come from generators seeded by `seed`, an int or a sequence of
    them (e.g. (training seed, round)). Episodes run in lockstep batches until `labels`
    states are in hand; whole episodes are kept, in seed order, so the last one may overshoot `labels`
    (a drive cut short would look like another drive's start). Returns {"rows": (>= labels,
    obs_size + 2) float64 array, the states and their labels, drive after drive;
    "drives": episodes that gave labels; "success": the share of the batch's episodes
    that succeeded (the mixture's success rate, for the log)}.
    """
    if labeller not in LABELLERS:
        raise ValueError(f"unknown labeller {labeller!r}: choose one of {', '.join(LABELLERS)}")
    goal_index = utils.goals[scenario].index(goal)
    rng = np.random.default_rng([*np.ravel(seed).tolist(), 1])  # the mixture's coin flips
    episode_rng = np.random.default_rng([*np.ravel(seed).tolist(), 2])
    drives, successes, episodes = [], 0, 0
    collected = 0
    while collected < labels:
        batch = max(1, math.ceil((labels - collected) / TYPICAL_STEPS))
        seeds = episode_rng.integers(10_000, 2 ** 31 - 1, size=batch)
        expert = make_driver(labeller, scenario, np.full(batch, goal_index), rng, noise=False)
        observed, labelled = [], []

        def mixture(obs):
            label = expert.act(obs)
            action = np.asarray(act(obs), dtype=np.float64)
            observed.append(np.array(obs, dtype=np.float64))
            labelled.append(label)
            if beta > 0:
                action = np.where((rng.random(len(obs)) < beta)[:, None], label, action)
            return action

        result = evaluation.rollout(scenario, goal, mixture, batch, [int(s) for s in seeds])
        states = np.concatenate([np.stack(observed, axis=1), np.stack(labelled, axis=1)], axis=2)
        for i, steps in enumerate(result.steps):  # rows after an episode ended are not its
            if collected < labels:
                drives.append(states[i, :steps])
                collected += steps
        successes += result.successes
        episodes += batch
    return {"rows": np.concatenate(drives), "drives": len(drives), "success": successes / episodes}


class ScriptExit(RuntimeError):
    """A train script run by `run_train_script` stopped with an error or on request; `code`,
    its exit code, and `output`, what it printed (its error line last)."""

    def __init__(self, code: int, output: str):
        super().__init__(f"exit {code}: {output.strip().splitlines()[-1] if output.strip() else ''}")
        self.code, self.output = code, output


def run_train_script(script: str, argv: list) -> str:
    """Run a train script's `main(argv)` (train_il.py, ...) in this process and return what
    it printed (stdout and stderr together).

    In-process saves TensorFlow's import, seconds for every run; Keras's global state is
    reset after each run, so runs do not pile up layers. A UserError or Stopped (130 / 143 after
    Ctrl-C / SIGTERM, the policy then saved after the current epoch) is a ScriptExit whose
    output ends with the line the script would print, as is an argparse error.
    """
    import contextlib
    import io
    import os
    import runpy

    main = runpy.run_path(script)["main"]
    output = io.StringIO()
    try:
        with contextlib.redirect_stdout(output), contextlib.redirect_stderr(output):
            main([str(arg) for arg in argv])
    except (UserError, Stopped) as err:
        output.write(error_line(err, os.path.basename(script)) + "\n")
        raise ScriptExit(err.code, output.getvalue()) from None
    except SystemExit as exit_:  # argparse's usage errors print their lines and exit
        raise ScriptExit(exit_.code, output.getvalue()) from None
    finally:
        import keras

        keras.backend.clear_session()
    return output.getvalue()
