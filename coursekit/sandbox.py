"""A submission's functions, run in a worker process that can neither read the grader's
files nor write its results, nor outlive its grade.

The checks (coursekit/checks, coursekit/grader/hidden) never import a submission. They ask a
`Sandbox` to run one of its functions on arrays they bring (`call`), and judge the arrays
that come back in their own process. The worker:

- is isolated by bubblewrap (coursekit.engine): its own user, PID, network, IPC and mount
  namespaces, seeing read-only only `tree` (a staged copy: a fresh starter with the
  submission's five files and policies/ on it), the interpreter and the system's
  libraries, writing only to a size-capped tmpfs (its current directory and HOME), as
  `nobody` when the grader is root; in a cgroup that caps its memory and processes
  together, where one can be made. Where bubblewrap cannot run (`isolation="setuid"`),
  it imports the libraries first and then, as root, becomes `nobody` for good before the
  first line of the submission runs;
- talks over two pipes only: a message is a JSON header frame, then its arrays, each an
  .npy frame (np.save / np.load with allow_pickle=False both ways), so neither side
  unpickles what the other sends; a reply is checked for its count of arrays, their
  headers and its total size before it is read, and its header for its depth and the
  types of `ok`, `error` and `info` (the submission can write the pipe itself, so any
  fault in a reply is its failure, a `CallFailed`); what the submission prints goes to a
  log file, never into the replies;
- dies with the grader (--die-with-parent, PR_SET_PDEATHSIG); has no core dumps, and caps
  on its address space, the size of the files it writes and its processes.

All of that is Linux's (coursekit.engine). Where neither isolation can run (macOS,
Windows), a student's `check` runs the worker as a plain process (`isolation="plain"`):
the student's own code on the student's own machine needs none. It takes only what every
platform has: the two pipes are its stdin and stdout (its own prints go to the log), and a
thread reads the replies so that a deadline is a wait on a queue, not a `select` on a
pipe. No grade with hidden checks runs it (coursekit.grade.choose_isolation).

Each call has a time limit. A call that raises is a `CallFailed` (the submission's error in
a line); one that overruns is a `CallTimedOut` and kills the worker; one during which the
worker ends (sys.exit, os._exit, a crash) is a `WorkerDied`. The next call starts a fresh
worker, except that a function which hung or ended the worker once fails again at once,
so one bad function costs its time limit once, not once per check.
"""
from __future__ import annotations

import errno
import io
import json
import os
import queue
import select
import shutil
import struct
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

