"""The training loop the three train scripts share: `fit` runs a script's own `train_step`
on its network and loss in compiled epochs, logs every epoch and saves the policy.

A train script reads its arguments (`train_args.parse_args`) and its data
(`training_data.load_demonstrations`), seeds everything with `seed_everything`, builds its
network and hands it to `fit` with its `loss_fn` and its `train_step` (one GradientTape
step). `fit` keeps the rest: the shuffling, the learning rate's schedule, the log,
checkpoints, Ctrl-C and SIGTERM, atomic saves. It raises `UserError` (no data, a diverged
run, a policy that cannot be restored) and `Stopped` (Ctrl-C or SIGTERM, after saving) for
the script to report.

TensorFlow is imported lazily, inside the functions that need it: a mistyped argument is
reported at once instead of after the seconds TensorFlow takes to import.
"""
from __future__ import annotations

import math
import os
import signal
import sys
import threading
import time

import numpy as np

import utils
from carlo.files import remove_partial_files, write_atomically
from hri.errors import Stopped, UserError
from hri.policy_files import (TRAIN_SCRIPTS, TrainingError, load_policy, log_path, train_command,
                              written_line)

# TensorFlow's C++ start-up chatter (oneDNN notes, a CUDA probe that "fails" on a machine
# without a GPU) is noise for a student; Python errors still show.
os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")

CHECKPOINT_SECONDS = 60.0  # a long run saves its policy (atomically) at least this often


def seed_everything(seed: int):
    """Seed Python, NumPy and TensorFlow and make TensorFlow's ops deterministic, so one
    seed gives one set of weights (and N + N restored epochs equal 2N)."""
    import keras
    import tensorflow as tf

    keras.utils.set_random_seed(seed)
    tf.config.experimental.enable_op_determinism()


def fit(model, loss_fn, train_step, inputs, targets, args, batch_size: int) -> list[dict]:
    """Train `model` with Adam, one `train_step(model, optimizer, loss_fn, inputs, targets)`
    per batch (the script's GradientTape step: it computes the loss, applies the gradients
    and returns the loss), then save it; the log's rows.

    inputs: an array or a list of arrays of N rows (a list reaches the step as a list of
    batches, a single array as one batch); targets: (N, 2). Each epoch shuffles the rows
    with a generator seeded by (seed, epoch) and runs one compiled tf.function over all its
    batches, the step inside it. The learning rate is `args.lr` halved every
    `args.lr_half_life` epochs (the log records both, as `lr` and `lr_half_life`). The
    policy and its log are saved atomically at the end, every CHECKPOINT_SECONDS, and when
    Ctrl-C or SIGTERM stops training, which then raises Stopped (code 130 or 143; a second
    one ends the process at once, saving nothing: StopOnCtrlC); a NaN or
    infinite loss raises a UserError (code 1) and saves nothing. With `args.restore` the
    saved weights and optimizer state are loaded first and the epoch count continues, so N
    epochs plus N restored epochs equal 2N in one run. The last line printed says whether
    the file is new or replaced one (policy_files.written_line).
    """
    import keras
    import tensorflow as tf

    inputs = list(inputs) if isinstance(inputs, (list, tuple)) else [inputs]
    existed = os.path.exists(args.policy_file)  # before a checkpoint writes it
    num_rows = len(targets)
    if num_rows == 0:
        raise UserError(f"no demonstrations to train on in {args.data_dir}")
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
            loss = train_step(model, optimizer, loss_fn, batch if len(batch) > 1 else batch[0],
                              tf.gather(target, rows))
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
            try:
                loss = float(train_epoch(tf.constant(order)))
            except BaseException:  # e.g. a part of the starter not yet written, in the first epoch
                progress.close()  # so that the error's line starts a line of its own
                raise
            if not math.isfinite(loss):
                progress.close()
                raise UserError(f"the loss became {loss} in epoch {epoch + 1}: training diverged. "
                                f"The previous policy file, if any, is left as it was. Lower --lr "
                                f"(now {args.lr:g}) or check the data in {args.data_dir}.", code=1)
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
            raise Stopped("interrupted before the first epoch ended: nothing saved",
                          128 + ctrl_c.signum)
        _save(model, args.policy_file, log_rows)  # under StopOnCtrlC: a second Ctrl-C quits it
    if ctrl_c.requested:
        # 130 after Ctrl-C, 143 after SIGTERM, as shells report
        raise Stopped(f"interrupted: saved the policy after epoch {epoch} to {args.policy_file} "
                      "(continue with --restore)", 128 + ctrl_c.signum)
    print(f"saved {args.policy_file} after epoch {epoch}: loss {log_rows[-1]['loss']:.5g}, "
          f"{time.perf_counter() - start:.1f} s of training")
    print(written_line(args.policy_file, existed, args.restore))
    return log_rows


