"""What the three train scripts' loops share: `Training` holds what runs around a script's
own loop (Adam, --restore, the learning rate's schedule, the log, checkpoints, Ctrl-C and
SIGTERM, atomic saves), and compiles the script's `train_step` into one tf.function per
epoch.

A train script reads its arguments (`train_args.parse_args`) and its data
(`training_data.load` and the recipe's steps), seeds everything with `seed_everything`,
builds its network and writes its loop in a few lines (`Training` shows them): each epoch
the compiled pass over the shuffled batches, then the log. It reports what `Training`
raises: `UserError` (no data, a diverged run, a policy that cannot be restored) and
`Stopped` (Ctrl-C or SIGTERM, after saving).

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
from hri.train_args import MAX_EPOCHS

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


class Training:
    """What a train script's loop runs in: Adam, --restore, the learning rate's schedule,
    the log, checkpoints, Ctrl-C and SIGTERM, atomic saves. The script's loop is

        with fitting.Training(model, inputs, targets, args, batch_size) as training:
            train_epoch = training.compiled_epoch(train_step, loss_fn)
            for epoch in training.epochs():
                loss = train_epoch(training.shuffled(epoch))
                training.log(epoch, loss)

    and leaving the block saves the policy (`save`), unless an error left it.

    inputs: an array or a list of arrays of N rows (a list reaches the step as a list of
    batches, a single array as one batch); targets: (N, 2). With `args.restore` the saved
    weights and optimizer state are loaded on entering, and the epochs continue from the
    saved policy's, so N epochs plus N restored epochs equal 2N in one run. Inside the
    block the first Ctrl-C or SIGTERM ends `epochs()` after the epoch under way (StopOnCtrlC;
    a second one ends the process at once, saving nothing). Raises UserError (no data or a
    policy that cannot be restored, code 2; a NaN or infinite loss, code 1, nothing saved)
    and, on leaving the block after Ctrl-C or SIGTERM, Stopped (code 130 or 143) for the
    script to report. `log_rows` holds the log's rows.
    """

    def __init__(self, model, inputs, targets, args, batch_size: int):
        self.model, self.args, self.batch_size = model, args, batch_size
        self.inputs = list(inputs) if isinstance(inputs, (list, tuple)) else [inputs]
        self.targets = targets
        self.rows = len(targets)

    def __enter__(self):
        import keras

        args = self.args
        self.existed = os.path.exists(args.policy_file)  # before a checkpoint writes it
        if self.rows == 0:
            raise UserError(f"no demonstrations to train on in {args.data_dir}")
        self.steps_per_epoch = math.ceil(self.rows / self.batch_size)
        self.optimizer = keras.optimizers.Adam(learning_rate=args.lr)
        self.model.compile(optimizer=self.optimizer)  # so that model.save keeps the optimizer's state
        self.optimizer.build(self.model.trainable_variables)
        self.log_rows, self.first_epoch, self.seconds_before = [], 0, 0.0
        if args.restore:
            self.first_epoch = _restore(self.model, self.optimizer, args, self.steps_per_epoch)
            self.log_rows = _read_log(args.policy_file, self.first_epoch)
            self.seconds_before = float(self.log_rows[-1]["seconds"]) if self.log_rows else 0.0
        self.optimizer.learning_rate.assign(args.lr)  # --restore --lr 1e-4 continues at a lower rate
        self.drive_check = None
        if getattr(args, "drive_check", False):
            from hri.evaluation import DrivingCheck

            check = DrivingCheck(self.model, args.kind, args.scenario, args.goal)
            self.drive_check = check if check.bars else None
        self.last_epoch = self.first_epoch + (max(args.epochs, MAX_EPOCHS) if self.drive_check
                                              else args.epochs)
        self.epochs_done = self.first_epoch
        self.progress = utils.progress_bar(os.path.basename(args.policy_file) + " epoch",
                                           self.last_epoch, self.first_epoch)
        self.ctrl_c = StopOnCtrlC().__enter__()
        self.start = self.saved_at = time.perf_counter()
        return self

    def __exit__(self, error_type, error, traceback):
        try:
            if error_type is None:
                self.save()
        finally:
            self.progress.close()  # so that an error's line starts a line of its own
            self.ctrl_c.__exit__(error_type, error, traceback)
        return False

    def compiled_epoch(self, train_step, loss_fn):
        """A tf.function of one epoch: given the rows' order, it runs
        `train_step(model, optimizer, loss_fn, inputs, targets)` (the script's GradientTape
        step: it computes the loss, applies the gradients and returns the loss) on each
        batch of `batch_size` rows in that order, and returns the epoch's mean loss."""
        import tensorflow as tf

        model, optimizer, batch_size = self.model, self.optimizer, self.batch_size
        steps_per_epoch, num_rows = self.steps_per_epoch, self.rows
        data = [tf.constant(array) for array in self.inputs]
        target = tf.constant(self.targets)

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

        return train_epoch

    def epochs(self):
        """The epochs to run, counted from 0 (from the saved policy's with --restore), until
        --epochs more are done or Ctrl-C or SIGTERM asks to stop. Each runs at `args.lr`
        halved every `args.lr_half_life` epochs, counted from the policy's first epoch, so
        a --restore run continues the same schedule.

        Without --epochs (`args.drive_check`), the default's epochs (counted from the first
        epoch of this run, so --restore first trains them as it always did) end with the
        driving check (evaluation.DrivingCheck: the policy drives its validation episodes at
        its bar). A policy that passes is done, so a network that learns as fast as the
        solution's trains its default epochs and no more. One that does not yet drive goes
        on at `args.lr`, without halving (the course's way), and is checked again every
        half of the default's epochs, until it passes or MAX_EPOCHS (the course's 1000)
        are done: a network that reads its observations raw learns slower, and trains longer."""
        self.start = self.saved_at = time.perf_counter()
        epoch = self.first_epoch
        while epoch < self.last_epoch and not self.ctrl_c.requested:
            self.optimizer.learning_rate.assign(self.rate(epoch))
            yield epoch
            epoch += 1
            # after Ctrl-C the epochs done are saved at once, without a check first
            if (self.drive_check is not None and self.epochs_done == epoch
                    and not self.ctrl_c.requested and self._check_due(epoch)):
                if self._drives(epoch):
                    break

    def rate(self, epoch: int) -> float:
        """Adam's learning rate in `epoch` (see `epochs`)."""
        args = self.args
        if self.drive_check is not None and epoch >= self.first_epoch + args.epochs:
            return args.lr
        return args.lr * 0.5 ** (epoch / args.lr_half_life)

    def _check_due(self, epochs_done: int) -> bool:
        """Whether the driving check runs after `epochs_done` epochs: at the default's end,
        every half of its epochs after it, and at the last epoch."""
        default = self.first_epoch + self.args.epochs
        return (epochs_done == self.last_epoch
                or (epochs_done >= default and (epochs_done - default) % self.check_every == 0))

    @property
    def check_every(self) -> int:
        """Epochs between driving checks after the first: half of the default's."""
        return max(1, self.args.epochs // 2)

    def _drives(self, epochs_done: int) -> bool:
        """Run the driving check on the weights after `epochs_done` epochs, log its lowest
        success rate and say what it decided; whether the policy passed."""
        from tqdm import tqdm

        passed, lowest, line = self.drive_check()
        self.log_rows[-1]["validation"] = lowest
        if passed:
            verdict = "it drives: done"
        elif epochs_done < self.last_epoch:
            verdict = (f"training on at lr {self.rate(epochs_done):g}, checked every "
                       f"{self.check_every} epochs, at most to epoch {self.last_epoch}")
        else:
            verdict = (f"below the bar after {epochs_done} epochs (the most the check trains): "
                       "saved as it is; look at the network, the loss and --lr")
        tqdm.write(f"epoch {epochs_done}, the driving check: {line}; {verdict}")
        return passed

    def shuffled(self, epoch: int):
        """The rows' order in `epoch`: a permutation drawn from a generator seeded by
        (seed, epoch), so a --restore run shuffles as the uninterrupted one would."""
        import tensorflow as tf

        order = np.random.default_rng([self.args.seed, epoch]).permutation(self.rows)
        return tf.constant(order.astype(np.int32))

    def log(self, epoch: int, loss):
        """Record `epoch`'s mean loss: a row of the log (epoch counted from 1, loss, the
        rate's settings, the seconds so far, the batch size, the seed), the progress bar,
        and a checkpoint (the policy and its log, atomically) every CHECKPOINT_SECONDS. A
        NaN or infinite loss raises a UserError (code 1), the previous policy file left
        as it was."""
        args, loss = self.args, float(loss)
        if not math.isfinite(loss):
            raise UserError(f"the loss became {loss} in epoch {epoch + 1}: training diverged. "
                            f"The previous policy file, if any, is left as it was. Lower --lr "
                            f"(now {args.lr:g}) or check the data in {args.data_dir}.", code=1)
        self.epochs_done = epoch + 1
        self.log_rows.append({"epoch": self.epochs_done, "loss": loss, "lr": args.lr,
                              "lr_half_life": args.lr_half_life,
                              "seconds": round(self.seconds_before + time.perf_counter() - self.start, 3),
                              "batch_size": self.batch_size, "seed": args.seed})
        self.progress.set_postfix_str(f"loss {loss:.5g}", refresh=False)
        self.progress.update()
        if (time.perf_counter() - self.saved_at >= CHECKPOINT_SECONDS
                and self.epochs_done < self.last_epoch):
            _save(self.model, args.policy_file, self.log_rows)  # even kill -9 loses at most this much
            self.saved_at = time.perf_counter()

    def save(self):
        """Save the policy (with its optimizer state) and its log, atomically, and print
        what was saved, the last line saying whether the file is new or replaced one
        (policy_files.written_line). After Ctrl-C or SIGTERM it raises Stopped (130 or
        143), with nothing saved if no epoch ended."""
        self.progress.close()
        path, epoch, signum = self.args.policy_file, self.epochs_done, self.ctrl_c.signum
        if self.ctrl_c.requested and epoch == self.first_epoch:
            raise Stopped("interrupted before the first epoch ended: nothing saved", 128 + signum)
        _save(self.model, path, self.log_rows)  # under StopOnCtrlC: a second Ctrl-C quits it
        if self.ctrl_c.requested:
            # 130 after Ctrl-C, 143 after SIGTERM, as shells report
            raise Stopped(f"interrupted: saved the policy after epoch {epoch} to {path} "
                          "(continue with --restore)", 128 + signum)
        print(f"saved {path} after epoch {epoch}: loss {self.log_rows[-1]['loss']:.5g}, "
              f"{time.perf_counter() - self.start:.1f} s of training")
        print(written_line(path, self.existed, self.args.restore))


class StopOnCtrlC:
    """Turns the first Ctrl-C (SIGINT) or SIGTERM (what `kill`, `timeout` and schedulers
    send) into a request to stop after the current epoch, so that what is saved is a whole
    epoch's weights with the matching optimizer state. A second one ends the process at
    once with 128 + its number, saving nothing, whenever it comes: while TensorFlow runs an
    epoch or a save writes, too.

    Python runs a signal's handler only once the main thread is back in Python (after the
    epoch), and two signals that arrive meanwhile reach it as one. So the signals are also
    counted as they arrive, by a thread that reads the bytes the interpreter writes for
    each one to its wakeup socket (signal.set_wakeup_fd takes a socket on Linux, macOS and
    Windows alike). Where none can be set, the handler counts them itself, and a second
    one quits as the epoch under way ends."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __enter__(self):
        self.requested = False
        self.signum = None
        self.previous = {}
        self._count = 0
        self._watcher = None
        if threading.current_thread() is threading.main_thread():
            # the watcher first: the handler must know whether it counts the signals itself
            self._watcher = self._watch_wakeups()
            self.previous = {sig: signal.signal(sig, self._handle) for sig in self.SIGNALS}
        return self

    def _watch_wakeups(self) -> threading.Thread | None:
        """The thread that counts the signals as they arrive, or None where the interpreter
        cannot write them to a socket here."""
        import socket

        try:
            self._receiver, self._sender = socket.socketpair()
        except OSError:
            return None
        try:
            self._sender.setblocking(False)  # as set_wakeup_fd requires
            self._previous_wakeup = signal.set_wakeup_fd(self._sender.fileno(), warn_on_full_buffer=False)
        except (AttributeError, ValueError, OSError):
            self._receiver.close()
            self._sender.close()
            return None
        watcher = threading.Thread(target=self._watch, name="StopOnCtrlC", daemon=True)
        watcher.start()
        return watcher

    def _handle(self, signum, frame):
        # In the main thread, before the loop looks at `requested` again: a signal the
        # process sends itself stops it after this very epoch. The watcher, where there is
        # one, counts the signals and says the rest.
        if self._watcher is None:
            self._count_signal(signum)
        elif not self.requested:
            self.requested, self.signum = True, signum

    def _watch(self):
        while True:
            for signum in self._receiver.recv(64):
                if signum == 0:  # __exit__'s word to end
                    return
                if signum in self.SIGNALS:
                    self._count_signal(signum)

    def _count_signal(self, signum: int):
        self._count += 1
        name = "Ctrl-C" if signum == signal.SIGINT else signal.Signals(signum).name
        if self._count == 1:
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
            self._sender.send(b"\0")
            self._watcher.join()
            self._receiver.close()
            self._sender.close()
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
