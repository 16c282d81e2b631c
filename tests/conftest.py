"""Fixtures shared by the test files."""
import contextlib
import io
import os
import runpy
import re
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass

import numpy as np
import pytest

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")  # as the scripts set it, before TensorFlow loads

import carlo  # noqa: E402
from utils import goals, obs_sizes  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHIPPED_POLICIES = os.path.join(ROOT, "policies")


# ---- every core, with pytest-xdist -----------------------------------------------------
@pytest.hookimpl(tryfirst=True)  # before pytest-xdist reads the number of workers
def pytest_cmdline_main(config):
    """With pytest-xdist installed, run on every core (`-n auto`), each `xdist_group` in one
    worker (`--dist loadgroup`), unless -n is given; `-n 0` or `-p no:xdist` runs serially."""
    if (config.pluginmanager.hasplugin("xdist") and config.option.numprocesses is None
            and not hasattr(config, "workerinput")):
        config.option.numprocesses = "auto"
        if config.option.dist == "no":
            config.option.dist = "loadgroup"


@pytest.hookimpl(optionalhook=True)
def pytest_configure_node(node):
    """A worker parses the command line, not the options set above: tell it the mode."""
    node.workerinput["loadgroup"] = node.config.getoption("dist") == "loadgroup"


def pytest_configure(config):
    if getattr(config, "workerinput", {}).get("loadgroup"):
        config.option.loadgroup = True  # the worker then names each test's group


def pytest_collection_modifyitems(config, items):
    """Across workers, the slow tests go out first, so that the quick ones fill the gaps at
    the end rather than one long test keeping a core busy after the rest are done."""
    if hasattr(config, "workerinput"):
        items.sort(key=lambda item: item.get_closest_marker("slow") is None)  # a stable sort


def _window_tools_missing() -> str | None:
    missing = [tool for tool in ("Xvfb", "xdotool") if shutil.which(tool) is None]
    if missing:
        return (f"{' and '.join(missing)} not installed (Debian: apt-get install xvfb "
                "xdotool): the real-window test cannot run")
    try:
        import tkinter  # noqa: F401
    except ImportError:
        return "tkinter is missing (Debian: apt-get install python3-tk): no TkAgg window"
    return None


@contextlib.contextmanager
def xvfb_server():
    """An Xvfb display of its own (":N") for as long as the block runs; the test is skipped
    where Xvfb, xdotool or tkinter are missing."""
    reason = _window_tools_missing()
    if reason:
        pytest.skip(reason)
    read_end, write_end = os.pipe()
    server = subprocess.Popen(["Xvfb", "-displayfd", str(write_end), "-screen", "0",
                               "800x800x24", "-nolisten", "tcp"], pass_fds=[write_end],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(write_end)
    with os.fdopen(read_end) as pipe:  # Xvfb writes the display number it picked
        number = pipe.readline().strip()
    if not number:
        server.kill()
        server.wait()
        pytest.skip("Xvfb did not start a display")
    try:
        yield f":{number}"
    finally:
        server.terminate()
        server.wait(timeout=10)


@pytest.fixture
def xvfb_display():
    with xvfb_server() as display:
        yield display


# ---- driving a real window (under the xvfb_display fixture) ---------------------------
def headless_env() -> dict:
    """The environment without a display, for scripts that must run headless."""
    return {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}


def xdotool(display, *args, timeout=60):
    return subprocess.run(["xdotool", *args], env={**os.environ, "DISPLAY": display},
                          capture_output=True, text=True, timeout=timeout, check=True).stdout


def wait_for_line(path, pattern: str, proc, timeout: float):
    """Wait until the file `path` (the script's stdout) holds a line matching `pattern`."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if any(re.fullmatch(pattern, line) for line in path.read_text().splitlines()):
            return
        if proc.poll() is not None:
            break
        time.sleep(0.1)
    raise AssertionError(f"no line {pattern!r} within {timeout} s; it printed:\n"
                         f"{path.read_text()[-2000:]}")


def focus_window(display, name: str, proc, timeout: float) -> str:
    """Find the window titled `name` and give it the keyboard focus; fail at once, with the
    process's stderr, if the process ends before its window appears."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise AssertionError(f"exited with {proc.returncode} before its window opened:\n"
                                 f"{proc.stderr.read()[-2000:]}")
        found = subprocess.run(["xdotool", "search", "--name", name],
                               env={**os.environ, "DISPLAY": display},
                               capture_output=True, text=True, timeout=20).stdout.split()
        if found:
            xdotool(display, "windowfocus", "--sync", found[0])
            return found[0]
        time.sleep(0.2)
    raise AssertionError(f"no window {name!r} within {timeout} s")


