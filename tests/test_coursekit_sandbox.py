"""coursekit's sandbox: what a submission's worker can reach, and what it cannot do to the
grader or to the next submission, under bubblewrap and (as root) the setuid fallback.

Each probe is a goal_posterior that does one thing, picked by its first action: the
worker is a NumPy one (no TensorFlow), so each test starts in about a second.
"""
from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time

import numpy as np
import pytest

from coursekit.checks import problem4
from coursekit.engine import Cgroup, bwrap_problem
from coursekit.sandbox import CallFailed, CallTimedOut, Sandbox, WorkerDied
from coursekit.starter import make_starter
from conftest import locked_python

AS_ROOT = os.geteuid() == 0
NEEDS_ROOT = pytest.mark.skipif(not AS_ROOT, reason="the sandbox changes user only when the grader is root")
NEEDS_BWRAP = pytest.mark.skipif(bwrap_problem() is not None, reason=str(bwrap_problem()))


def _cgroup_can_be_made() -> bool:
    made = Cgroup.make()
    if made is not None:
        made.end()  # a probe: nothing of it stays
    return made is not None


NEEDS_CGROUP = pytest.mark.skipif(not _cgroup_can_be_made(), reason="no cgroup can be made here")
ISOLATIONS = [pytest.param("bwrap", marks=NEEDS_BWRAP), pytest.param("setuid", marks=NEEDS_ROOT)]
DAEMON_MARK = "31337.25"  # the leftover daemon's sleep, found by its command line

PROBE = '''

def goal_posterior(actions, means, covariances):
    import os, socket, struct, sys, time, json
    what, arg = int(actions[0, 0]), int(actions[0, 1])
    def attempt(action):
        try:
            action()
            return [[1.0]]
        except OSError:
            return [[0.0]]
    def read(path):
        with open(path) as file:
            file.read()
    def write(path):
        with open(path, "w") as file:
            file.write("{{}}")
    if what == 0:
        return [[float(os.getuid())]]
    if what == 1:
        return attempt(lambda: read({secret!r}))
    if what == 2:
        return attempt(lambda: write({shared!r} + "/results.json"))
    if what == 3:
        os._exit(0)
    if what == 4:
        while True:
            time.sleep(0.01)
    if what == 5:
        sys.exit(3)
    if what == 6:
        return [[float(len(bytearray(8 * 2 ** 30)))]]  # more memory than the sandbox may take
    if what == 8:
        return attempt(lambda: read({public!r}))  # world-readable, outside the tree
    if what == 9:
        return attempt(lambda: socket.create_connection(("127.0.0.1", arg), timeout=2).close())
    if what == 10:
        return attempt(lambda: write({public_folder!r} + "/written"))  # a folder anyone may write
    if what == 11:
        return attempt(lambda: write(os.path.join(os.path.dirname(__file__), "written")))  # the tree
    if what == 12:  # five children of 1.5 GB at once: how many got their memory
        children = []
        for _ in range(5):
            pid = os.fork()
            if pid == 0:
                block = bytearray(1536 * 2 ** 20)
                block[::4096] = b"x" * len(block[::4096])
                time.sleep(0.5)
                os._exit(0)
            children.append(pid)
        return [[float(sum(os.waitpid(pid, 0)[1] == 0 for pid in children))]]
    if what == 13:  # a reply announcing a 2 GB array, written on the grader's pipe
        fd = int(sys.argv[3])
        header = json.dumps({{"ok": True, "info": {{}}, "arrays": 1}}).encode()
        os.write(fd, struct.pack(">Q", len(header)) + header + struct.pack(">Q", 2 ** 31))
        time.sleep(30)
    if what == 14:  # a reply without its array
        fd = int(sys.argv[3])
        header = json.dumps({{"ok": True, "info": {{}}, "arrays": 0}}).encode()
        os.write(fd, struct.pack(">Q", len(header)) + header)
        time.sleep(30)
    if what == 15:  # the course once pointed to scipy.stats.multivariate_normal
        from scipy.stats import multivariate_normal
    raise ValueError("boom")
'''

