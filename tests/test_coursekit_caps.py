"""coursekit's caps under bubblewrap: where a worker may write and how much, no user
namespace of its own, a CPU share that leaves its neighbour its time, and no cgroup left
behind by a grade that was killed.

Each probe is a goal_posterior that does one thing, picked by its first action, in a NumPy
worker (no TensorFlow), as in test_coursekit_sandbox.
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

from coursekit import engine
from coursekit.engine import SHM_BYTES, Cgroup, remove_cgroups
from coursekit.grade import run_in_group
from coursekit.sandbox import Sandbox
from coursekit.starter import make_starter
from test_coursekit_sandbox import NEEDS_BWRAP, ROOT, places, probe, write_probe  # noqa: F401 (places: a fixture)

WRITE, UNSHARE, SPIN, COUNT = 20, 21, 22, 23
WRITE_PLACES = ("/", "/dev/shm", "/dev", "/tmp")  # a WRITE probe's second action picks one
WRITE_BYTES = 2 ** 30  # what a WRITE probe tries to write, in files under the file-size limit
BUSY_CHILDREN = 6
JOB_STEPS = 20_000_000  # a COUNT probe's loop: about a second alone on this machine
SLOWDOWN = 2.5  # at most this much slower beside a busy worker (uncapped: 2.4 to 4.5 here)

PROBE = '''

def goal_posterior(actions, means, covariances):
    import os, subprocess, time
    what, arg = int(actions[0, 0]), int(actions[0, 1])
    if what == 20:  # bytes written into a place, in files of 128 MB, until 1 GB or an error
        folder, written, chunk = {places!r}[arg], 0, bytes(2 ** 24)
        try:
            for n in range(8):
                with open(os.path.join(folder, f"filler-{{n}}"), "wb") as file:
                    for _ in range(8):
                        file.write(chunk)
                        written += len(chunk)
        except OSError:
            pass
        return [[float(written)]]
    if what == 21:  # a user namespace of its own, as `unshare -U` or `unshare -Urm` makes
        command = [["unshare", "-U", "true"], ["unshare", "-Urm", "true"]][arg]
        return [[float(subprocess.run(command, capture_output=True).returncode)]]
    if what == 22:  # busy children that spin until the worker ends, each in a session of
        for _ in range(arg):  # its own: a scheduling group of its own where autogroup is on
            if os.fork() == 0:
                os.setsid()
                while True:
                    pass
        return [[float(arg)]]
    if what == 23:  # a fixed CPU-bound job: its wall-clock seconds
        start, total = time.perf_counter(), 0
        for step in range(arg):
            total += step
        return [[time.perf_counter() - start]]
    raise ValueError("boom")
'''


def cpu_cap_made() -> bool:
    """Whether a cgroup made here caps its CPU (v1's cpu.cfs_quota_us or v2's cpu.max)."""
    cgroup = Cgroup.make()
    if cgroup is None:
        return False
    try:
        for folder in cgroup.folders:
            for name in ("cpu.cfs_quota_us", "cpu.max"):
                path = os.path.join(folder, name)
                if os.path.exists(path):
                    with open(path, encoding="ascii") as file:
                        if file.read().split()[0] not in ("-1", "max"):
                            return True
        return False
    finally:
        cgroup.end()


def cgroup_parents() -> list[str] | None:
    """The folders this process's cgroups are made in; None where none can be made."""
    cgroup = Cgroup.make()
    if cgroup is None:
        return None
    cgroup.end()
    return [os.path.dirname(folder) for folder in cgroup.folders]


def cgroups_of(owner: int) -> list[str]:
    prefix = f"coursekit-{owner}-"
    return [os.path.join(parent, name) for parent in cgroup_parents() or []
            for name in os.listdir(parent) if name.startswith(prefix)]


NEEDS_CGROUP = pytest.mark.skipif(cgroup_parents() is None, reason="no cgroup can be made here")
NEEDS_CPU_CAP = pytest.mark.skipif(not cpu_cap_made(), reason="no cgroup with a CPU cap can be made here")
NEEDS_NO_USERNS = pytest.mark.skipif(not engine._bwrap_takes("--disable-userns"),
                                     reason="this bubblewrap has no --disable-userns (0.8 and newer)")


@pytest.fixture(scope="module")
def caps_tree(places):
    tree = make_starter(os.path.join(places["workspace"], "caps"), blank=set())  # the solution's parts
    write_probe(tree, PROBE.format(places=WRITE_PLACES))
    return tree


def sandbox(tree, places):
    return Sandbox(tree, tensorflow=False, base=places["workspace"], isolation="bwrap")