def hold_key_until_exit(display, proc, window: str, key: str, focus_timeout: float,
                        timeout: float) -> tuple[str, str]:
    """Focus `proc`'s window titled `window`, hold `key` down until the process exits (or
    `timeout` passes; then it is killed), release the key; the process's (stdout, stderr)."""
    try:
        focus_window(display, window, proc, timeout=focus_timeout)
        xdotool(display, "keydown", key)
        return proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        subprocess.run(["xdotool", "keyup", key], env={**os.environ, "DISPLAY": display},
                       capture_output=True, timeout=20)


# ---- running the scripts, and goal policies for them -----------------------------------
def run_script(*args, env=None, timeout=300):
    """Run a script of the repository in a process of its own (its path relative to the
    root, then its arguments): for what needs a real process, such as an error that must
    come before TensorFlow loads. Everything else runs in this process (`run_main`)."""
    return subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, text=True,
                          env=env, timeout=timeout)


@dataclass
class Ran:
    """What a script run in-process did, named as subprocess.CompletedProcess names it."""
    returncode: int
    stdout: str
    stderr: str


def run_main(*command, cwd=ROOT, env=None) -> Ran:
    """Run a script in this process as `python SCRIPT ARGS...` would: `run_main("play.py",
    "--scenario", "x")`, or a module, `run_main("-m", "bench.hold_up", ...)`; what it
    writes to sys.stdout and sys.stderr is captured, and SystemExit gives the exit status.
    Without a display (DISPLAY and WAYLAND_DISPLAY unset, matplotlib's Agg) and in the
    repository's root unless `cwd` says otherwise; `env` holds variables to set for the
    run. TensorFlow is then imported once per test process, not once per run."""
    module = command[0] == "-m"
    target, args = (command[1], command[2:]) if module else (command[0], command[1:])
    path = target if module else os.path.join(ROOT, target)
    out, err = io.StringIO(), io.StringIO()
    code = 0
    with pytest.MonkeyPatch.context() as patch, \
            contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        for name in ("DISPLAY", "WAYLAND_DISPLAY"):
            patch.delenv(name, raising=False)
        patch.setenv("MPLBACKEND", "Agg")
        for name, value in (env or {}).items():
            patch.setenv(name, value)
        patch.chdir(cwd)
        patch.setattr(sys, "argv", [path, *map(str, args)])
        try:
            if module:
                runpy.run_module(target, run_name="__main__", alter_sys=True)
            else:
                runpy.run_path(path, run_name="__main__")
        except SystemExit as end:
            if isinstance(end.code, str):  # sys.exit("message"), as Python reports it
                print(end.code, file=sys.stderr)
            code = 1 if isinstance(end.code, str) else (end.code or 0)
    return Ran(code, out.getvalue(), err.getvalue())


def shipped(scenario: str, policy_dir: str = SHIPPED_POLICIES) -> bool:
    return all(os.path.exists(os.path.join(policy_dir, f"{scenario}_{g}_ILDIST.keras"))
               for g in goals[scenario])


def make_standin_policies(policy_dir: str, scenario: str, driver: str = "expert",
                          episodes: int = 30, epochs: int = 25):
    """Small ILDIST networks fitted briefly to a simulated driver's episodes, saved where
    policy_files.policy_path puts them: for the tests, where no trained policies ship."""
    import keras
    from keras import ops

    from hri import policy_files
    from carlo.drivers import make_driver

    keras.utils.set_random_seed(0)
    for g, name in enumerate(goals[scenario]):
        env = carlo.CarloVectorEnv(scenario, num_envs=episodes, goal=g)
        obs, _ = env.reset(seed=500 + 100 * g)
        drive = make_driver(driver, scenario, np.full(episodes, g), np.random.default_rng(g))
        running, x, y = np.ones(episodes, dtype=bool), [], []
        while running.any():
            actions = drive.act(obs)
            x.append(obs[running]), y.append(actions[running])
            obs, _, terminated, truncated, _ = env.step(actions)
            running &= ~(terminated | truncated)
        x, y = np.concatenate(x).astype("float32"), np.concatenate(y).astype("float32")
        inputs = keras.Input((obs_sizes[scenario],))
        normalize = keras.layers.Normalization()
        normalize.adapt(x)
        hidden = keras.layers.Dense(32, activation="tanh")(normalize(inputs))
        mean = keras.layers.Dense(2)(hidden)
        raw = keras.layers.Dense(3)(hidden)
        l11, l21, l22 = ops.softplus(raw[:, :1]) + 1e-2, raw[:, 1:2], ops.softplus(raw[:, 2:]) + 1e-2
        s12 = l11 * l21
        model = keras.Model(inputs, ops.concatenate(
            [mean, l11 * l11, s12, s12, l21 * l21 + l22 * l22], axis=1))

        def nll(target, output):
            s11, s12, s22 = output[:, 2], output[:, 3], output[:, 5]
            det = s11 * s22 - s12 * s12
            d1, d2 = target[:, 0] - output[:, 0], target[:, 1] - output[:, 1]
            return ops.mean(0.5 * (s22 * d1 * d1 - 2 * s12 * d1 * d2 + s11 * d2 * d2) / det
                            + 0.5 * ops.log(det))

        model.compile(optimizer=keras.optimizers.Adam(3e-3), loss=nll)
        model.fit(x, y, batch_size=512, epochs=epochs, verbose=0, shuffle=False)
        os.makedirs(policy_dir, exist_ok=True)
        model.save(policy_files.policy_path(policy_dir, scenario, name, "ILDIST"))