ISOLATIONS = ("bwrap", "setuid", "plain")
WORKER_HOME = "/tmp"  # the worker's tmpfs under bubblewrap: its current folder, HOME and TMPDIR
CALL_TIMEOUT = 30.0  # s: one call (a network built and run, a few training steps)
START_TIMEOUT = 120.0  # s: a worker's start, TensorFlow's import included, on a busy machine
MAX_FRAME = 64 * 2 ** 20  # bytes: the largest header or array either side accepts
MAX_ARRAYS = 64
MAX_REPLY = 32 * 2 ** 20  # bytes: all the arrays of one reply (the largest honest one is a few MB)
LOG_LINES = 3  # lines of the worker's own output quoted when it ends during a call
ARRAY_KINDS = "biuf"  # bool, int, unsigned, float: nothing else crosses the pipe
MAX_HEADER_DEPTH = 8  # the deepest nesting of a header's JSON (the worker's go 4 deep)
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
    """Reads frames from a pipe, within a deadline when one is given (by `select`)."""

    def __init__(self, fd: int):
        self.fd = fd

    def read(self, size: int, deadline: float | None) -> bytes:
        """At most `size` bytes, b"" at the pipe's end; TimeoutError past `deadline`."""
        if deadline is not None:
            ready, _, _ = select.select([self.fd], [], [], max(0.0, deadline - time.monotonic()))
            if not ready:
                raise TimeoutError
        return os.read(self.fd, size)

    def close(self):
        os.close(self.fd)

    def exact(self, size: int, deadline: float | None) -> bytes:
        chunks, left = [], size
        while left:
            chunk = self.read(min(left, 1 << 20), deadline)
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

    def message(self, deadline: float | None = None, expected: int | None = None,
                budget: int | None = None):
        """A header and its arrays. `expected`: the number of arrays the message must hold;
        `budget`: the most bytes its arrays may take together. Both are checked before the
        arrays are read, so a reply too large is refused without being held."""
        header = _header(self.frame(deadline))
        count = header.get("arrays", 0)
        if not isinstance(count, int) or not 0 <= count <= MAX_ARRAYS:
            raise ValueError(f"a message announcing {count!r} arrays")
        ok = header.get("ok", True)
        if not isinstance(ok, bool):
            raise ValueError(f"a reply whose 'ok' is {ok!r:.40}, neither true nor false")
        if expected is not None and ok and count != expected:
            raise ValueError(f"{count} arrays where {expected} {'was' if expected == 1 else 'were'} expected")
        arrays, left = [], MAX_FRAME * MAX_ARRAYS if budget is None else budget
        for _ in range(count):
            size, = struct.unpack(">Q", self.exact(8, deadline))
            if size > min(left, MAX_FRAME):
                raise ValueError(f"arrays of more than {min(left, MAX_FRAME) // 2 ** 20} MB in all "
                                 f"(one of {size / 2 ** 20:.0f} MB), more than the grader accepts")
            left -= size
            arrays.append(_array(self.exact(size, deadline)))
        return header, arrays


class _ThreadedReader(_Reader):
    """The same, on every platform (Windows' `select` takes no pipe): a thread reads the
    pipe ahead into a queue, and a deadline is a wait on the queue. The thread closes the
    pipe at its end, which comes once the worker is gone."""

    def __init__(self, fd: int):
        super().__init__(fd)
        self._chunks = queue.SimpleQueue()
        self._pending = b""
        self._ended = False
        threading.Thread(target=self._read_ahead, name="sandbox-replies", daemon=True).start()

    def _read_ahead(self):
        try:
            while chunk := os.read(self.fd, 1 << 20):
                self._chunks.put(chunk)
        except OSError:
            pass
        finally:
            os.close(self.fd)
            self._chunks.put(b"")

    def read(self, size: int, deadline: float | None) -> bytes:
        if not self._pending and not self._ended:
            wait = None if deadline is None else max(0.0, deadline - time.monotonic())
            try:
                self._pending = self._chunks.get(timeout=wait)
            except queue.Empty:
                raise TimeoutError from None
            self._ended = not self._pending
        chunk, self._pending = self._pending[:size], self._pending[size:]
        return chunk

    def close(self):
        pass  # the reading thread closes the pipe when it ends


def _header(frame: bytes) -> dict:
    """A frame as a message's header: a JSON object no deeper than MAX_HEADER_DEPTH. Any
    fault in it is a ValueError (the sender's doing), nesting that exhausts the parser's
    recursion included."""
    try:
        header = json.loads(frame)
    except (ValueError, RecursionError) as err:  # UnicodeDecodeError is a ValueError
        raise ValueError(f"a header that is not JSON ({type(err).__name__})") from None
    if not isinstance(header, dict):
        raise ValueError("a header that is not a JSON object")
    if _depth(header) > MAX_HEADER_DEPTH:
        raise ValueError(f"a header nested more than {MAX_HEADER_DEPTH} deep")
    return header


def _depth(value) -> int:
    """How deep a parsed JSON value nests (a scalar: 0), walked without recursion."""
    deepest, waiting = 0, [(value, 0)]
    while waiting:
        item, depth = waiting.pop()
        if isinstance(item, (dict, list)):
            deepest = max(deepest, depth + 1)
            if depth + 1 <= MAX_HEADER_DEPTH:  # past the limit, how much deeper does not matter
                waiting.extend((child, depth + 1) for child in
                               (item.values() if isinstance(item, dict) else item))
    return deepest


