"""The machinery the three training scripts share, and the policy files' contract.

A train script (`train_il.py`, `train_ildist.py`, `train_coil.py`) reads its arguments with
`parse_args`, seeds everything with `seed_everything`, builds its network and its loss,
and hands them to `fit`, which runs the compiled training loop, logs every epoch and saves
the policy. The evaluation and intent-inference scripts use `policy_path` and `load_policy`; the
NumPy twin of `gaussian_nll` is `utils.gaussian_log_density`.

Policy files are `<policy_dir>/<scenario>_<goal>_<kind>.keras` (CoIL: goal "all"), with the
training log `<same name>.csv` beside them. A policy file holds the network *and* the
state of its Adam optimizer, so `--restore` continues a run exactly.

TensorFlow is imported lazily, inside the functions that need it: a mistyped argument is
reported at once instead of after the seconds TensorFlow takes to import. The networks are
built from Keras layers and `keras.ops` alone, so a policy file loads in any process with
plain `keras.models.load_model`; there are no custom layers to register.
"""
from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import threading
import time

import numpy as np

import utils
from carlo.files import write_atomically
from carlo.scenarios import SCENARIOS
from carlo.scenarios.circularroad import CircularroadScenario
from carlo.scenarios.intersection import RIGHT_LANE_X, IntersectionScenario

# TensorFlow's C++ start-up chatter (oneDNN notes, a CUDA probe that "fails" on a machine
# without a GPU) is noise for a student; Python errors still show.
os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")

POLICY_KINDS = ("IL", "ILDIST", "CoIL")
TRAIN_SCRIPTS = {"IL": "train_il.py", "ILDIST": "train_ildist.py", "CoIL": "train_coil.py",
                 "DAgger": "train_dagger.py"}
# Policies that another script trains with the network of one of the three kinds: kind ->
# the network's kind (their files are <scenario>_<goal>_<kind>.keras all the same).
DERIVED_KINDS = {"DAgger": "IL"}

# Action ranges from the simulator's clipping (spec section 3): steering [-0.5, 0.5],
# throttle [-2.0, 1.5]. Losses divide each action error by its range so that the two
# dimensions count alike although throttle spans 3.5 times as much as steering.
STEERING_RANGE = 1.0
THROTTLE_RANGE = 3.5


def action_scale():
    """[1 / STEERING_RANGE, 1 / THROTTLE_RANGE], the weights of the range-weighted squared
    error of train_il.py and train_coil.py, as a float32 constant made outside the compiled
    training step (which then captures it rather than folding it into its graph: the graph
    the shipped policies were trained with, so that retraining repeats them bit for bit)."""
    import tensorflow as tf

    with tf.init_scope():
        return tf.constant([1.0 / STEERING_RANGE, 1.0 / THROTTLE_RANGE])

# Entries of each observation that are angles (spec sections 4-6; each scenario's
# angle_observations): they wrap at 2 pi (a right turn ends at heading 0 = 2 pi, the ring's
# angle goes all the way round), so the networks see them as (cos, sin) pairs, which are
# continuous.
ANGLE_COLUMNS = {name: tuple(cls.column(angle) for angle in cls.angle_observations)
                 for name, cls in SCENARIOS.items()}
# Angle differences the networks also see as (cos, sin). The ring road looks the same all
# the way round, so what the driver reacts to is the heading relative to the car's angle
# about the centre. From the separate (cos, sin) pairs a small network learns it only
# roughly, and its smoothed copy of the bang-bang driver then settles 0.5 m inside the
# outer lane's tolerance; given the difference it holds the lane like the expert.
RELATIVE_ANGLES = {"intersection": (), "lanechange": (),
                   "circularroad": ((CircularroadScenario.column("heading"),
                                     CircularroadScenario.column("angle")),)}
# Positions the networks see relative to the road, in place of the raw columns: what a
# driver reacts to is where the car is in its lane and how far the crossing is, not where
# the map happens to put them. The intersection's x becomes the offset from the lane's
# centre and y the distance past the crossing (y - intersection_y); the crossing's own
# height then says nothing more and is dropped. A network given raw y and iy must learn
# their difference from the data, and on a person's drives it learns it only roughly.
_X, _Y, _IY = (IntersectionScenario.column(name) for name in ("x", "y", "intersection_y"))
RELATIVE_POSITIONS = {
    "intersection": {"offset": (_X, RIGHT_LANE_X), "difference": (_Y, _IY), "replaced": (_X, _Y, _IY)},
}


