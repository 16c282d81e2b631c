"""What isolates a worker: bubblewrap's namespaces where they can be made, and a cgroup for
its memory, processes and CPU where one can be made.

`bubblewrap` (`bwrap`, what Flatpak runs apps in) starts the worker with new user, PID,
network, IPC and UTS namespaces and a mount namespace of its own, whose root is empty
but for what `bwrap_command` binds read-only (the staged tree, the Python installation
and its site-packages, the system's libraries). The root and /dev are read-only; the
worker writes only to a size-capped tmpfs at /tmp (TMPFS_BYTES) and a smaller one at
/dev/shm (SHM_BYTES). Where bubblewrap has `--disable-userns` (0.8 and newer), it cannot
make a user namespace of its own (no `unshare -U`, so no uid 0 anywhere). It sees no other
file of the host, no network, no other process; it dies with its parent, and when its
PID namespace ends every process in it ends too, so nothing of a submission outlives its
worker, however it forks.

Where bubblewrap is missing or cannot make namespaces (some hosted containers), the
sandbox falls back to changing user in the worker (coursekit.sandbox); `bwrap_problem`
says why, in a line, for the grade's output.

`Cgroup` caps a worker's memory and processes together (a v1 memory and pids hierarchy,
or v2), so that five children of 1.5 GB cannot all have theirs, and, where the cpu
controller can be written, its CPU at one core's worth (CPU_CORES), however many
processes it runs, so that a busy submission cannot push its neighbour past a time
limit. Where no cgroup can be made, the caps are the worker's per-process limits alone
(coursekit.sandbox); where the cpu controller cannot be written, memory and processes
are still capped. A cgroup is named coursekit-<pid of the process that made it>-<n>;
`remove_cgroups` removes those of a process that was killed before it could.

Under either isolation the worker also limits itself before the submission runs
(`limit_process`, `limit_memory`) and, in the setuid sandbox as root, gives up root for
good (`become`). All of this is Linux's: resource limits, /proc, prctl, namespaces and
cgroups. `setuid_problem` says where a worker cannot limit itself (macOS has no /proc,
Windows no resource limits either); there the grader refuses to grade, and a student's
`check` runs the worker as a plain process (coursekit.sandbox), with no isolation.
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
import tempfile
import time

SANDBOX_IDS = (65534, 65534)  # nobody, nogroup: who the submission is inside the namespace
TMPFS_BYTES = 512 * 2 ** 20  # all the files a worker may write in its home, together
SHM_BYTES = 64 * 2 ** 20  # its POSIX shared memory and semaphores (a few KB each in practice)
MEMORY_LIMIT = 4 * 2 ** 30  # bytes: a worker and everything it starts (TensorFlow takes ~1 GB)
PROCESS_LIMIT = 256  # processes and threads of a worker and everything it starts
CPU_CORES = 1  # cores' worth of CPU time for a worker and everything it starts, together
CPU_PERIOD_US = 100_000  # the period over which the CPU quota is counted (the kernel's default)
CGROUP_ROOT = "/sys/fs/cgroup"
SYSTEM_FOLDERS = ("/usr", "/bin", "/sbin", "/lib", "/lib32", "/lib64")
SYSTEM_FILES = ("/etc/ld.so.cache", "/etc/ld.so.conf", "/etc/ld.so.conf.d", "/etc/localtime",
                "/etc/alternatives", "/etc/ssl/certs")
_COUNTER = itertools.count()
SANDBOX_USER = "nobody"  # who runs the submission in the setuid sandbox when the grader is root
FILE_SIZE_LIMIT = 256 * 2 ** 20  # bytes: the largest file the worker may write
MEMORY_HEADROOM = 3 * 2 ** 30  # bytes of address space the submission may add to the libraries
USER_PROCESS_LIMIT = 512  # processes and threads of the sandbox user (a fork bomb stops there)


def python_folders(exclude=(), home: str = "/tmp") -> list[str]:
    """The folders the interpreter reads: its installation and site-packages, and the other
    folders on sys.path less those under `exclude` (the grader's own tree). Never a folder
    that holds the worker's tmpfs `home`, /dev, /proc or the host's temporary folder (a
    sys.path entry such as /tmp or /): bound read-only, it would hide the worker's tmpfs and
    show it the other grades' staged trees."""
    installation = [sys.prefix, sys.base_prefix, sys.exec_prefix, sys.base_exec_prefix,
                    os.path.dirname(os.path.realpath(sys.executable)), *site.getsitepackages()]
    excluded = [os.path.realpath(path) for path in exclude]
    kept_apart = [home, "/dev", "/proc", os.path.realpath(tempfile.gettempdir())]

    def inside(path, folders):
        return any(path == other or path.startswith(other.rstrip(os.sep) + os.sep) for other in folders)

    folders = []
    for path in installation + _library_folders() + [p for p in sys.path if p not in installation]:
        if not path or not os.path.isdir(path):
            continue
        real = os.path.realpath(path)
        if path not in installation and inside(real, excluded):
            continue
        if any(inside(apart, [real]) for apart in kept_apart):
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
    only to a size-capped tmpfs at `home` and at /dev/shm; as `nobody` when the grader is root."""
    args = ["bwrap", "--unshare-all", "--unshare-user", "--die-with-parent", "--new-session",
            "--cap-drop", "ALL"]
    if _bwrap_takes("--disable-userns"):  # 0.8 and newer: no nested user namespace, no uid 0
        args += ["--disable-userns"]
    sized = _bwrap_takes("--size")  # 0.8 and newer; before, the cgroup's memory caps the tmpfs
    args += (["--size", str(TMPFS_BYTES)] if sized else []) + ["--tmpfs", home, "--dev", "/dev"]
    if sized:  # else /dev/shm stays a folder of the read-only /dev: nothing can be written there
        args += ["--size", str(SHM_BYTES), "--tmpfs", "/dev/shm"]
    args += ["--remount-ro", "/dev", "--proc", "/proc"]
    if os.geteuid() == 0:
        args += ["--uid", str(SANDBOX_IDS[0]), "--gid", str(SANDBOX_IDS[1])]
    args += _system_binds()
    for folder in python_folders(exclude, home):
        args += ["--ro-bind", folder, folder]
    # the root last, once everything is bound on it: its own tmpfs, with no size, stays unwritten
    args += ["--ro-bind", tree, tree, "--remount-ro", "/", "--chdir", home, "--"]
    return args + command


@functools.lru_cache(maxsize=1)
def _bwrap_help() -> str:
    try:
        done = subprocess.run(["bwrap", "--help"], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return ""
    return done.stdout + done.stderr


def _bwrap_takes(option: str) -> bool:
    """Whether this bubblewrap has `option` (its --help lists it)."""
    return option in _bwrap_help().split()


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
    """A cgroup of its own for one worker: its memory and processes capped together, and its
    CPU where the cpu controller can be written. `Cgroup.make()` gives None where none can
    be made (no hierarchy, or not ours to write)."""

    def __init__(self, folders: list[str]):
        self.folders = folders

    @classmethod
    def make(cls, memory: int = MEMORY_LIMIT, processes: int = PROCESS_LIMIT,
             cores: float | None = CPU_CORES) -> Cgroup | None:
        """`cores`: the CPU time it may take together, in cores' worth; None, no CPU cap."""
        name = f"coursekit-{os.getpid()}-{next(_COUNTER)}"
        quota = None if cores is None else int(cores * CPU_PERIOD_US)
        made = []
        try:
            hierarchies = _hierarchies()
            if "unified" not in hierarchies:  # v1: a hierarchy per controller
                settings = {"memory": {"memory.limit_in_bytes": memory},
                            "pids": {"pids.max": processes}}
                for controller, values in settings.items():
                    folder = os.path.join(hierarchies[controller], name)
                    os.mkdir(folder)
                    made.append(folder)
                    for key, value in values.items():
                        _write(os.path.join(folder, key), value)
                if quota is not None and "cpu" in hierarchies:
                    made += _cpu_cap_v1(os.path.join(hierarchies["cpu"], name), quota)
            else:
                folder = os.path.join(hierarchies["unified"], name)
                os.mkdir(folder)
                made.append(folder)
                _write(os.path.join(folder, "memory.max"), memory)
                _write(os.path.join(folder, "pids.max"), processes)
                _write(os.path.join(folder, "memory.swap.max"), 0)
                if quota is not None:
                    try:  # only where the parent hands its children the cpu controller
                        _write(os.path.join(folder, "cpu.max"), f"{quota} {CPU_PERIOD_US}")
                    except OSError:
                        pass
        except (OSError, KeyError, StopIteration, ValueError):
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


def _hierarchies() -> dict[str, str]:
    """The folders this process's cgroups are made in: {controller: folder} for v1's memory,
    pids and cpu hierarchies, or {"unified": folder} where v1 has no memory and pids."""
    with open("/proc/self/cgroup", encoding="ascii") as file:
        entries = [line.rstrip("\n").split(":", 2) for line in file]
    v1 = {controller: path for _, controllers, path in entries
          for controller in controllers.split(",") if controller}
    if "memory" in v1 and "pids" in v1:
        return {controller: os.path.join(CGROUP_ROOT, controller, v1[controller].lstrip("/"))
                for controller in ("memory", "pids", "cpu") if controller in v1}
    path = next(path for _, controllers, path in entries if controllers == "")
    return {"unified": os.path.join(CGROUP_ROOT, path.lstrip("/"))}


def _cpu_cap_v1(folder: str, quota: int) -> list[str]:
    """[folder], made in v1's cpu hierarchy with a quota of `quota` µs per period; [] where
    it cannot be (the memory and pids caps hold without it)."""
    try:
        os.mkdir(folder)
    except OSError:
        return []
    try:
        _write(os.path.join(folder, "cpu.cfs_period_us"), CPU_PERIOD_US)
        _write(os.path.join(folder, "cpu.cfs_quota_us"), quota)
    except OSError:
        _remove(folder)
        return []
    return [folder]


def remove_cgroups(owner: int, wait: float = 2.0):
    """Kill whatever is left in the cgroups that the process `owner` made (named
    coursekit-<owner>-<n>, in every hierarchy), then remove them: what a process killed
    before its sandboxes closed leaves behind. `owner` is this process's child, or this
    process: its cgroups are made beside this process's own."""
    prefix = f"coursekit-{owner}-"
    try:
        parents = set(_hierarchies().values())
    except (OSError, StopIteration, ValueError):
        return
    folders = []
    for parent in parents:
        try:
            folders += [os.path.join(parent, name) for name in os.listdir(parent)
                        if name.startswith(prefix) and name[len(prefix):].isdigit()]
        except OSError:
            pass
    if folders:
        Cgroup(folders).end(wait)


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


# ---- the worker's own limits, set in the worker before the submission runs -----------------
def setuid_problem() -> str | None:
    """None where a worker can limit itself here (resource limits, /proc: Linux), else
    what is missing, in a line."""
    try:
        import resource  # noqa: F401 -- Windows has none
    except ImportError:
        return "this system has no resource limits (Python's resource module)"
    try:
        with open("/proc/self/status", encoding="ascii"):
            pass
    except OSError:  # macOS, the BSDs
        return "this system has no /proc"
    return None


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


def limit_process():
    """No core dumps, no file over FILE_SIZE_LIMIT, as root a cap on the sandbox user's
    processes; and death with the grader's process, even when it is killed."""
    import resource

    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    resource.setrlimit(resource.RLIMIT_FSIZE, (FILE_SIZE_LIMIT, FILE_SIZE_LIMIT))
    if os.geteuid() == 0:  # the limit counts the sandbox user's processes, not root's
        resource.setrlimit(resource.RLIMIT_NPROC, (USER_PROCESS_LIMIT, USER_PROCESS_LIMIT))
    try:
        import ctypes

        ctypes.CDLL(None).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def limit_memory():
    """Cap the address space at what the libraries took plus MEMORY_HEADROOM: a submission
    that allocates without end gets a MemoryError (a failed call), not the machine's memory."""
    import resource

    with open("/proc/self/status", encoding="ascii") as status:
        size = next(int(line.split()[1]) * 1024 for line in status if line.startswith("VmSize:"))
    resource.setrlimit(resource.RLIMIT_AS, (size + MEMORY_HEADROOM, size + MEMORY_HEADROOM))


def become(uid: int, gid: int):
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
