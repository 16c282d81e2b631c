"""A submission's functions, run in a worker process that can neither read the grader's
files nor write its results.

The checks (coursekit/checks, coursekit/hidden) never import a submission. They ask a
`Sandbox` to run one of its functions on arrays they bring (`call`), and judge the arrays
that come back in their own process. The worker:

- runs the submission's files from `tree`, a staged copy (a fresh starter with the
  submission's five files and policies/ on it), with its own writable folder as the
  current directory and HOME, and an environment of a few known variables;
- when the grader runs as root, imports the libraries first and then becomes an
  unprivileged user (`nobody`) for good (setgroups, setgid, setuid) before the first line
  of the submission runs; so the interpreter may sit where that user could not read it,
  and the grader's hidden checks, expected answers and results (root's, mode 0700) stay
  out of reach;
- talks over two pipes only: a message is a JSON header frame, then its arrays, each an
  .npy frame (np.save / np.load with allow_pickle=False both ways), so neither side
  unpickles what the other sends; what the submission prints goes to a log file, never
  into the replies;
- dies with the grader (PR_SET_PDEATHSIG); has no core dumps, and caps on its memory, the
  size of the files it writes and the processes it may start.

Each call has a time limit. A call that raises is a `CallFailed` (the submission's error in
a line); one that overruns is a `CallTimedOut` and kills the worker; one during which the
worker ends (sys.exit, os._exit, a crash) is a `WorkerDied`. The next call starts a fresh
worker, except that a function which hung or ended the worker once fails again at once,
so one bad function costs its time limit once, not once per check.
"""
from __future__ import annotations

import io
import json
import os
import re
import select
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time
import traceback

import numpy as np

SANDBOX_USER = "nobody"  # who runs the submission when the grader is root
CALL_TIMEOUT = 30.0  # s: one call (a network built and run, a few training steps)
START_TIMEOUT = 120.0  # s: a worker's start, TensorFlow's import included, on a busy machine
MAX_FRAME = 64 * 2 ** 20  # bytes: the largest header or array either side accepts
MAX_ARRAYS = 64
LOG_LINES = 3  # lines of the worker's own output quoted when it ends during a call
FILE_SIZE_LIMIT = 256 * 2 ** 20  # bytes: the largest file the worker may write
MEMORY_HEADROOM = 3 * 2 ** 30  # bytes of address space the submission may add to the libraries
PROCESS_LIMIT = 512  # processes and threads of the sandbox user (a fork bomb stops there)
ARRAY_KINDS = "biuf"  # bool, int, unsigned, float: nothing else crosses the pipe
ASSIGNMENT_FILES = ("train_il.py", "train_ildist.py", "train_coil.py", "intent_inference.py",
                    "shared_autonomy.py")
POLICY_NAME = re.compile(r"[a-z]+_[a-z]+_(IL|ILDIST|CoIL)")
# The library modules the five files import, loaded before the worker gives up root: the
# interpreter may be installed where the sandbox user cannot read (a root-only home).
PRELOAD = ("runpy", "pkgutil", "numpy", "utils", "carlo", "carlo.drivers", "carlo.experts", "hri.errors",
           "hri.parts", "hri.features", "hri.fitting", "hri.train_args", "hri.training_data",
           "hri.policy_files", "hri.evaluation", "hri.intent", "hri.goal_policies",
           "hri.assistance")
PRELOAD_TENSORFLOW = ("tensorflow", "keras")


class SandboxError(Exception):
    """A call to the submission that gave no answer; the message says why, in a line."""


class CallFailed(SandboxError):
    """The submission's code raised: the message is its error and where."""


class CallTimedOut(SandboxError):
    pass


class WorkerDied(SandboxError):
    pass


# ---- the wire: length-prefixed frames, a JSON header then .npy arrays ----------------------
def _encode(header: dict, arrays=()) -> bytes:
    frames = [json.dumps(dict(header, arrays=len(arrays))).encode()]
    for array in arrays:
        buffer = io.BytesIO()
        np.save(buffer, np.asarray(array), allow_pickle=False)
        frames.append(buffer.getvalue())
    return b"".join(struct.pack(">Q", len(frame)) + frame for frame in frames)