CHECKPOINT_SECONDS = 60.0  # a long run saves its policy (atomically) at least this often


class TrainingError(ValueError):
    """A policy file that cannot be used (unreadable, foreign); a ValueError, so callers that
    report bad input without a traceback catch it too."""


# ---- policy files ----------------------------------------------------------------------
def policy_name(scenario: str, goal: str, kind: str) -> str:
    if kind not in TRAIN_SCRIPTS:
        raise ValueError(f"unknown policy kind {kind!r}: choose one of {', '.join(TRAIN_SCRIPTS)}")
    return f"{scenario}_{'all' if kind == 'CoIL' else goal}_{kind}"


def policy_path(policy_dir: str, scenario: str, goal: str, kind: str) -> str:
    """`<policy_dir>/<scenario>_<goal>_<kind>.keras`; CoIL policies are `<scenario>_all_CoIL`."""
    return os.path.join(policy_dir, policy_name(scenario, goal, kind) + ".keras")


def log_path(policy_file: str) -> str:
    """The training log beside a policy file: the same name with `.csv`."""
    return os.path.splitext(policy_file)[0] + ".csv"


def train_command(scenario: str, goal: str, kind: str, policy_dir: str = "policies") -> str:
    """The command line that trains the policy file of (scenario, goal, kind)."""
    command = f"python {TRAIN_SCRIPTS[kind]} --scenario {scenario}"
    if kind != "CoIL":
        command += f" --goal {goal}"
    if policy_dir != "policies":
        command += f" --policy-dir {policy_dir}"
    return command


def load_policy(path: str):
    """The Keras model saved at `path` (optimizer state left out).

    A missing file is a FileNotFoundError that names the command which trains it.
    """
    if not os.path.exists(path):
        raise FileNotFoundError(f"no trained policy at {path}: {_train_hint(path)}")
    import keras

    try:
        return keras.models.load_model(path, compile=False)
    except Exception as err:  # a truncated or foreign file: say which and what to do
        raise TrainingError(f"cannot read the policy file {path} ({type(err).__name__}: {err}); "
                            f"{_train_hint(path)}") from err


def _train_hint(path: str) -> str:
    """'train it with `python train_x.py ...`', recovered from a policy file's name."""
    name = os.path.splitext(os.path.basename(path))[0]
    parts = name.split("_")
    if len(parts) == 3 and parts[2] in TRAIN_SCRIPTS and parts[0] in utils.goals:
        return f"train it with `{train_command(parts[0], parts[1], parts[2], os.path.dirname(path) or '.')}`"
    return "train it with train_il.py, train_ildist.py or train_coil.py"


# ---- the bivariate Gaussian, closed form -----------------------------------------------
def gaussian_nll(y, mean, cov):
    """Per-sample negative log-density of the 2-D Gaussian N(mean, cov) at y, in TensorFlow
    (the loss of train_ildist.py; `utils.gaussian_log_density` is the NumPy log-density).

    y, mean: (N, 2); cov: (N, 2, 2), positive definite. Closed form of the 2x2 case:
        -log N(y | mu, S) = 0.5 * (d^T S^-1 d + log det S) + log(2 pi),  d = y - mu,
        det S = S11 S22 - S12 S21,  d^T S^-1 d = (S22 d1^2 - (S12 + S21) d1 d2 + S11 d2^2) / det S.
    """
    import tensorflow as tf

    d1, d2 = y[:, 0] - mean[:, 0], y[:, 1] - mean[:, 1]
    s11, s12, s21, s22 = cov[:, 0, 0], cov[:, 0, 1], cov[:, 1, 0], cov[:, 1, 1]
    det = s11 * s22 - s12 * s21
    quadratic = (s22 * d1 * d1 - (s12 + s21) * d1 * d2 + s11 * d2 * d2) / det
    return 0.5 * (quadratic + tf.math.log(det)) + math.log(2.0 * math.pi)