def _array(frame: bytes) -> np.ndarray:
    """An .npy frame as an array of numbers, its header checked before its data is read."""
    buffer = io.BytesIO(frame)
    version = np.lib.format.read_magic(buffer)
    read_header = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                   else np.lib.format.read_array_header_2_0)
    shape, _, dtype = read_header(buffer)
    if dtype.kind not in ARRAY_KINDS or dtype.hasobject:
        raise ValueError(f"an array of dtype {dtype}, not numbers")
    if len(frame) - buffer.tell() != int(np.prod(shape, dtype=np.int64)) * dtype.itemsize:
        raise ValueError(f"an array of shape {shape} whose data is not that size")
    buffer.seek(0)
    return np.load(buffer, allow_pickle=False)


def _write_all(fd: int, data: bytes, deadline: float | None):
    view = memoryview(data)
    while view:
        if deadline is not None:
            _, ready, _ = select.select([], [fd], [], max(0.0, deadline - time.monotonic()))
            if not ready:
                raise TimeoutError
        try:
            view = view[os.write(fd, view[:1 << 16]):]
        except OSError as err:
            if err.errno == errno.EINVAL:  # Windows' word for a pipe whose reader is gone
                raise BrokenPipeError(errno.EPIPE, "the pipe's reader is gone") from None
            raise


# ---- the grader's side ---------------------------------------------------------------------