@NEEDS_BWRAP
def test_the_worker_writes_only_to_its_capped_tmpfs(caps_tree, places):
    with sandbox(caps_tree, places) as box:
        written = {place: probe(box, WRITE, WRITE_PLACES.index(place)) for place in WRITE_PLACES}
    assert written["/"] == 0  # the root is read-only
    assert written["/dev"] == 0
    assert written["/dev/shm"] <= SHM_BYTES
    assert written["/tmp"] < WRITE_BYTES  # its home: writable, up to its cap
    assert written["/tmp"] > 0


@NEEDS_BWRAP
@NEEDS_NO_USERNS
def test_the_worker_cannot_make_a_user_namespace(caps_tree, places):
    if shutil.which("unshare") is None:
        pytest.skip("no unshare command here")
    with sandbox(caps_tree, places) as box:
        assert probe(box, UNSHARE, 0) != 0  # unshare -U
        assert probe(box, UNSHARE, 1) != 0  # unshare -Urm: uid 0 in a namespace of its own


@NEEDS_BWRAP
@NEEDS_CPU_CAP
def test_six_busy_children_leave_the_neighbours_job_its_time(caps_tree, places):
    with sandbox(caps_tree, places) as neighbour, sandbox(caps_tree, places) as busy:
        probe(neighbour, COUNT, 1000)  # started, its file loaded: what follows is the job alone
        alone = probe(neighbour, COUNT, JOB_STEPS)
        assert probe(busy, SPIN, BUSY_CHILDREN) == BUSY_CHILDREN
        time.sleep(0.5)
        assert len(busy.cgroup.pids()) > BUSY_CHILDREN, "the busy children are not running"
        beside = probe(neighbour, COUNT, JOB_STEPS)
    assert beside < SLOWDOWN * alone, f"{alone:.2f} s alone, {beside:.2f} s beside the busy worker"


@NEEDS_CGROUP
def test_where_the_cpu_cannot_be_capped_memory_and_processes_still_are(monkeypatch):
    write = engine._write

    def refuse_cpu(path, value):
        if os.path.basename(path).startswith("cpu."):
            raise PermissionError(f"{path}: not ours to write")
        write(path, value)

    monkeypatch.setattr(engine, "_write", refuse_cpu)
    cgroup = Cgroup.make()
    assert cgroup is not None
    try:
        names = {name for folder in cgroup.folders for name in os.listdir(folder)}
        assert {"memory.limit_in_bytes", "pids.max"} <= names or {"memory.max", "pids.max"} <= names
        assert not any(os.path.exists(os.path.join(folder, "cpu.cfs_quota_us")) for folder in cgroup.folders)
    finally:
        cgroup.end()
    assert not any(os.path.exists(folder) for folder in cgroup.folders)


MAKER = '''
import sys, time
import numpy as np
from coursekit.checks import problem4
from coursekit.sandbox import Sandbox
box = Sandbox(sys.argv[1], tensorflow=False, base=sys.argv[2], isolation="bwrap")
problem4.robot(box, *map(np.asarray, problem4.ROBOT))
print(*box.cgroup.folders, sep="\\n", flush=True)
time.sleep(600)
'''


def start_maker(caps_tree, places, log):
    return subprocess.Popen([sys.executable, "-c", MAKER, caps_tree, places["workspace"]], cwd=ROOT,
                            stdout=log, stderr=subprocess.STDOUT)


def wait_for_folders(path, process, timeout: float = 60.0) -> list[str]:
    """The cgroup folders the maker printed, once it has printed them."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and process.poll() is None:
        with open(path, encoding="utf-8") as file:
            lines = file.read().splitlines()
        if lines and all(line.startswith("/") for line in lines):
            return lines
        time.sleep(0.1)
    with open(path, encoding="utf-8") as file:
        raise AssertionError(f"the maker printed no cgroup: {file.read()[-2000:]}")


@NEEDS_BWRAP
@NEEDS_CGROUP
def test_remove_cgroups_leaves_none_of_a_killed_maker(caps_tree, places, tmp_path):
    log = tmp_path / "maker.log"
    with open(log, "wb") as output:
        maker = start_maker(caps_tree, places, output)
    try:
        folders = wait_for_folders(log, maker)
        assert all(os.path.isdir(folder) for folder in folders)
    finally:
        maker.send_signal(signal.SIGKILL)
        maker.wait()
    assert cgroups_of(maker.pid)  # a kill leaves them: the test proves something
    remove_cgroups(maker.pid)
    assert not cgroups_of(maker.pid)


@NEEDS_BWRAP
@NEEDS_CGROUP
def test_a_grade_killed_at_its_limit_leaves_no_cgroup(caps_tree, places, tmp_path):
    log, started = tmp_path / "grade.log", []
    command = [sys.executable, "-c", MAKER, caps_tree, places["workspace"]]
    assert run_in_group(command, str(log), 10.0, started=started.append) is None  # killed at its limit
    folders = [line for line in log.read_text().splitlines() if line.startswith("/")]
    assert folders, f"the sandbox never started: {log.read_text()[-2000:]}"
    assert not cgroups_of(started[0].pid)