class _Reader:
    """Reads frames from a pipe, within a deadline when one is given."""

    def __init__(self, fd: int):
        self.fd = fd

    def exact(self, size: int, deadline: float | None) -> bytes:
        chunks, left = [], size
        while left:
            if deadline is not None:
                ready, _, _ = select.select([self.fd], [], [], max(0.0, deadline - time.monotonic()))
                if not ready:
                    raise TimeoutError
            chunk = os.read(self.fd, min(left, 1 << 20))
            if not chunk:
                raise EOFError
            chunks.append(chunk)
            left -= len(chunk)
        return b"".join(chunks)

    def frame(self, deadline: float | None) -> bytes:
        size, = struct.unpack(">Q", self.exact(8, deadline))
        if size > MAX_FRAME:
            raise ValueError(f"a frame of {size} bytes, more than the {MAX_FRAME} accepted")
        return self.exact(size, deadline)

    def message(self, deadline: float | None = None):
        header = json.loads(self.frame(deadline))
        if not isinstance(header, dict):
            raise ValueError("a header that is not a JSON object")
        count = header.get("arrays", 0)
        if not isinstance(count, int) or not 0 <= count <= MAX_ARRAYS:
            raise ValueError(f"a message announcing {count!r} arrays")
        arrays = []
        for _ in range(count):
            array = np.load(io.BytesIO(self.frame(deadline)), allow_pickle=False)
            if array.dtype.kind not in ARRAY_KINDS:
                raise ValueError(f"an array of dtype {array.dtype}, not numbers")
            arrays.append(array)
        return header, arrays


def _write_all(fd: int, data: bytes, deadline: float | None):
    view = memoryview(data)
    while view:
        if deadline is not None:
            _, ready, _ = select.select([], [fd], [], max(0.0, deadline - time.monotonic()))
            if not ready:
                raise TimeoutError
        view = view[os.write(fd, view[:1 << 16]):]


# ---- the grader's side ---------------------------------------------------------------------
def sandbox_user() -> tuple[int, int] | None:
    """(uid, gid) of SANDBOX_USER when this process is root, else None (no change of user)."""
    if os.geteuid() != 0:
        return None
    import pwd

    try:
        entry = pwd.getpwnam(SANDBOX_USER)
    except KeyError:
        return 65534, 65534  # nobody's usual ids
    return entry.pw_uid, entry.pw_gid