class Sandbox:
    """A worker process that runs the submission staged at `tree`, started at the first call.

    `tensorflow`: import TensorFlow and Keras before the submission runs (the networks'
    checks need them; the posterior's do not, and start in a fraction of the time). `base`:
    where the worker's own folder is made on the host (its log; with the setuid isolation
    also its working folder, so it must be reachable by the sandbox user). `isolation`:
    "bwrap", "setuid" or "plain" (no isolation: coursekit.grade.choose_isolation gives it
    only to the visible checks); by default bubblewrap where it runs here, else setuid.
    """

    def __init__(self, tree: str, *, tensorflow: bool = True, call_timeout: float = CALL_TIMEOUT,
                 start_timeout: float = START_TIMEOUT, base: str | None = None,
                 isolation: str | None = None):
        from coursekit.engine import bwrap_problem

        self.tree = os.path.abspath(tree)
        self.tensorflow = tensorflow
        self.call_timeout = call_timeout
        self.start_timeout = start_timeout
        self.base = base
        self.isolation = isolation or ("bwrap" if bwrap_problem() is None else "setuid")
        if self.isolation not in ISOLATIONS:
            raise ValueError(f"isolation {self.isolation!r}: choose one of {', '.join(ISOLATIONS)}")
        self.user = None
        if self.isolation == "setuid":
            from coursekit.engine import sandbox_user

            self.user = sandbox_user()
        self.process = None
        self.work = None
        self.cgroup = None
        self._log = None
        self.starts = 0
        self._failed: dict[tuple, str] = {}  # (script, function) that hung or ended the worker
        self._loaded: set[str] = set()

    # -- the worker's lifetime --
    def _command(self, request_read: int, reply_write: int) -> tuple[list[str], str]:
        """The worker's command line and its working folder, as the worker sees it."""
        from coursekit.engine import bwrap_command

        uid, gid = self.user or (-1, -1)
        boot = ("import sys; sys.path[0] = sys.argv[1]; "
                "from coursekit.sandbox import serve; serve(sys.argv[1:])")
        command = [sys.executable, "-c", boot, self.tree, str(request_read), str(reply_write),
                   str(uid), str(gid), "tensorflow" if self.tensorflow else "numpy", self.isolation]
        if self.isolation in ("setuid", "plain"):
            return command, self.work
        grader_tree = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        return bwrap_command(command, self.tree, exclude=[grader_tree], home=WORKER_HOME), WORKER_HOME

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
        self._log = os.open(log.name, os.O_RDONLY | getattr(os, "O_BINARY", 0))
        plain = self.isolation == "plain"
        if plain:  # its stdin and stdout: the pipes every platform passes
            command, home = self._command(0, 1)
            pipes = dict(stdin=request_read, stdout=reply_write)
        else:
            command, home = self._command(request_read, reply_write)
            pipes = dict(stdin=subprocess.DEVNULL, stdout=log, pass_fds=(request_read, reply_write))
            from coursekit.engine import Cgroup

            self.cgroup = Cgroup.make()
            if self.cgroup is not None:
                command = self.cgroup.wrap(command)
        try:
            self.process = subprocess.Popen(command, cwd=self.work, env=worker_environment(home, plain),
                                            stderr=log, **pipes)
        finally:
            log.close()
            os.close(request_read)
            os.close(reply_write)
        self._requests = request_write
        self._replies = _ThreadedReader(reply_read) if plain else _Reader(reply_read)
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
        os.lseek(self._log, max(0, os.fstat(self._log).st_size - 4096), os.SEEK_SET)
        text = os.read(self._log, 4096).decode("utf-8", "replace")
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
                self.process.kill()  # bubblewrap: its namespace, and all in it, ends with it
            self.process.wait()
            self.process = None
            os.close(self._requests)
            self._replies.close()
        if self.cgroup is not None:  # whatever escaped the process group ends here
            self.cgroup.end()
            self.cgroup = None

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
             timeout: float | None = None, replies: int | None = None, **params):
        """Run `op` in the worker on `arrays` (and JSON-able `params`); returns (info, arrays).

        `script` and `function` name what of the submission the op runs, for the messages
        and so that a function which hung or ended the worker is not run again. `replies`:
        the number of arrays the answer must hold (else it is the submission's failure)."""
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
                           self.call_timeout, 0)
            self._loaded.add(script)
        what = f"{function} of {script}" if function and script else (function or op)
        return self._exchange(op, arrays, dict(params, script=script, function=function), key,
                              what, timeout or self.call_timeout, replies)

    def _exchange(self, op, arrays, params, key, what, timeout, expected=None):
        deadline = time.monotonic() + timeout
        # The plain worker's request is written whole with no deadline (Windows cannot wait
        # on a pipe): its worker reads every request whole before it runs any of the
        # submission, which never reads that pipe (its stdin is empty), so it cannot stall.
        written_by = None if self.isolation == "plain" else deadline
        try:
            _write_all(self._requests, _encode({"op": op, "params": params}, arrays), written_by)
            header, replies = self._replies.message(deadline, expected, MAX_REPLY)
            info = _reply_info(header)
        except TimeoutError:
            self._stop()
            message = f"{what} took longer than {timeout:g} s (stopped)"
            self._failed[key] = message
            raise CallTimedOut(message) from None
        except (EOFError, BrokenPipeError):
            message = self._ended(f"during {what}")
            self._failed[key] = message
            raise WorkerDied(message) from None
        except (ValueError, TypeError, OverflowError, MemoryError, RecursionError, struct.error) as err:
            # a garbled, oversized or ill-typed reply: the submission's doing, whatever it sent
            self._stop()
            message = f"{what} gave an answer the grader refuses: {err}"
            self._failed[key] = message
            raise CallFailed(message) from None
        if info is None:
            raise CallFailed(header["error"][:2000])
        return info, replies


