"""How long evaluation takes (issue 4, item 6): `python test_il.py`'s 100 episodes against
a bare `python -c "import tensorflow"`, and, in one process, what a policy call and a
batched rollout cost.

    python -m bench.bench_evaluation [--scenario intersection --goal left] [--repeats 3]

It times the shipped policy policies/<scenario>_<goal>_IL.keras. Without one it says so
and times a stand-in: a small MLP whose first layer is set by hand to drive straight,
saved in a temporary folder (the episodes then last as long as a good policy's do).
"""
import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

import numpy as np  # noqa: E402


def wall_times(commands, repeats):
    """Median wall time of each command (a list), run from the repository root. The
    commands take turns, so a busy machine slows them alike."""
    times = [[] for _ in commands]
    outputs = [None] * len(commands)
    for _ in range(repeats):
        for k, command in enumerate(commands):
            start = time.perf_counter()
            done = subprocess.run(command, cwd=REPO, capture_output=True, text=True)
            times[k].append(time.perf_counter() - start)
            if done.returncode != 0:
                sys.exit(f"{' '.join(command)} failed:\n{done.stderr}")
            outputs[k] = done.stdout
    return [statistics.median(t) for t in times], outputs


def stand_in_policy(folder):
    """An MLP 5-64-64-2 (ReLU) equal to a straight-driving linear controller: the hidden
    layers pass an affine copy of the input through, so the call costs what a real small
    policy's does."""
    import keras

    obs = keras.Input((5,))
    first, second, out = keras.layers.Dense(64, "relu"), keras.layers.Dense(64, "relu"), keras.layers.Dense(2)
    model = keras.Model(obs, out(second(first(obs))))
    shift = 1000.0  # keeps every hidden unit positive, so ReLU is the identity here
    w1 = np.zeros((5, 64), np.float32)
    w1[np.arange(5), np.arange(5)] = 1.0
    first.set_weights([w1, np.full(64, shift, np.float32)])
    second.set_weights([np.eye(64, dtype=np.float32), np.zeros(64, np.float32)])
    w3 = np.zeros((64, 2), np.float32)
    w3[3, 0], w3[0, 0], w3[2, 1] = -2.0, 0.3, -1 / 8
    b3 = np.array([np.pi - 0.3 * 42.45, 1.5], np.float32) - shift * w3[:5].sum(axis=0)
    out.set_weights([w3, b3])
    path = os.path.join(folder, "intersection_straight_IL.keras")
    model.save(path)
    return path


def per_call_ms(functions, calls=100, rounds=5):
    """Fastest mean time of one call, over rounds in which the functions take turns."""
    best = [np.inf] * len(functions)
    for function in functions:
        function()  # trace, warm up
    for _ in range(rounds):
        for k, function in enumerate(functions):
            start = time.perf_counter()
            for _ in range(calls[k] if isinstance(calls, list) else calls):
                function()
            elapsed = (time.perf_counter() - start) / (calls[k] if isinstance(calls, list) else calls)
            best[k] = min(best[k], elapsed * 1e3)
    return best


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="intersection")
    parser.add_argument("--goal", default="left")
    parser.add_argument("--policy-dir", default="policies")
    parser.add_argument("--repeats", type=int, default=3, help="runs per wall-time figure (median)")
    args = parser.parse_args()

    from hri import policy_files

    temporary = tempfile.TemporaryDirectory()
    scenario, goal = args.scenario, args.goal
    policy_dir = os.path.join(REPO, args.policy_dir)
    policy_file = policy_files.policy_path(policy_dir, scenario, goal, "IL")
    if os.path.exists(policy_file):
        note = f"policy {os.path.relpath(policy_file, REPO)}"
    else:
        print(f"no {os.path.relpath(policy_file, REPO)}: timing a stand-in MLP (5-64-64-2) "
              "that drives intersection straight")
        scenario, goal, policy_dir = "intersection", "straight", temporary.name
        policy_file = stand_in_policy(temporary.name)
        note = "stand-in policy"

    command = [sys.executable, "test_il.py", "--scenario", scenario, "--goal", goal,
               "--policy-dir", policy_dir]
    (import_s, script_s), (_, output) = wall_times(
        [[sys.executable, "-c", "import tensorflow"], command], args.repeats)

    rows = [('python -c "import tensorflow"', import_s, ""),
            (f"python test_il.py --scenario {scenario} --goal {goal}", script_s,
             f"   ({note}; {output.splitlines()[0]})"),
            ("test_il.py beyond the TensorFlow import (target: about 3 s)", script_s - import_s,
             f"   (medians of {args.repeats} runs)")]
    for label, seconds, remark in rows:
        print(f"{label:58s} {seconds:6.2f} s{remark}")

    # In one process: what one policy call on 100 observations costs, four ways.
    from hri import evaluation

    model = policy_files.load_policy(policy_file)
    obs = np.random.default_rng(0).normal(size=(100, 5)).astype(np.float32)
    act = evaluation.il_act(model, scenario)
    ways = {"tf.function, fixed input signature (used)": lambda: act(obs),
            "model(x, training=False), eager": lambda: model(obs, training=False).numpy(),
            "model.predict_on_batch(x)": lambda: model.predict_on_batch(obs),
            "model.predict(x)": lambda: model.predict(obs, verbose=0)}
    best = per_call_ms(list(ways.values()), calls=[100, 100, 100, 5])
    print("one policy call on 100 observations (fastest of 5 interleaved rounds):")
    for name, milliseconds in zip(ways, best):
        print(f"  {name:56s} {milliseconds:8.3f} ms")
    for episodes in (100, 1000):
        start = time.perf_counter()
        result = evaluation.rollout(scenario, goal, act, episodes, seed=0)
        seconds = time.perf_counter() - start
        print(f"rollout of {episodes:4d} episodes in lockstep: {seconds:5.2f} s "
              f"({result.steps.max()} steps, {seconds / result.steps.max() * 1e3:.2f} ms a step; "
              f"Success Rate = {round(result.success_rate, 4)})")
    temporary.cleanup()


if __name__ == "__main__":
    main()