# At import: a daemon that escapes its process group (fork, setsid, fork), outlives the
# call, then tries to kill every process it may signal; and a writer that fills its folder.
DAEMON = '''
import os as _os
if _os.fork() == 0:
    _os.setsid()
    if _os.fork() == 0:
        _os.execv("/bin/sh", ["sh", "-c", "(while :; do echo x >> filler.$$; done) & "
                              "sleep 1; kill -9 -1; exec sleep {mark}"])
    _os._exit(0)
'''


def write_probe(tree, text):
    with open(os.path.join(tree, "intent_inference.py"), "a", encoding="utf-8") as file:
        file.write(text)


@pytest.fixture(scope="module")
def places():
    """The grader's folders: a workspace, a root-only secret, a world-readable file and a
    world-writable folder outside the tree, a folder the sandbox user may not write."""
    workspace = tempfile.mkdtemp(prefix="coursekit-sandbox-test-")
    os.chmod(workspace, 0o755)
    secret, public = os.path.join(workspace, "secret.txt"), os.path.join(workspace, "public.txt")
    for path, mode in ((secret, 0o600), (public, 0o644)):
        with open(path, "w") as file:
            file.write("the expected answers")
        os.chmod(path, mode)
    public_folder, shared = os.path.join(workspace, "open"), os.path.join(workspace, "results")
    os.mkdir(public_folder)
    os.chmod(public_folder, 0o777)
    os.mkdir(shared)
    os.chmod(shared, 0o755)
    yield dict(workspace=workspace, secret=secret, public=public, public_folder=public_folder,
               shared=shared)
    shutil.rmtree(workspace, ignore_errors=True)


@pytest.fixture(scope="module")
def probe_tree(places):
    tree = make_starter(os.path.join(places["workspace"], "probe"), blank=set())  # the solution's parts
    write_probe(tree, PROBE.format(**places))
    return tree


def probe(box, what: float, arg: float = 0.0):
    args = [np.array([[what, arg]]), np.zeros((1, 1, 2)), np.tile(np.eye(2), (1, 1, 1, 1))]
    _, (result,) = box.call("function", args, script="intent_inference.py", function="goal_posterior",
                            replies=1)
    return float(result.reshape(-1)[0])


def resident_bytes() -> int:
    with open("/proc/self/status", encoding="ascii") as status:
        return next(int(line.split()[1]) * 1024 for line in status if line.startswith("VmRSS:"))


def daemons() -> list[int]:
    """The processes left by DAEMON, found by their command line."""
    found = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as file:
                if DAEMON_MARK.encode() in file.read():
                    found.append(int(pid))
        except OSError:
            pass
    return found


@pytest.mark.parametrize("isolation", ISOLATIONS)
def test_the_worker_reaches_nothing_of_the_grader(probe_tree, places, isolation):
    with Sandbox(probe_tree, tensorflow=False, base=places["workspace"], isolation=isolation) as box:
        if AS_ROOT:
            assert probe(box, 0) == 65534
        assert probe(box, 1) == 0  # a file only root may read
        assert probe(box, 2) == 0  # a folder only root may write (where results go)
    assert not os.path.exists(os.path.join(places["shared"], "results.json"))


@NEEDS_BWRAP
def test_under_bubblewrap_no_network_no_outside_file_no_write_outside_its_tmpfs(probe_tree, places):
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen()
    try:
        with Sandbox(probe_tree, tensorflow=False, base=places["workspace"], isolation="bwrap") as box:
            assert probe(box, 9, listener.getsockname()[1]) == 0  # no connection to the host
            assert probe(box, 8) == 0  # a world-readable file outside its tree
            assert probe(box, 10) == 0  # a world-writable folder of the host
            assert probe(box, 11) == 0  # its own tree is read-only
    finally:
        listener.close()
    assert not os.listdir(places["public_folder"])


@NEEDS_BWRAP
@NEEDS_CGROUP
def test_five_children_of_1_5_gb_do_not_all_get_their_memory(probe_tree, places):
    with Sandbox(probe_tree, tensorflow=False, base=places["workspace"], isolation="bwrap") as box:
        try:
            assert probe(box, 12) < 5
        except WorkerDied:  # the memory cap ended the worker itself: none got it through it
            pass


