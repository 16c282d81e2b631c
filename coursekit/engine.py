"""What isolates a worker: bubblewrap's namespaces where they can be made, and a cgroup for
its memory and processes where one can be made.

`bubblewrap` (`bwrap`, what Flatpak runs apps in) starts the worker with new user, PID,
network, IPC and UTS namespaces and a mount namespace of its own, whose root is empty
but for what `bwrap_command` binds read-only (the staged tree, the Python installation
and its site-packages, the system's libraries) and a size-capped tmpfs at /tmp, the only
place it may write. It sees no other file of the host, no network, no other process; it
dies with its parent, and when its PID namespace ends every process in it ends too, so
nothing of a submission outlives its worker, however it forks.

Where bubblewrap is missing or cannot make namespaces (some hosted containers), the
sandbox falls back to changing user in the worker (coursekit.sandbox); `bwrap_problem`
says why, in a line, for the grade's output.

`Cgroup` caps a worker's memory and processes together (a v1 memory and pids hierarchy,
or v2), so that five children of 1.5 GB cannot all have theirs; where no cgroup can be
made, the caps are the worker's per-process limits alone (coursekit.sandbox).
"""
from __future__ import annotations

import functools
import itertools
import os
import shutil
import signal
import site
import subprocess
import sys
import time

SANDBOX_IDS = (65534, 65534)  # nobody, nogroup: who the submission is inside the namespace
TMPFS_BYTES = 512 * 2 ** 20  # all the files a worker may write, together
MEMORY_LIMIT = 4 * 2 ** 30  # bytes: a worker and everything it starts (TensorFlow takes ~1 GB)
PROCESS_LIMIT = 256  # processes and threads of a worker and everything it starts
SYSTEM_FOLDERS = ("/usr", "/bin", "/sbin", "/lib", "/lib32", "/lib64")
SYSTEM_FILES = ("/etc/ld.so.cache", "/etc/ld.so.conf", "/etc/ld.so.conf.d", "/etc/localtime",
                "/etc/alternatives", "/etc/ssl/certs")
_COUNTER = itertools.count()


def python_folders(exclude=()) -> list[str]:
    """The folders the interpreter reads: its installation and site-packages, and the other
    folders on sys.path less those under `exclude` (the grader's own tree)."""
    installation = [sys.prefix, sys.base_prefix, sys.exec_prefix, sys.base_exec_prefix,
                    os.path.dirname(os.path.realpath(sys.executable)), *site.getsitepackages()]
    excluded = [os.path.realpath(path) for path in exclude]

    def inside(path, folders):
        return any(path == other or path.startswith(other + os.sep) for other in folders)

    folders = []
    for path in installation + _library_folders() + [p for p in sys.path if p not in installation]:
        if not path or not os.path.isdir(path):
            continue
        real = os.path.realpath(path)
        if path not in installation and inside(real, excluded):
            continue
        if real not in folders:
            folders.append(real)
    # a folder inside another bound one comes with it
    return [path for path in folders if not inside(path, [f for f in folders if f != path])]


def _library_folders() -> list[str]:
    """The folders of the shared libraries this process has loaded, outside the system's
    (libpython, found through the interpreter's absolute RUNPATH wherever it was built)."""
    folders = []
    try:
        with open("/proc/self/maps", encoding="utf-8", errors="replace") as maps:
            for line in maps:
                path = line.split(maxsplit=5)[-1].strip() if line.count(" ") >= 5 else ""
                if ".so" in os.path.basename(path) and path.startswith("/"):
                    folder = os.path.dirname(os.path.realpath(path))
                    if not folder.startswith(SYSTEM_FOLDERS) and folder not in folders:
                        folders.append(folder)
    except OSError:
        pass
    return folders


def _system_binds() -> list[str]:
    args = []
    for path in SYSTEM_FOLDERS + SYSTEM_FILES:
        if os.path.islink(path):
            args += ["--symlink", os.readlink(path), path]
        elif os.path.exists(path):
            args += ["--ro-bind", path, path]
    return args


def bwrap_command(command: list[str], tree: str, *, exclude=(), home: str = "/tmp") -> list[str]:
    """`command` run under bubblewrap, seeing `tree` and the interpreter read-only, writing
    only to a tmpfs at `home`; as `nobody` when the grader is root."""
    args = ["bwrap", "--unshare-all", "--unshare-user", "--die-with-parent", "--new-session",
            "--cap-drop", "ALL"]
    if _takes_size():  # bubblewrap 0.8 and newer; before, the cgroup's memory caps the tmpfs
        args += ["--size", str(TMPFS_BYTES)]
    args += ["--tmpfs", home, "--dev", "/dev", "--proc", "/proc"]
    if os.geteuid() == 0:
        args += ["--uid", str(SANDBOX_IDS[0]), "--gid", str(SANDBOX_IDS[1])]
    args += _system_binds()
    for folder in python_folders(exclude):
        args += ["--ro-bind", folder, folder]
    args += ["--ro-bind", tree, tree, "--chdir", home, "--"]
    return args + command


