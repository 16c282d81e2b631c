"""The student's side as macOS and Windows have it: with Linux's facilities made absent
(ELSEWHERE, a sitecustomize.py that every process of a run imports, the check's workers
included), `check` prints the points it prints on Linux, a short training runs, and Ctrl-C
stops training and keeps the epochs done; a grade with hidden checks is refused.

What ELSEWHERE takes away: bubblewrap, the resource module, /proc (to open and os.open),
prctl, os.set_blocking, signal.set_wakeup_fd, os.killpg, os.pread, os.getuid and
os.geteuid (Windows has none of these, macOS no /proc, prctl or bubblewrap), and it makes
Popen refuse pass_fds and start_new_session and select.select refuse pipes, as Windows
does. test_the_platform_is_as_elsewhere checks that each is gone.
"""
import os
import re
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from hri import policy_files

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

ELSEWHERE = '''
import builtins, ctypes, os, select, shutil, signal, stat, subprocess, sys

sys.modules["resource"] = None  # import resource: ImportError
_open, _os_open = builtins.open, os.open


def _refuse_proc(path):
    if isinstance(path, (str, bytes, os.PathLike)) and os.fsdecode(path).startswith("/proc"):
        raise FileNotFoundError(2, "No such file or directory", os.fsdecode(path))


def _open_no_proc(file, *args, **kwargs):
    _refuse_proc(file)
    return _open(file, *args, **kwargs)


def _os_open_no_proc(path, *args, **kwargs):
    _refuse_proc(path)
    return _os_open(path, *args, **kwargs)


builtins.open, os.open = _open_no_proc, _os_open_no_proc
for _name in ("set_blocking", "killpg", "pread", "getuid", "geteuid"):
    delattr(os, _name)
del signal.set_wakeup_fd


class _CDLL(ctypes.CDLL):
    def __getattr__(self, name):
        if name == "prctl":
            raise AttributeError(name)
        return super().__getattr__(name)


ctypes.CDLL = _CDLL
_popen_init = subprocess.Popen.__init__


def _popen_init_elsewhere(self, *args, pass_fds=(), start_new_session=False, **kwargs):
    if pass_fds or start_new_session:
        raise AssertionError("pass_fds and start_new_session are not supported on this platform")
    _popen_init(self, *args, **kwargs)


subprocess.Popen.__init__ = _popen_init_elsewhere
_select = select.select


def _select_no_pipes(rlist, wlist, xlist, timeout=None):
    for item in (*rlist, *wlist, *xlist):
        if stat.S_ISFIFO(os.fstat(item if isinstance(item, int) else item.fileno()).st_mode):
            raise OSError(10038, "An operation was attempted on something that is not a socket")
    return _select(rlist, wlist, xlist, timeout)


select.select = _select_no_pipes
_which = shutil.which
shutil.which = lambda name, *args, **kwargs: None if name == "bwrap" else _which(name, *args, **kwargs)
'''

# Every facility ELSEWHERE removes, each tried as the code would: the script prints what
# is still there.
STILL_THERE = '''
import ctypes, os, select, shutil, signal, subprocess, sys
found = []
try:
    import resource
    found.append("resource")
except ImportError:
    pass
for path in ("/proc/self/status", "/proc/self/maps", "/proc/self/cgroup"):
    try:
        open(path).close()
        found.append(path)
    except OSError:
        pass
found += [name for name in ("set_blocking", "killpg", "pread", "getuid", "geteuid") if hasattr(os, name)]
found += ["set_wakeup_fd"] * hasattr(signal, "set_wakeup_fd")
found += ["prctl"] * hasattr(ctypes.CDLL(None), "prctl")
found += ["bwrap"] * (shutil.which("bwrap") is not None)
for option in ("pass_fds", "start_new_session"):
    try:
        subprocess.run([sys.executable, "-c", ""], **{option: (0,) if option == "pass_fds" else True})
        found.append(option)
    except AssertionError:
        pass
read, write = os.pipe()
try:
    select.select([read], [], [], 0)
    found.append("select on a pipe")
except OSError:
    pass
print(found)
'''


@pytest.fixture(scope="module")
def elsewhere(tmp_path_factory):
    """The environment of a process that runs as on macOS or Windows."""
    folder = tmp_path_factory.mktemp("elsewhere")
    (folder / "sitecustomize.py").write_text(ELSEWHERE, encoding="utf-8")
    return dict(os.environ, PYTHONPATH=str(folder), TF_CPP_MIN_LOG_LEVEL="3")


def run(args, env, timeout=120, **kwargs):
    return subprocess.run([sys.executable, *args], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=timeout, **kwargs)


def test_the_platform_is_as_elsewhere(elsewhere):
    done = run(["-c", STILL_THERE], elsewhere)
    assert done.returncode == 0 and done.stdout.strip() == "[]", done.stdout + done.stderr[-2000:]


@pytest.mark.parametrize("part", ["intent_posterior",
                                  pytest.param("il_loss", marks=pytest.mark.slow)])  # TensorFlow's workers
def test_check_gives_the_solution_its_points(elsewhere, part):
    """Every point of the part, as on Linux (the solution passes every check); the NumPy
    worker and TensorFlow's, each in a plain process that no facility above is needed for."""
    done = run(["-m", "coursekit", "check", part], elsewhere, timeout=240)
    assert done.returncode == 0, done.stdout + done.stderr[-2000:]
    points = re.fullmatch(rf"{part}  (\S+) of (\S+)", done.stdout.splitlines()[0])
    assert points and points[1] == points[2] != "0", done.stdout
    assert done.stdout.splitlines()[1].startswith(f"Visible checks: {points[1]} of {points[1]} points."), done.stdout
    assert "Traceback" not in done.stderr, done.stderr[-2000:]