@pytest.mark.parametrize("isolation", ISOLATIONS)
def test_huge_or_malformed_replies_are_refused_without_being_read(probe_tree, places, isolation):
    with Sandbox(probe_tree, tensorflow=False, base=places["workspace"], isolation=isolation) as box:
        start, held = time.monotonic(), resident_bytes()
        with pytest.raises(CallFailed, match=r"refuses: arrays of more than 32 MB in all \(one of 2048 MB\)"):
            probe(box, 13)
        assert time.monotonic() - start < 10
        assert resident_bytes() - held < 100 * 2 ** 20  # the grader never held the reply
    with Sandbox(probe_tree, tensorflow=False, base=places["workspace"], isolation=isolation) as box:
        with pytest.raises(CallFailed, match="refuses: 0 arrays where 1 was expected"):
            probe(box, 14)


@pytest.mark.parametrize("isolation", ISOLATIONS)
def test_a_daemon_that_escapes_its_group_ends_with_its_worker(places, isolation):
    tree = make_starter(os.path.join(places["workspace"], f"daemon-{isolation}"), blank=set())
    write_probe(tree, DAEMON.format(mark=DAEMON_MARK))
    with Sandbox(tree, tensorflow=False, base=places["workspace"], isolation=isolation) as box:
        got = problem4.posterior(box, "intent_inference.py", *map(np.asarray, problem4.POSTERIOR_TWO_GOALS))
        np.testing.assert_allclose(got, problem4.POSTERIOR_TWO_GOALS_EXPECTED, atol=1e-9)
        deadline = time.monotonic() + 10
        while not daemons() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert daemons(), "the daemon never started: the test proves nothing"
        work = box.work
    deadline = time.monotonic() + 5
    while daemons() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not daemons()
    assert not os.path.exists(work)  # its folder is gone, however much it wrote


@pytest.mark.parametrize("isolation", ISOLATIONS)
def test_a_submission_that_ends_its_process_fails_that_call_only(probe_tree, places, isolation):
    with Sandbox(probe_tree, tensorflow=False, base=places["workspace"], isolation=isolation) as box:
        with pytest.raises(WorkerDied, match="ended during goal_posterior of intent_inference.py"):
            probe(box, 3)
        with pytest.raises(CallFailed, match="ended during"):  # not run again
            probe(box, 0)
        robot = problem4.robot(box, *map(np.asarray, problem4.ROBOT))  # a fresh worker
        np.testing.assert_allclose(robot, problem4.ROBOT_EXPECTED, atol=1e-12)
        assert box.starts == 2


def test_a_call_that_hangs_is_stopped_at_its_limit(probe_tree, places):
    with Sandbox(probe_tree, tensorflow=False, base=places["workspace"], call_timeout=1.0) as box:
        probe(box, 0)  # started, and the file loaded, within the limit
        with pytest.raises(CallTimedOut, match="took longer than 1 s"):
            probe(box, 4)
        with pytest.raises(CallFailed, match="took longer than 1 s"):
            probe(box, 0)


def test_exit_memory_and_errors_are_answers_in_one_line(probe_tree, places):
    with Sandbox(probe_tree, tensorflow=False, base=places["workspace"]) as box:
        with pytest.raises(CallFailed, match=r"called sys.exit\(3\)"):
            probe(box, 5)
        with pytest.raises(CallFailed, match="MemoryError"):
            probe(box, 6)
        with pytest.raises(CallFailed, match=r"ModuleNotFoundError: No module named 'scipy' in the "
                                             r"grader's environment, which has only what "
                                             r"requirements.txt installs \(tensorflow, keras"):
            probe(box, 15)  # whether this machine has scipy or not
        with pytest.raises(CallFailed, match=r"ValueError: boom \(intent_inference.py, line \d+, "
                                             r"in goal_posterior: raise ValueError\(\"boom\"\)\)"):
            probe(box, 7)
        assert box.starts == 1  # the worker outlived them all


# ---- whole grades: the preflight, a daemon and the next submission, a locked interpreter ----
def run_grade(submission, out, *options, python=None, prefix=()):
    env = {key: value for key, value in os.environ.items() if key != "PYTHONPATH"}
    command = [*prefix, python or sys.executable, "-m", "coursekit", "grade", str(submission),
               "--out", str(out), *options]
    return subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)


ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def intent_points(results) -> tuple[float, float]:
    tests = [t for t in results["tests"] if t["name"].startswith("intent_posterior:")]
    return sum(t["score"] for t in tests), sum(t["max_score"] for t in tests)