def worker_environment(home: str, plain: bool) -> dict:
    """The worker's environment variables: the isolated worker's are these alone; the plain
    one keeps the student's own (Windows' SYSTEMROOT, a virtual environment's PATH, the
    user's site-packages, whose base HOME no longer gives)."""
    settings = {"HOME": home, "TMPDIR": home, "PYTHONHASHSEED": "0", "PYTHONDONTWRITEBYTECODE": "1",
                "TF_CPP_MIN_LOG_LEVEL": "3", "CUDA_VISIBLE_DEVICES": "", "MPLBACKEND": "Agg",
                "MPLCONFIGDIR": home, "KERAS_HOME": home, "OMP_NUM_THREADS": "1"}
    if plain:
        import site

        return {**os.environ, "PYTHONUSERBASE": site.getuserbase(), **settings}
    return {"PATH": "/usr/local/bin:/usr/bin:/bin", "LANG": "C.UTF-8", "PYTHONNOUSERSITE": "1", **settings}


def _reply_info(header: dict) -> dict | None:
    """A reply's `info` (a dict), or None where the reply says the call failed (its `error`,
    a str). A reply of other types is a ValueError: the worker never sends one."""
    if header.get("ok") is not True:  # false: _Reader.message refused any other value
        if not isinstance(header.get("error"), str):
            raise ValueError(f"a failure whose error is a {type(header.get('error')).__name__}, not text")
        return None
    info = header.get("info", {})
    if not isinstance(info, dict):
        raise ValueError(f"a reply whose info is a {type(info).__name__}, not an object")
    return info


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
    """The worker's main loop: `tree request_fd reply_fd uid gid preload isolation`."""
    tree, request_fd, reply_fd, uid, gid, preload, isolation = argv
    isolated = isolation != "plain"
    if not isolated:
        request_fd, reply_fd = _take_pipes(int(request_fd), int(reply_fd))
    requests, reply_fd = _Reader(int(request_fd)), int(reply_fd)
    try:
        if isolated:
            from coursekit import engine

            engine.limit_process()
        _load_libraries(preload == "tensorflow", every=isolation == "setuid")
        from coursekit.environment import guard_imports
        from coursekit.worker import Worker

        guard_imports(tree)
        if isolated:
            engine.limit_memory()
            if int(uid) >= 0:
                engine.become(int(uid), int(gid))
    except Exception as err:  # say why, then end: nothing of the submission has run
        _write_all(reply_fd, _encode({"ready": False, "error": f"{type(err).__name__}: {err}"}), None)
        return
    _write_all(reply_fd, _encode({"ready": True}), None)
    worker = Worker(tree)
    while True:
        try:
            header, arrays = requests.message()
        except EOFError:
            return
        reply, results = worker.handle(header.get("op"), header.get("params") or {}, arrays)
        try:
            encoded = _encode(reply, results)
        except BaseException:  # noqa: B036 -- an answer that cannot be encoded is an error
            encoded = _encode({"ok": False, "error": "the answer could not be sent (not numbers)"})
        _write_all(reply_fd, encoded, None)


def _take_pipes(request_fd: int, reply_fd: int) -> tuple[int, int]:
    """The plain worker's pipes, its stdin and stdout, moved to descriptors of their own;
    its stdin becomes empty and its stdout the log (its stderr), so that the submission
    neither reads the requests nor prints into the replies."""
    sys.stdout.flush()
    pipes = os.dup(request_fd), os.dup(reply_fd)
    empty = os.open(os.devnull, os.O_RDONLY)
    os.dup2(empty, 0)
    os.close(empty)
    os.dup2(2, 1)
    return pipes


def _load_libraries(tensorflow: bool, every: bool):
    """Import the libraries before the submission runs; `every`: the library modules the
    five files import too, before the worker gives up root (the setuid isolation)."""
    import importlib

    for name in (PRELOAD if every else ("numpy", "carlo")) + (PRELOAD_TENSORFLOW if tensorflow else ()):
        importlib.import_module(name)
    if tensorflow:
        import tensorflow as tf

        tf.config.threading.set_intra_op_parallelism_threads(1)  # two parts share two cores
        tf.config.threading.set_inter_op_parallelism_threads(1)
        tf.config.experimental.enable_op_determinism()