# ---- an interpreter only root may reach (as one under a root-only home) ------------------
def locked_python(folder) -> tuple[str, list[str]] | None:
    """(the interpreter, the command prefix that runs it) with this interpreter's
    installation bound under `folder`/home, a folder of mode 0700, in a mount namespace of
    the command's own; None where that cannot be made (not root, or no unshare). In a
    virtual environment, the interpreter is the base installation's, bound there, run as a
    virtual environment of the same packages: `folder`/home/venv, its pyvenv.cfg naming the
    bound installation and its lib/ the environment's own, bound."""
    if os.geteuid() != 0 or shutil.which("unshare") is None:
        return None
    home = os.path.join(str(folder), "home")
    python = os.path.join(home, "python")
    os.makedirs(python)
    os.chmod(home, 0o700)
    installation = os.path.realpath(sys.base_prefix)
    # a venv's sys.executable links (or is a copy) outside it: run the base's own binary
    binary = os.path.realpath(getattr(sys, "_base_executable", sys.executable))
    interpreter = os.path.join(python, os.path.relpath(binary, installation))
    binds = [(installation, python)]
    if sys.prefix != sys.base_prefix:
        venv = os.path.join(home, "venv")
        os.makedirs(os.path.join(venv, "bin"))
        os.makedirs(os.path.join(venv, "lib"))
        with open(os.path.join(sys.prefix, "pyvenv.cfg"), encoding="utf-8") as file:
            settings = [line for line in file if not line.startswith(("home ", "home="))]
        with open(os.path.join(venv, "pyvenv.cfg"), "w", encoding="utf-8") as file:
            file.writelines([f"home = {os.path.dirname(interpreter)}\n", *settings])
        os.symlink(interpreter, os.path.join(venv, "bin", os.path.basename(interpreter)))
        binds.append((os.path.join(os.path.realpath(sys.prefix), "lib"), os.path.join(venv, "lib")))
        interpreter = os.path.join(venv, "bin", os.path.basename(interpreter))
    mounts = " && ".join(f'mount --bind "{source}" "{target}"' for source, target in binds)
    command = ["unshare", "--mount", "--propagation", "private", "sh", "-c", f'{mounts} && exec "$@"', "sh"]
    return interpreter, command


def check_outcomes(folder, checks: str) -> dict:
    """Run the checks written in `checks` (a test file's text, in `folder`) with the grader's
    report plugin, as a grade runs a group: {test name: its outcome}. They must fail."""
    import json

    path = os.path.join(str(folder), "test_checks.py")
    with open(path, "w", encoding="utf-8") as file:
        file.write(checks)
    out = os.path.join(str(folder), "outcomes.json")
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "no:xdist",
                           "-p", "coursekit.checks.report", "-o", "addopts=", "--rootdir", str(folder),
                           "--report-json", out, path], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 1, done.stdout[-1000:]
    with open(out, encoding="utf-8") as file:
        return {key.split("::")[-1]: value for key, value in json.load(file).items()}


def mutated(tree, name: str, old: str, new: str):
    """Replace `old`, which must appear once, by `new` in the file `name` of `tree`."""
    path = os.path.join(tree, name)
    with open(path, encoding="utf-8") as file:
        text = file.read()
    assert text.count(old) == 1, (name, old)
    with open(path, "w", encoding="utf-8") as file:
        file.write(text.replace(old, new))


@pytest.fixture(scope="module")
def workspace():
    """A folder of the test module's own that the sandbox user may pass through (0755)."""
    import tempfile

    path = tempfile.mkdtemp(prefix="coursekit-test-")
    os.chmod(path, 0o755)
    yield path
    shutil.rmtree(path, ignore_errors=True)