# ---- arguments and seeding ---------------------------------------------------------------
def parse_args(kind: str, description: str, epochs: int, lr: float, lr_half_life: float,
               argv=None, intersection: dict | None = None,
               min_std: float | None = None) -> argparse.Namespace:
    """The course's command line for a train script of `kind`, plus --seed, --data-dir and
    --policy-dir. An unknown scenario or goal is an argparse error listing the choices.
    `intersection` may give other defaults of "epochs", "lr_half_life" and "min_std" there
    (a person's drives). A Gaussian policy's script gives `min_std`, the default of its
    --min-std (the floor of the predicted standard deviations)."""
    from hri import demonstrations

    intersection = intersection or {}
    defaults = {"epochs": epochs, "lr_half_life": lr_half_life}
    if min_std is not None:
        defaults["min_std"] = min_std
    there = {name: f"; {intersection[name]:g} in the intersection" if name in intersection else ""
             for name in defaults}

    parser = argparse.ArgumentParser(description=description.strip().splitlines()[0])
    parser.add_argument("--scenario", required=True, choices=utils.scenario_names,
                        help="the driving scenario")
    if kind != "CoIL":
        parser.add_argument("--goal", required=True,
                            help="the goal to imitate: " + "; ".join(
                                f"{s}: {', '.join(g + ['all'])}" for s, g in utils.goals.items()))
    parser.add_argument("--epochs", type=int, default=None,
                        help=f"epochs to train, passes over the data (default {epochs}{there['epochs']})")
    parser.add_argument("--lr", type=float, default=lr, help=f"Adam's learning rate (default {lr})")
    parser.add_argument("--restore", action="store_true",
                        help="continue training the saved policy, with its optimizer state; "
                             "the epoch count and the shuffling continue (keep the same --seed)")
    parser.add_argument("--seed", type=int, default=0,
                        help="seed of the initial weights, the shuffling and the recovery "
                             "examples (default 0)")
    parser.add_argument("--lr-half-life", type=float, default=None,
                        help="epochs over which Adam's learning rate halves, counted from the "
                             f"policy's first epoch (default {lr_half_life:g}{there['lr_half_life']}; a "
                             "large number keeps it constant)")
    if min_std is not None:
        parser.add_argument("--min-std", type=float, default=None,
                            help="the smallest standard deviation the Gaussian may predict, in "
                                 f"both action dimensions (default {min_std:g}{there['min_std']}; "
                                 "--restore keeps the saved policy's)")
    parser.add_argument("--data-dir", default="data", help="folder of the demonstrations (default data)")
    parser.add_argument("--policy-dir", default="policies",
                        help="folder the policy and its training log go to (default policies)")
    parser.add_argument("--drives", type=int, default=None,
                        help="learn from the first N drives of each goal's file only "
                             "(intersection, whose files can be split into drives; default all)")
    parser.add_argument("--without", nargs="+", default=(), metavar="PART",
                        choices=demonstrations.PARTS,
                        help="for ablations, intersection only: leave parts of the recipe out "
                             f"(demonstrations.learnable_drives: {', '.join(demonstrations.PARTS)})")
    args = parser.parse_args(argv)
    for name, default in defaults.items():
        if getattr(args, name) is None:
            setattr(args, name, intersection.get(name, default) if args.scenario == "intersection"
                    else default)
    if args.without and args.scenario != "intersection":
        parser.error(f"argument --without: the recipe is the intersection's, not {args.scenario}'s")
    if kind == "CoIL":
        args.goal = "all"
    else:
        utils.check_goal_argument(parser, args.scenario, args.goal)
    policy_file = policy_path(args.policy_dir, args.scenario, args.goal, kind)
    if args.restore and not os.path.exists(policy_file):
        parser.error(f"--restore: no saved policy at {policy_file} to continue; train it first "
                     f"without --restore: `{train_command(args.scenario, args.goal, kind, args.policy_dir)}`")
    if args.epochs < 1:
        parser.error(f"argument --epochs: must be at least 1, got {args.epochs}")
    if not (math.isfinite(args.lr) and args.lr > 0):
        parser.error(f"argument --lr: must be a positive number, got {args.lr}")
    if args.drives is not None and args.drives < 1:
        parser.error(f"argument --drives: must be at least 1, got {args.drives}")
    if args.drives is not None and args.scenario != "intersection":
        parser.error(f"argument --drives: only the intersection's files can be split into "
                     f"drives, not {args.scenario}'s")
    if not args.lr_half_life > 0:
        parser.error(f"argument --lr-half-life: must be a positive number, got {args.lr_half_life}")
    if min_std is not None and not (math.isfinite(args.min_std) and args.min_std > 0):
        parser.error(f"argument --min-std: must be a positive number, got {args.min_std}")
    args.kind = kind
    args.policy_file = policy_file
    return args