class Sandbox:
    """A worker process that runs the submission staged at `tree`, started at the first call.

    `tensorflow`: import TensorFlow and Keras before giving up root (the networks' checks
    need them; the posterior's do not, and start in a fraction of the time). `base`: where
    the worker's own folder is made (it must be reachable by the sandbox user).
    """

    def __init__(self, tree: str, *, tensorflow: bool = True, call_timeout: float = CALL_TIMEOUT,
                 start_timeout: float = START_TIMEOUT, base: str | None = None):
        self.tree = os.path.abspath(tree)
        self.tensorflow = tensorflow
        self.call_timeout = call_timeout
        self.start_timeout = start_timeout
        self.base = base
        self.user = sandbox_user()
        self.process = None
        self.work = None
        self._log = None
        self.starts = 0
        self._failed: dict[tuple, str] = {}  # (script, function) that hung or ended the worker
        self._loaded: set[str] = set()

    # -- the worker's lifetime --
    def _start(self):
        self._remove_work()
        self.work = tempfile.mkdtemp(prefix="sandbox-", dir=self.base or tempfile.gettempdir())
        if self.user is not None:
            os.chown(self.work, *self.user)
        request_read, request_write = os.pipe()
        reply_read, reply_write = os.pipe()
        log = open(os.path.join(self.work, "output.log"), "wb")
        # Read back through this descriptor, never by the name: the worker owns the folder
        # and could put a link to a root-only file in the log's place.
        self._log = os.open(log.name, os.O_RDONLY)
        env = {"PATH": "/usr/local/bin:/usr/bin:/bin", "HOME": self.work, "TMPDIR": self.work,
               "LANG": "C.UTF-8", "PYTHONHASHSEED": "0", "PYTHONDONTWRITEBYTECODE": "1",
               "PYTHONNOUSERSITE": "1", "TF_CPP_MIN_LOG_LEVEL": "3", "CUDA_VISIBLE_DEVICES": "",
               "MPLBACKEND": "Agg", "MPLCONFIGDIR": self.work, "KERAS_HOME": self.work,
               "OMP_NUM_THREADS": "1"}
        uid, gid = self.user or (-1, -1)
        boot = ("import sys; sys.path[0] = sys.argv[1]; "
                "from coursekit.sandbox import serve; serve(sys.argv[1:])")
        command = [sys.executable, "-c", boot, self.tree, str(request_read), str(reply_write),
                   str(uid), str(gid), "tensorflow" if self.tensorflow else "numpy"]
        try:
            self.process = subprocess.Popen(command, cwd=self.work, env=env, stdin=subprocess.DEVNULL,
                                            stdout=log, stderr=log,
                                            pass_fds=(request_read, reply_write))
        finally:
            log.close()
            os.close(request_read)
            os.close(reply_write)
        self._requests, self._replies = request_write, _Reader(reply_read)
        self.starts += 1
        self._loaded = set()
        try:
            header, _ = self._replies.message(time.monotonic() + self.start_timeout)
        except TimeoutError:
            self._stop()
            raise WorkerDied(f"the submission's process did not start within {self.start_timeout:g} s")
        except (EOFError, ValueError):
            raise WorkerDied(self._ended("while starting")) from None
        if not header.get("ready"):
            self._stop()
            raise WorkerDied(f"the submission's process did not start: {header.get('error', '?')}")

    def _ended(self, when: str) -> str:
        code = None
        if self.process is not None:
            try:
                code = self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:  # it closed its pipe but runs on: stopped
                pass
        self._stop()
        last = self._log_tail()
        return (f"the submission's process ended {when} (exit code {code}: sys.exit, os._exit or "
                f"a crash)" + (f"; its last output: {last}" if last else ""))

    def _log_tail(self) -> str:
        if self._log is None:
            return ""
        size = os.fstat(self._log).st_size
        text = os.pread(self._log, 4096, max(0, size - 4096)).decode("utf-8", "replace")
        lines = [line.strip() for line in text.splitlines() if line.strip()]
        return " | ".join(lines[-LOG_LINES:])[-300:]

    def _remove_work(self):
        if self._log is not None:
            os.close(self._log)
            self._log = None
        if self.work:
            shutil.rmtree(self.work, ignore_errors=True)
            self.work = None

    def _stop(self):
        if self.process is not None:
            if self.process.poll() is None:
                self.process.kill()
            self.process.wait()
            self.process = None
            os.close(self._requests)
            os.close(self._replies.fd)

    def close(self):
        """Stop the worker and remove its folder."""
        self._stop()
        self._remove_work()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- calls --
    def call(self, op: str, arrays=(), *, script: str | None = None, function: str | None = None,
             timeout: float | None = None, **params):
        """Run `op` in the worker on `arrays` (and JSON-able `params`); returns (info, arrays).

        `script` and `function` name what of the submission the op runs, for the messages
        and so that a function which hung or ended the worker is not run again."""
        key = (script, function)
        for failed in (key, (script, None)):  # the function, or loading its file, hung or ended the worker
            if failed in self._failed:
                raise CallFailed(self._failed[failed])
        unwritten = unwritten_function(self.tree, script, function) if script and function else None
        if unwritten:  # the starter's raise, read off the file: no worker needed to know
            raise CallFailed(unwritten)
        if self.process is None:
            self._start()
        if script is not None and script not in self._loaded:
            self._exchange("load", (), {"script": script}, (script, None), f"loading {script}",
                           self.call_timeout)
            self._loaded.add(script)
        what = f"{function} of {script}" if function and script else (function or op)
        return self._exchange(op, arrays, dict(params, script=script, function=function), key,
                              what, timeout or self.call_timeout)

    def _exchange(self, op, arrays, params, key, what, timeout):
        deadline = time.monotonic() + timeout
        try:
            _write_all(self._requests, _encode({"op": op, "params": params}, arrays), deadline)
            header, replies = self._replies.message(deadline)
        except TimeoutError:
            self._stop()
            message = f"{what} took longer than {timeout:g} s (stopped)"
            self._failed[key] = message
            raise CallTimedOut(message) from None
        except (EOFError, BrokenPipeError):
            message = self._ended(f"during {what}")
            self._failed[key] = message
            raise WorkerDied(message) from None
        except ValueError as err:  # a garbled reply: the submission wrote on the pipe
            self._stop()
            raise CallFailed(f"{what} gave an unreadable answer ({err})") from None
        if not header.get("ok"):
            raise CallFailed(str(header.get("error", "failed"))[:2000])
        info = header.get("info", {})
        return (info if isinstance(info, dict) else {}), replies