@functools.lru_cache(maxsize=1)
def _takes_size() -> bool:
    try:
        done = subprocess.run(["bwrap", "--help"], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return "--size" in done.stdout + done.stderr


@functools.lru_cache(maxsize=1)
def bwrap_problem() -> str | None:
    """None where bubblewrap can isolate a worker here, else why not, in a line."""
    if shutil.which("bwrap") is None:
        return "bubblewrap is not installed (apt-get install bubblewrap)"
    probe = bwrap_command([sys.executable, "-c", "import encodings.idna"], os.path.dirname(__file__))
    try:
        done = subprocess.run(probe, capture_output=True, text=True, timeout=60,
                              stdin=subprocess.DEVNULL)
    except (OSError, subprocess.TimeoutExpired) as err:
        return f"bubblewrap could not start ({err})"
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["no message"])[-1]
        return f"bubblewrap cannot make its namespaces here ({last})"
    return None


class Cgroup:
    """A cgroup of its own for one worker: its memory and processes capped together.
    `Cgroup.make()` gives None where none can be made (no hierarchy, or not ours to write)."""

    def __init__(self, folders: list[str]):
        self.folders = folders

    @classmethod
    def make(cls, memory: int = MEMORY_LIMIT, processes: int = PROCESS_LIMIT) -> Cgroup | None:
        name = f"coursekit-{os.getpid()}-{next(_COUNTER)}"
        made = []
        try:
            with open("/proc/self/cgroup", encoding="ascii") as file:
                entries = [line.rstrip("\n").split(":", 2) for line in file]
            v1 = {controller: path for _, controllers, path in entries
                  for controller in controllers.split(",") if controller}
            if "memory" in v1 and "pids" in v1:
                settings = {"memory": {"memory.limit_in_bytes": memory},
                            "pids": {"pids.max": processes}}
                for controller, values in settings.items():
                    folder = os.path.join("/sys/fs/cgroup", controller, v1[controller].lstrip("/"), name)
                    os.mkdir(folder)
                    made.append(folder)
                    for key, value in values.items():
                        _write(os.path.join(folder, key), value)
            else:
                path = next(path for _, controllers, path in entries if controllers == "")
                folder = os.path.join("/sys/fs/cgroup", path.lstrip("/"), name)
                os.mkdir(folder)
                made.append(folder)
                _write(os.path.join(folder, "memory.max"), memory)
                _write(os.path.join(folder, "pids.max"), processes)
                _write(os.path.join(folder, "memory.swap.max"), 0)
        except (OSError, StopIteration, ValueError):
            for folder in made:
                _remove(folder)
            return None
        return cls(made)

    def wrap(self, command: list[str]) -> list[str]:
        """`command`, started inside this cgroup (the shell joins it, then becomes the command)."""
        joins = " && ".join(f'echo $$ > "${k + 1}"' for k in range(len(self.folders)))
        return (["/bin/sh", "-c", f'{joins} && shift {len(self.folders)} && exec "$@"', "sh"]
                + [os.path.join(folder, "cgroup.procs") for folder in self.folders] + command)

    def pids(self) -> set[int]:
        found = set()
        for folder in self.folders:
            try:
                with open(os.path.join(folder, "cgroup.procs"), encoding="ascii") as file:
                    found.update(int(line) for line in file if line.strip())
            except OSError:
                pass
        return found

    def end(self, wait: float = 2.0):
        """Kill whatever is left in the cgroup, then remove it."""
        deadline = time.monotonic() + wait
        while True:
            left = self.pids()
            for pid in left:
                try:
                    os.kill(pid, signal.SIGKILL)
                except (ProcessLookupError, PermissionError):
                    pass
            if not left or time.monotonic() > deadline:
                break
            time.sleep(0.02)
        for folder in self.folders:
            _remove(folder)


def _write(path: str, value):
    with open(path, "w", encoding="ascii") as file:
        file.write(str(value))


def _remove(folder: str, wait: float = 1.0):
    deadline = time.monotonic() + wait
    while True:
        try:
            os.rmdir(folder)
            return
        except FileNotFoundError:
            return
        except OSError:  # busy until the last process is reaped
            if time.monotonic() > deadline:
                return
            time.sleep(0.02)