def test_a_grade_with_hidden_checks_is_refused_without_isolation(elsewhere, tmp_path):
    out = tmp_path / "results.json"
    done = run(["-m", "coursekit", "grade", ROOT, "--parts", "intent_posterior", "--out", str(out)],
               elsewhere)
    assert done.returncode == 3, done.stdout + done.stderr[-2000:]
    assert "not graded" in done.stderr and "grading needs Linux" in done.stderr, done.stderr
    assert "Traceback" not in done.stderr and not out.exists()


# A submission's misdeeds, each met in the plain worker as in the isolated one: its answer
# whatever it prints or reads from its stdin, an error, a call past its time, os._exit.
PROBE = '''

def goal_posterior(actions, means, covariances):
    import os, sys, time
    what = int(actions[0, 0])
    if what == 0:
        print("printed by the submission " * 2000, flush=True)
        return [[float(sys.stdin.read() == "")]]
    if what == 1:
        raise ValueError("boom")
    if what == 2:
        while True:
            time.sleep(0.01)
    if what == 3:
        os._exit(0)
'''
PLAIN_WORKER = '''
import os, sys, tempfile, time
import numpy as np
from coursekit.sandbox import Sandbox, SandboxError
from coursekit.starter import make_starter

tree = make_starter(os.path.join(sys.argv[1], "tree"), blank=set())
with open(os.path.join(tree, "intent_inference.py"), "a", encoding="utf-8") as file:
    file.write(sys.argv[2])
for what in range(4):
    with Sandbox(tree, tensorflow=False, isolation="plain", call_timeout=3, base=sys.argv[1]) as box:
        args = [np.array([[what, 0.0]]), np.zeros((1, 1, 2)), np.tile(np.eye(2), (1, 1, 1, 1))]
        started = time.monotonic()
        try:
            _, (answer,) = box.call("function", args, script="intent_inference.py",
                                    function="goal_posterior", replies=1)
            outcome = f"answer {answer.item():g}"
        except SandboxError as err:
            outcome = f"{type(err).__name__}: {err}"
        print(what, round(time.monotonic() - started), outcome)
'''


def test_the_plain_worker_keeps_its_pipes_and_its_deadlines(elsewhere, tmp_path):
    done = run(["-c", PLAIN_WORKER, str(tmp_path), PROBE], elsewhere)
    assert done.returncode == 0, done.stdout + done.stderr[-2000:]
    outcomes = [line.split(" ", 2) for line in done.stdout.strip().splitlines()]
    assert outcomes[0][2] == "answer 1", outcomes  # its prints in the log, its stdin empty
    assert outcomes[1][2].startswith("CallFailed: ValueError: boom (intent_inference.py, line"), outcomes
    assert outcomes[2][2] == ("CallTimedOut: goal_posterior of intent_inference.py took longer than "
                              "3 s (stopped)"), outcomes
    assert 3 <= int(outcomes[2][1]) <= 15, outcomes  # its time limit, plus the worker's start
    assert outcomes[3][2].startswith("WorkerDied: the submission's process ended during goal_posterior"), outcomes


@pytest.fixture(scope="module")
def two_epochs(elsewhere, tmp_path_factory):
    """train_il.py --epochs 2 as it runs elsewhere: (its run, the policy file it wrote)."""
    folder = tmp_path_factory.mktemp("two-epochs")
    done = run(["train_il.py", "--scenario", "intersection", "--goal", "left", "--epochs", "2",
                "--policy-dir", str(folder)], elsewhere, timeout=240)
    return done, policy_files.policy_path(str(folder), "intersection", "left", "IL")


def test_training_runs(two_epochs):
    done, path = two_epochs
    assert done.returncode == 0, done.stdout + done.stderr[-2000:]
    assert f"saved {path} after epoch 2" in done.stdout
    assert len(pd.read_csv(policy_files.log_path(path))) == 2


def saved_steps(path: str) -> int:
    import keras

    return int(keras.models.load_model(path).optimizer.iterations.numpy())


@pytest.mark.slow  # an end-to-end run of the script
def test_ctrl_c_stops_training_and_keeps_the_epochs_done(elsewhere, two_epochs, tmp_path):
    """Elsewhere the handler counts the signals (no wakeup socket to watch): the first stops
    training after its epoch, which is saved with the optimizer's steps of the epochs done
    (as many per epoch as two_epochs took), and the exit code is 130."""
    process = subprocess.Popen(
        [sys.executable, "train_il.py", "--scenario", "intersection", "--goal", "left", "--epochs",
         "1000000", "--policy-dir", str(tmp_path)], cwd=ROOT, env=elsewhere, stderr=subprocess.PIPE,
        stdout=subprocess.PIPE, text=True)
    try:
        seen = ""
        while "epoch 1/" not in seen:  # the progress bar, redrawn with \r: epoch 2 is under way
            seen += process.stderr.read(1)
            assert process.poll() is None and len(seen) < 20000, seen
        time.sleep(0.5)
        process.send_signal(signal.SIGINT)
        out, rest = process.communicate(timeout=60)
    finally:
        process.kill()
    assert process.returncode == 128 + signal.SIGINT, seen + rest
    assert "interrupted: saved the policy after epoch" in rest and "Traceback" not in rest, rest
    path = policy_files.policy_path(str(tmp_path), "intersection", "left", "IL")
    epochs = len(pd.read_csv(policy_files.log_path(path)))
    assert epochs >= 1 and f"after epoch {epochs} to" in rest
    assert saved_steps(path) == epochs * saved_steps(two_epochs[1]) // 2