def unwritten_function(tree: str, script: str, function: str) -> str | None:
    """The error a call of `function` would give, where its body still begins with the
    starter's raise (after its docstring and imports), so that every call raises it; None
    otherwise. Only the file's text is read: nothing of it runs."""
    import ast

    from hri.parts import PARTS, unfilled_message

    try:
        with open(os.path.join(tree, script), encoding="utf-8") as file:
            module = ast.parse(file.read())
    except (OSError, ValueError, SyntaxError, RecursionError, MemoryError):
        return None  # the worker says what is wrong with it
    node = None  # the last top-level statement that binds the name is the one that counts
    for statement in module.body:
        if isinstance(statement, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            bound = {statement.name}
        elif isinstance(statement, (ast.Import, ast.ImportFrom)):
            bound = {(alias.asname or alias.name).split(".")[0] for alias in statement.names}
        else:
            bound = {target.id for target in ast.walk(statement) if isinstance(target, ast.Name)
                     and isinstance(target.ctx, ast.Store)}
        if function in bound:
            node = statement
    if not isinstance(node, ast.FunctionDef):
        return None
    first = next((statement for statement in node.body
                  if not isinstance(statement, (ast.Import, ast.ImportFrom))
                  and not (isinstance(statement, ast.Expr) and isinstance(statement.value, ast.Constant))),
                 None)
    call = first.exc if isinstance(first, ast.Raise) else None
    if not (isinstance(call, ast.Call) and isinstance(call.func, ast.Name)
            and call.func.id == "NotImplementedError" and len(call.args) == 1
            and isinstance(call.args[0], ast.Constant)):
        return None
    for part in PARTS:
        if (part.file == script and function in part.functions
                and call.args[0].value == unfilled_message(part, function)):
            return f"not written yet: {function} in {script} (part {part.id}) raises NotImplementedError"
    return None


# ---- the worker's side: runs inside the sandbox ---------------------------------------------
def serve(argv: list[str]):
    """The worker's main loop: `tree request_fd reply_fd uid gid preload`."""
    tree, request_fd, reply_fd, uid, gid, preload = argv
    requests, reply_fd = _Reader(int(request_fd)), int(reply_fd)
    try:
        _limit_resources()
        _load_libraries(preload == "tensorflow")
        _limit_memory()
        if int(uid) >= 0:
            _become(int(uid), int(gid))
    except Exception as err:  # say why, then end: nothing of the submission has run
        _write_all(reply_fd, _encode({"ready": False, "error": f"{type(err).__name__}: {err}"}), None)
        return
    _write_all(reply_fd, _encode({"ready": True, "uid": os.getuid()}), None)
    worker = _Worker(tree)
    while True:
        try:
            header, arrays = requests.message()
        except EOFError:
            return
        reply = worker.handle(header.get("op"), header.get("params") or {}, arrays)
        _write_all(reply_fd, reply, None)


def _limit_resources():
    import resource

    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    resource.setrlimit(resource.RLIMIT_FSIZE, (FILE_SIZE_LIMIT, FILE_SIZE_LIMIT))
    if os.geteuid() == 0:  # the limit counts the sandbox user's processes, not root's
        resource.setrlimit(resource.RLIMIT_NPROC, (PROCESS_LIMIT, PROCESS_LIMIT))
    try:  # end with the grader's process, even when it is killed
        import ctypes

        ctypes.CDLL(None).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _limit_memory():
    """Cap the address space at what the libraries took plus MEMORY_HEADROOM: a submission
    that allocates without end gets a MemoryError (a failed call), not the machine's memory."""
    import resource

    with open("/proc/self/status", encoding="ascii") as status:
        size = next(int(line.split()[1]) * 1024 for line in status if line.startswith("VmSize:"))
    resource.setrlimit(resource.RLIMIT_AS, (size + MEMORY_HEADROOM, size + MEMORY_HEADROOM))


def _load_libraries(tensorflow: bool):
    import importlib

    for name in PRELOAD + (PRELOAD_TENSORFLOW if tensorflow else ()):
        importlib.import_module(name)
    if tensorflow:
        import tensorflow as tf

        tf.config.threading.set_intra_op_parallelism_threads(1)  # two parts share two cores
        tf.config.threading.set_inter_op_parallelism_threads(1)
        tf.config.experimental.enable_op_determinism()


def _become(uid: int, gid: int):
    """Give up root for good: no way back once the submission runs."""
    os.setgroups([])
    os.setgid(gid)
    os.setuid(uid)
    if (os.getuid(), os.geteuid(), os.getgid(), os.getegid()) != (uid, uid, gid, gid):
        raise RuntimeError(f"still {os.getuid()}:{os.getgid()} after changing to {uid}:{gid}")
    try:
        os.setuid(0)
    except PermissionError:
        return
    raise RuntimeError("root could be regained")


def _error_text(err: BaseException, tree: str) -> str:
    """The submission's error in a line: what and where in the assignment's files."""
    from hri.parts import unfilled_part

    unfilled = unfilled_part(err) if isinstance(err, Exception) else None
    if unfilled is not None:
        part, function = unfilled
        return f"not written yet: {function} in {part.file} (part {part.id}) raises NotImplementedError"
    if isinstance(err, SystemExit):
        return f"called sys.exit({err.code!r})"
    where = ""
    for frame in reversed(traceback.extract_tb(err.__traceback__)):
        if os.path.basename(frame.filename) in ASSIGNMENT_FILES:
            where = f" ({os.path.basename(frame.filename)}, line {frame.lineno}, in {frame.name})"
            break
    message = str(err).replace(tree + os.sep, "").strip().splitlines()  # paths as the student knows them
    return f"{type(err).__name__}: {message[0] if message else ''}{where}"[:1000]


class _Worker:
    """The operations the checks ask for; every one runs submission code."""

    def __init__(self, tree: str):
        self.tree = tree
        self.policies = {}

    def handle(self, op, params, arrays) -> bytes:
        try:
            method = getattr(self, f"op_{op}", None)
            if method is None:
                raise ValueError(f"unknown operation {op!r}")
            info, results = method(params, arrays)
            return _encode({"ok": True, "info": info}, results)
        except BaseException as err:  # noqa: B036 -- sys.exit in the submission is an answer too
            if isinstance(err, KeyboardInterrupt):
                raise
            try:
                return _encode({"ok": False, "error": _error_text(err, self.tree)})
            except BaseException:  # noqa: B036 -- an error whose text itself fails
                return _encode({"ok": False, "error": type(err).__name__})

    def part(self, params):
        from hri.parts import assignment_part

        return assignment_part(params["function"], params["script"], root=self.tree)

    # -- loading a file runs its top level --
    def op_load(self, params, arrays):
        from hri.parts import PART_FILES, assignment_part

        script = params["script"]
        if script not in ASSIGNMENT_FILES:
            raise ValueError(f"{script} is not an assignment file")
        name = next(name for name, files in PART_FILES.items() if script in files)
        assignment_part(name, script, root=self.tree)
        return {}, []

    # -- build_model: built once, run on each batch --
    def op_network(self, params, arrays):
        import keras

        keras.utils.set_random_seed(int(params["seed"]))
        x_train, batches = arrays[0], arrays[1:]
        model = self.part(dict(params, function="build_model"))(x_train, params["scenario"],
                                                                params["name"])
        if not isinstance(model, keras.Model):
            raise TypeError(f"build_model returned a {type(model).__name__}, not a keras.Model")
        inputs = len(model.inputs)
        if inputs not in (1, 2) or len(batches) % inputs:
            raise ValueError(f"the model takes {inputs} inputs")
        outputs = []
        for k in range(0, len(batches), inputs):
            batch = batches[k:k + inputs]
            result = model(batch[0] if inputs == 1 else list(batch), training=False)
            if isinstance(result, (list, tuple, dict)):
                raise TypeError("the model returns several outputs; it should return one array")
            outputs.append(np.asarray(result, dtype=np.float64))
        info = {"inputs": [list(t.shape) for t in model.inputs],
                "outputs": [list(t.shape) for t in model.outputs]}
        return info, outputs

    # -- loss_fn, as training runs it: inside a tf.function, with its gradient --
    def op_loss(self, params, arrays):
        import tensorflow as tf

        loss_fn = self.part(dict(params, function="loss_fn"))

        @tf.function
        def value_and_gradient(y_true, y_pred):
            with tf.GradientTape() as tape:
                tape.watch(y_pred)
                value = loss_fn(y_true, y_pred)
            gradient = tape.gradient(value, y_pred)
            if gradient is None:  # the loss does not depend on the prediction
                gradient = tf.fill(tf.shape(y_pred), float("nan"))
            return tf.convert_to_tensor(value), gradient

        results = []
        for y_true, y_pred in zip(arrays[0::2], arrays[1::2]):
            value, gradient = value_and_gradient(tf.constant(y_true, tf.float32),
                                                 tf.constant(y_pred, tf.float32))
            results += [np.asarray(value, dtype=np.float64), np.asarray(gradient, dtype=np.float64)]
        return {}, results

    # -- train_step, on the grader's network and loss, compiled as fit compiles it --
    def op_train(self, params, arrays):
        import keras
        import tensorflow as tf

        train_step = self.part(dict(params, function="train_step"))
        weights, inputs, targets = arrays[:4], arrays[4:-1], arrays[-1]
        model = reference_network(inputs[0].shape[1], weights[0].shape[1], bool(params["command"]))
        model.set_weights(weights)
        optimizer = keras.optimizers.Adam(learning_rate=float(params["lr"]))
        optimizer.build(model.trainable_variables)
        batch = [tf.constant(inputs[0], tf.float32)]
        if params["command"]:
            batch.append(tf.constant(inputs[1], tf.int32))
        target = tf.constant(targets, tf.float32)

        @tf.function
        def step(batch, target):
            loss = train_step(model, optimizer, reference_loss, batch if len(batch) > 1 else batch[0],
                              target)
            return tf.convert_to_tensor(loss)

        losses = [np.asarray(step(batch, target), dtype=np.float64).reshape(-1)
                  for _ in range(int(params["steps"]))]
        sizes = {loss.size for loss in losses}
        if sizes != {1}:
            raise ValueError(f"train_step returned {sizes.pop()} values, not the batch's loss")
        return {}, [np.concatenate(losses)] + [np.asarray(w, dtype=np.float64) for w in model.get_weights()]

    # -- goal_posterior and robot_action: NumPy in, NumPy out --
    def op_function(self, params, arrays):
        if params["function"] not in ("goal_posterior", "robot_action"):
            raise ValueError(f"{params['function']} is not called this way")
        keywords = {key: float(value) for key, value in (params.get("keywords") or {}).items()}
        result = self.part(params)(*arrays, **keywords)
        return {}, [np.asarray(result, dtype=np.float64)]

    # -- a submitted policy file, loaded as the test scripts load it, run on observations --
    def op_policy(self, params, arrays):
        import keras

        name = params["name"]
        if not POLICY_NAME.fullmatch(name):
            raise ValueError(f"{name!r} is not a policy's name")
        if name not in self.policies:
            path = os.path.join(self.tree, "policies", name + ".keras")
            if not os.path.isfile(path):
                raise FileNotFoundError(f"policies/{name}.keras is not in the submission")
            try:
                model = keras.models.load_model(path, compile=False, safe_mode=True)
            except Exception as err:
                raise ValueError(f"policies/{name}.keras does not load as the test scripts load it "
                                 f"(keras.models.load_model, safe mode): {type(err).__name__}") from None
            self.policies[name] = (model, None)
        model, forward = self.policies[name]
        info = {"inputs": [list(t.shape) for t in model.inputs],
                "outputs": [list(t.shape) for t in model.outputs]}
        if not arrays:
            return info, []
        if len(arrays) != len(model.inputs):
            raise ValueError(f"policies/{name}.keras takes {len(model.inputs)} inputs, "
                             f"not {len(arrays)}")
        if forward is None:  # traced once, as the test scripts run a policy
            from hri.evaluation import compiled

            forward = compiled(model, [(a.shape[1] if a.ndim == 2 else None, str(a.dtype))
                                       for a in arrays])
            self.policies[name] = (model, forward)
        return info, [np.asarray(forward(*arrays), dtype=np.float64)]


# ---- the grader's network and loss for the training step's check ----------------------------
# Both sides know them: the checks compute the same loss in NumPy (coursekit.checks.support).
def reference_network(obs_size: int, hidden: int, command: bool):
    """A one-hidden-layer network (weights W1, b1, W2, b2): observation -> [steering,
    throttle]; with `command`, the goal index u (one-hot, 3 goals) joins the observation."""
    import keras

    obs = keras.Input(shape=(obs_size,), name="obs")
    inputs = [obs]
    features = obs
    if command:
        u = keras.Input(shape=(), dtype="int32", name="u")
        inputs.append(u)
        features = keras.ops.concatenate([obs, keras.ops.one_hot(u, 3)], axis=1)
    hidden_layer = keras.layers.Dense(hidden, activation="relu")(features)
    action = keras.layers.Dense(2)(hidden_layer)
    return keras.Model(inputs if command else obs, action)


def reference_loss(y_true, y_pred):
    """The squared error of [steering, throttle], summed over the two, averaged over rows (a
    Gaussian policy's extra outputs are ignored)."""
    import tensorflow as tf

    return tf.reduce_mean(tf.reduce_sum(tf.square(y_pred[:, :2] - y_true), axis=1))