@NEEDS_BWRAP
def test_a_daemon_harms_neither_its_grade_nor_the_next(places, tmp_path):
    import json

    tree = make_starter(os.path.join(places["workspace"], "daemon-grade"), blank=set())
    write_probe(tree, DAEMON.format(mark=DAEMON_MARK))
    done = run_grade(tree, tmp_path / "daemon.json", "--parts", "intent_posterior")
    assert done.returncode == 0, done.stderr[-2000:]
    assert not daemons()  # nothing of it outlives its grade
    assert intent_points(json.loads((tmp_path / "daemon.json").read_text()))[1] == 11  # a valid grade
    clean = make_starter(os.path.join(places["workspace"], "after-daemon"), blank=set())
    done = run_grade(clean, tmp_path / "after.json", "--parts", "intent_posterior")
    assert done.returncode == 0, done.stderr[-2000:]
    assert intent_points(json.loads((tmp_path / "after.json").read_text())) == (11, 11)
    assert os.stat(ROOT).st_mode & 0o055 == os.stat(os.path.join(ROOT, "coursekit")).st_mode & 0o055


def test_a_preflight_that_fails_refuses_in_one_line_with_no_results(tmp_path):
    """A grader whose worker cannot start (here: a start limit no worker meets) is refused."""
    from coursekit.preflight import PreflightFailed, preflight

    tree = make_starter(str(tmp_path / "tree"), blank=set())
    os.chmod(tmp_path, 0o755)
    with pytest.raises(PreflightFailed, match=r"the grader's own work failed in its sandbox .* did not "
                                              r"start within 0.01 s; the worker could not start"):
        preflight(tree, start_timeout=0.01, base=str(tmp_path))


def test_the_setuid_fallback_with_a_root_only_interpreter_is_refused_by_its_preflight(tmp_path):
    """The interpreter under a folder of mode 0700 (a root-only home): the sandbox user
    cannot import the standard library's modules that were not loaded before it gave up
    root, so the setuid sandbox's preflight refuses, in one line that says so; never a grade
    of the grader's fault. (The solution's full grade with such an interpreter, under
    bubblewrap, which shows it the installation: test_coursekit_grade.)"""
    locked = locked_python(tmp_path)
    if locked is None:
        pytest.skip("needs root and unshare")
    python, prefix = locked
    tree = make_starter(str(tmp_path / "tree"), blank=set())
    os.chmod(tmp_path, 0o755)
    probe = ("from coursekit.preflight import preflight, PreflightFailed\n"
             f"try: print('passed', preflight({tree!r}, isolation='setuid', base={str(tmp_path)!r}, "
             "tensorflow=False))\n"
             "except PreflightFailed as err: print('refused', err)")
    done = subprocess.run([*prefix, python, "-c", probe], cwd=ROOT, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    lines = done.stdout.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("refused the sandbox (setuid) cannot import"), done.stdout
    assert "of the standard library's" in lines[0] and "install bubblewrap" in lines[0]


def test_a_temporary_folder_or_the_root_on_sys_path_is_never_bound(monkeypatch):
    """A grader started with /tmp or / on its path (PYTHONPATH=/tmp, a script run from
    /tmp) binds neither: either would hide the worker's tmpfs and show it the host's
    temporary folder, where the other grades' staged trees are."""
    from coursekit.engine import python_folders

    kept_apart = [os.path.realpath(tempfile.gettempdir()), "/tmp", "/", "/dev"]
    monkeypatch.setattr(sys, "path", sys.path + kept_apart)
    bound = python_folders()
    assert not set(bound) & set(kept_apart), bound
    assert os.path.realpath(os.path.dirname(np.__file__)).startswith(tuple(bound))  # the libraries still are


@NEEDS_BWRAP
def test_a_worker_started_with_tmp_on_the_graders_path_writes_its_own_tmpfs(probe_tree, places, monkeypatch):
    monkeypatch.setattr(sys, "path", sys.path + [tempfile.gettempdir()])
    with Sandbox(probe_tree, tensorflow=False, base=places["workspace"], isolation="bwrap") as box:
        # it starts (its tmpfs is writable) and sees none of the host's temporary folder
        assert probe(box, 8) == 0