def seed_everything(seed: int):
    """Seed Python, NumPy and TensorFlow and make TensorFlow's ops deterministic, so one
    seed gives one set of weights (and N + N restored epochs equal 2N)."""
    import keras
    import tensorflow as tf

    keras.utils.set_random_seed(seed)
    tf.config.experimental.enable_op_determinism()


def load_demonstrations(args) -> dict:
    """The demonstrations for the script's arguments (`utils.load_data`), a missing or bad
    file being a clear exit. In the intersection, whose demonstrations are a person's
    drives at the keyboard, each goal's drives first go through
    `demonstrations.learnable_drives` (what fixes stopping and drifting); it says what it
    did in one line per file."""
    from hri import demonstrations

    names = utils.goals[args.scenario] if args.goal == "all" else [args.goal]
    parts = []
    for index, name in enumerate(names):
        try:
            part = utils.load_data(args.scenario, name, args.data_dir)
            if getattr(args, "drives", None):
                part = first_drives(args.scenario, part, args.drives,
                                    utils.data_path(args.scenario, name, args.data_dir))
        except (FileNotFoundError, ValueError) as err:
            fail(str(err))
        if args.scenario == "intersection":
            rng = np.random.default_rng([args.seed, index])
            part, note = demonstrations.learnable_drives(part["x_train"], part["y_train"], name,
                                                         rng, getattr(args, "without", ()))
            print(f"{utils.data_path(args.scenario, name, args.data_dir)}: {note}")
        parts.append(part)
    data = {key: np.concatenate([part[key] for part in parts]) for key in ("x_train", "y_train")}
    if args.goal == "all":
        data["u_train"] = np.concatenate([np.full(len(part["y_train"]), g, dtype=np.int32)
                                          for g, part in enumerate(parts)])
    return data


def first_drives(scenario: str, part: dict, drives: int, path: str) -> dict:
    """The first `drives` drives (utils.split_drives) of one file's {"x_train", "y_train"};
    a ValueError naming the file if it holds fewer."""
    rows = np.concatenate([part["x_train"], part["y_train"]], axis=1)
    found = utils.split_drives(scenario, rows)
    if len(found) < drives:
        raise ValueError(f"--drives {drives}: {path} holds only {len(found)} drives")
    kept = np.concatenate(found[:drives])
    n_obs = part["x_train"].shape[1]
    return {"x_train": kept[:, :n_obs], "y_train": kept[:, n_obs:]}


def fail(message: str, code: int = 2):
    """Print `<script>: error: message` and exit: for errors the user can fix."""
    print(f"{os.path.basename(sys.argv[0])}: error: {message}", file=sys.stderr)
    sys.exit(code)


# ---- what the networks share ----------------------------------------------------------
def observation_features(obs, scenario: str, x_train: np.ndarray):
    """The normalized features of raw observations `obs` (a keras.Input), inside the model.

    Angle entries become (cos, sin); then a keras Normalization layer, adapted on the
    training observations, scales every feature to zero mean and unit variance. A saved
    policy therefore takes raw observations.
    """
    import keras

    normalize = keras.layers.Normalization(name="normalize")
    normalize.adapt(_angle_features(keras.ops.convert_to_tensor(x_train), scenario))
    return normalize(_angle_features(obs, scenario))


def _angle_features(obs, scenario: str):
    from keras import ops

    columns = []
    relative = RELATIVE_POSITIONS.get(scenario)
    if relative:
        k, origin = relative["offset"]
        a, b = relative["difference"]
        columns += [obs[:, k:k + 1] - origin, obs[:, a:a + 1] - obs[:, b:b + 1]]
    for k in range(obs.shape[-1]):
        if relative and k in relative["replaced"]:
            continue
        column = obs[:, k:k + 1]
        columns += [ops.cos(column), ops.sin(column)] if k in ANGLE_COLUMNS[scenario] else [column]
    for a, b in RELATIVE_ANGLES[scenario]:
        difference = obs[:, a:a + 1] - obs[:, b:b + 1]
        columns += [ops.cos(difference), ops.sin(difference)]
    return ops.concatenate(columns, axis=1)