class StopOnCtrlC:
    """Turns the first Ctrl-C (SIGINT) or SIGTERM (what `kill`, `timeout` and schedulers
    send) into a request to stop after the current epoch, so that what is saved is a whole
    epoch's weights with the matching optimizer state. A second one ends the process at
    once with 128 + its number, saving nothing, whenever it comes: while TensorFlow runs an
    epoch or a save writes, too.

    Python runs a signal's handler only once the main thread is back in Python (after the
    epoch), and two signals that arrive meanwhile reach it as one. So the signals are also
    counted as they arrive, by a thread that reads the bytes the interpreter writes for
    each one to its wakeup file descriptor (signal.set_wakeup_fd)."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __enter__(self):
        self.requested = False
        self.signum = None
        self.previous = {}
        self._watcher = None
        if threading.current_thread() is threading.main_thread():
            self._read_end, self._write_end = os.pipe()
            os.set_blocking(self._write_end, False)  # as set_wakeup_fd requires
            self.previous = {sig: signal.signal(sig, self._handle) for sig in self.SIGNALS}
            self._previous_wakeup = signal.set_wakeup_fd(self._write_end, warn_on_full_buffer=False)
            self._watcher = threading.Thread(target=self._watch, name="StopOnCtrlC", daemon=True)
            self._watcher.start()
        return self

    def _handle(self, signum, frame):
        # In the main thread, before the loop looks at `requested` again: a signal the
        # process sends itself stops it after this very epoch. The watcher says the rest.
        if not self.requested:
            self.requested, self.signum = True, signum

    def _watch(self):
        count = 0
        while True:
            received = os.read(self._read_end, 64)
            for signum in received:
                if signum == 0:  # __exit__'s word to end
                    return
                if signum not in self.SIGNALS:
                    continue
                count += 1
                name = "Ctrl-C" if signum == signal.SIGINT else signal.Signals(signum).name
                if count == 1:
                    self.requested, self.signum = True, self.signum or signum
                    print(f"\n{name}: stopping after this epoch and saving (again to quit "
                          "without saving)", file=sys.stderr, flush=True)
                else:
                    self._quit(name, signum)

    @staticmethod
    def _quit(name: str, signum: int):
        """End the process now, the main thread wherever it is (inside TensorFlow, say)."""
        remove_partial_files()
        print(f"\n{name} again: quitting without saving", file=sys.stderr, flush=True)
        sys.stdout.flush()
        os._exit(128 + signum)

    def __exit__(self, *exc):
        for sig, previous in self.previous.items():
            signal.signal(sig, previous)
        if self._watcher is not None:
            signal.set_wakeup_fd(self._previous_wakeup)
            os.write(self._write_end, b"\0")
            self._watcher.join()
            os.close(self._read_end)
            os.close(self._write_end)
        return False


def _restore(model, optimizer, args, steps_per_epoch: int) -> int:
    """Load the saved weights and optimizer state into `model`; the epochs done so far."""
    path = args.policy_file
    if not os.path.exists(path):
        raise UserError(f"--restore: no saved policy at {path} to continue; train it first "
                        f"without --restore: "
                        f"`{train_command(args.scenario, args.goal, args.kind, args.policy_dir)}`")
    try:
        saved = load_policy(path, with_optimizer=True)
    except TrainingError as err:  # it says what the file is and the command that remakes it
        raise UserError(f"--restore: {err}") from err
    mine, theirs = _architecture(model), _architecture(saved)
    if mine != theirs:
        raise UserError(f"--restore: the network saved in {path} does not fit the one this "
                        f"script builds.\n  saved:  {theirs}\n  script: {mine}\nTrain without "
                        "--restore to start over with the new network.")
    model.set_weights(saved.get_weights())
    saved_optimizer = getattr(saved, "optimizer", None)
    saved_variables = list(saved_optimizer.variables) if saved_optimizer is not None else []
    if [tuple(v.shape) for v in saved_variables] != [tuple(v.shape) for v in optimizer.variables]:
        raise UserError(f"--restore: {path} holds no Adam state for this network (was it saved "
                        f"by {TRAIN_SCRIPTS[args.kind]}?); train without --restore")
    for variable, value in zip(optimizer.variables, saved_variables):
        variable.assign(value)
    steps = int(optimizer.iterations.numpy())
    if steps % steps_per_epoch:
        raise UserError(f"--restore: the saved optimizer has taken {steps} steps, not a whole "
                        f"number of epochs of {steps_per_epoch} batches: the data in "
                        f"{args.data_dir} changed since it was saved. Train without --restore.")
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
        raise UserError(f"the weights {', '.join(bad)} are not finite: not saving; the previous "
                        "policy file is left as it was. Lower --lr.", code=1)
    write_atomically(policy_file, model.save, ".keras")
    write_atomically(log_path(policy_file),
                     lambda path: pd.DataFrame(log_rows).to_csv(path, index=False), ".csv")