# ---- the fit loop --------------------------------------------------------------------
def fit(model, loss_fn, inputs, targets, args, batch_size: int):
    """Train `model` on `loss_fn(targets, model(inputs))` with Adam, then save it.

    inputs: an array or a list of arrays of N rows; targets: (N, 2). Each epoch shuffles
    the rows with a generator seeded by (seed, epoch) and runs one compiled tf.function
    over all its batches. The learning rate is `args.lr` halved every `args.lr_half_life`
    epochs (the log records both, as `lr` and `lr_half_life`). The policy and its log are
    saved atomically at the end, every CHECKPOINT_SECONDS, and when Ctrl-C or SIGTERM stops
    training; a NaN or infinite loss stops it with an error and saves nothing.
    With `args.restore` the saved weights and optimizer state are loaded first and the
    epoch count continues, so N epochs plus N restored epochs equal 2N in one run.
    """
    import keras
    import tensorflow as tf

    inputs = list(inputs) if isinstance(inputs, (list, tuple)) else [inputs]
    num_rows = len(targets)
    if num_rows == 0:
        fail(f"no demonstrations to train on in {args.data_dir}")
    steps_per_epoch = math.ceil(num_rows / batch_size)

    optimizer = keras.optimizers.Adam(learning_rate=args.lr)
    model.compile(optimizer=optimizer)  # so that model.save keeps the optimizer's state
    optimizer.build(model.trainable_variables)
    log_rows, first_epoch, seconds_before = [], 0, 0.0
    if args.restore:
        first_epoch = _restore(model, optimizer, args, steps_per_epoch)
        log_rows = _read_log(args.policy_file, first_epoch)
        seconds_before = float(log_rows[-1]["seconds"]) if log_rows else 0.0
    optimizer.learning_rate.assign(args.lr)  # --restore --lr 1e-4 continues at a lower rate

    data = [tf.constant(array) for array in inputs]
    target = tf.constant(targets)

    @tf.function
    def train_epoch(order):
        """One pass over the data in batches, in the order given; the mean loss."""
        total = tf.constant(0.0)
        for step in tf.range(steps_per_epoch):
            rows = order[step * batch_size:(step + 1) * batch_size]
            batch = [tf.gather(array, rows) for array in data]
            with tf.GradientTape() as tape:
                prediction = model(batch if len(batch) > 1 else batch[0], training=True)
                loss = loss_fn(tf.gather(target, rows), prediction)
            gradients = tape.gradient(loss, model.trainable_variables)
            optimizer.apply_gradients(zip(gradients, model.trainable_variables))
            total += loss * tf.cast(tf.shape(rows)[0], tf.float32)
        return total / num_rows

    last_epoch = first_epoch + args.epochs
    progress = utils.progress_bar(os.path.basename(args.policy_file) + " epoch", last_epoch, first_epoch)
    start = time.perf_counter()
    saved_at = start
    epoch = first_epoch
    with StopOnCtrlC() as ctrl_c:
        while epoch < last_epoch and not ctrl_c.requested:
            order = np.random.default_rng([args.seed, epoch]).permutation(num_rows).astype(np.int32)
            # The rate halves every `lr_half_life` epochs, counted from the first epoch of
            # the policy, so a --restore run continues the same schedule.
            optimizer.learning_rate.assign(args.lr * 0.5 ** (epoch / args.lr_half_life))
            loss = float(train_epoch(tf.constant(order)))
            if not math.isfinite(loss):
                progress.close()
                fail(f"the loss became {loss} in epoch {epoch + 1}: training diverged. The "
                     f"previous policy file, if any, is left as it was. Lower --lr (now "
                     f"{args.lr:g}) or check the data in {args.data_dir}.", code=1)
            epoch += 1
            log_rows.append({"epoch": epoch, "loss": loss, "lr": args.lr,
                             "lr_half_life": args.lr_half_life,
                             "seconds": round(seconds_before + time.perf_counter() - start, 3),
                             "batch_size": batch_size, "seed": args.seed})
            progress.set_postfix_str(f"loss {loss:.5g}", refresh=False)
            progress.update()
            if time.perf_counter() - saved_at >= CHECKPOINT_SECONDS and epoch < last_epoch:
                _save(model, args.policy_file, log_rows)  # even kill -9 loses at most this much
                saved_at = time.perf_counter()
    progress.close()
    if ctrl_c.requested and epoch == first_epoch:
        print("interrupted before the first epoch ended: nothing saved", file=sys.stderr)
        sys.exit(128 + ctrl_c.signum)
    _save(model, args.policy_file, log_rows)
    if ctrl_c.requested:
        print(f"interrupted: saved the policy after epoch {epoch} to {args.policy_file} "
              "(continue with --restore)", file=sys.stderr)
        sys.exit(128 + ctrl_c.signum)  # 130 after Ctrl-C, 143 after SIGTERM, as shells report
    print(f"saved {args.policy_file} after epoch {epoch}: loss {log_rows[-1]['loss']:.5g}, "
          f"{time.perf_counter() - start:.1f} s of training")
    return log_rows


class StopOnCtrlC:
    """Turns the first Ctrl-C (SIGINT) or SIGTERM (what `kill`, `timeout` and schedulers
    send) into a request to stop after the current epoch, so that what is saved is a whole
    epoch's weights with the matching optimizer state. A second one raises
    KeyboardInterrupt at once (nothing more is saved)."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __enter__(self):
        self.requested = False
        self.previous = {}
        if threading.current_thread() is threading.main_thread():
            self.previous = {sig: signal.signal(sig, self._handle) for sig in self.SIGNALS}
        return self

    def _handle(self, signum, frame):
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True
        self.signum = signum
        name = "Ctrl-C" if signum == signal.SIGINT else signal.Signals(signum).name
        print(f"\n{name}: stopping after this epoch and saving (again to quit without saving)",
              file=sys.stderr)

    def __exit__(self, *exc):
        for sig, previous in self.previous.items():
            signal.signal(sig, previous)
        return False


def _restore(model, optimizer, args, steps_per_epoch: int) -> int:
    """Load the saved weights and optimizer state into `model`; the epochs done so far."""
    import keras

    path = args.policy_file
    if not os.path.exists(path):
        fail(f"--restore: no saved policy at {path} to continue; train it first without "
             f"--restore: `{train_command(args.scenario, args.goal, args.kind, args.policy_dir)}`")
    try:
        saved = keras.models.load_model(path)
    except Exception as err:
        fail(f"--restore: cannot read {path} ({type(err).__name__}: {err}); train it again "
             "without --restore")
    mine, theirs = _architecture(model), _architecture(saved)
    if mine != theirs:
        fail(f"--restore: the network saved in {path} does not fit the one this script "
             f"builds.\n  saved:  {theirs}\n  script: {mine}\nTrain without --restore to "
             "start over with the new network.")
    model.set_weights(saved.get_weights())
    saved_optimizer = getattr(saved, "optimizer", None)
    saved_variables = list(saved_optimizer.variables) if saved_optimizer is not None else []
    if [tuple(v.shape) for v in saved_variables] != [tuple(v.shape) for v in optimizer.variables]:
        fail(f"--restore: {path} holds no Adam state for this network (was it saved by "
             f"{TRAIN_SCRIPTS[args.kind]}?); train without --restore")
    for variable, value in zip(optimizer.variables, saved_variables):
        variable.assign(value)
    steps = int(optimizer.iterations.numpy())
    if steps % steps_per_epoch:
        fail(f"--restore: the saved optimizer has taken {steps} steps, not a whole number of "
             f"epochs of {steps_per_epoch} batches: the data in {args.data_dir} changed since "
             "it was saved. Train without --restore.")
    return steps // steps_per_epoch


def _architecture(model) -> list:
    """What must match for saved weights to fit: inputs, outputs, and each layer's kind and
    weight shapes."""
    layers = [f"{type(layer).__name__}{[tuple(w.shape) for w in layer.weights]}"
              for layer in model.layers if layer.weights]
    shapes = lambda tensors: [tuple(t.shape) for t in tensors]  # noqa: E731
    return [f"inputs {shapes(model.inputs)}", f"outputs {shapes(model.outputs)}"] + layers


def _read_log(policy_file: str, epochs_done: int) -> list:
    """The saved log's rows up to `epochs_done`, to continue it (empty if there is none)."""
    path = log_path(policy_file)
    if not os.path.exists(path):
        return []
    import pandas as pd

    try:
        log = pd.read_csv(path)
    except Exception:
        return []
    return log[log["epoch"] <= epochs_done].to_dict("records")


def _save(model, policy_file: str, log_rows: list):
    """Save the policy (with its optimizer state) and its log, each atomically."""
    import pandas as pd

    bad = [w.path for w in model.weights if not np.all(np.isfinite(w.numpy()))]
    if bad:
        fail(f"the weights {', '.join(bad)} are not finite: not saving; the previous policy "
             "file is left as it was. Lower --lr.", code=1)
    write_atomically(policy_file, model.save, ".keras")
    write_atomically(log_path(policy_file),
                     lambda path: pd.DataFrame(log_rows).to_csv(path, index=False), ".csv")
