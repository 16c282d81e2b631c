"""Fixtures shared by the test files."""
import os
import shutil
import subprocess
import time

import pytest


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


@pytest.fixture
def xvfb_display():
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
    yield f":{number}"
    server.terminate()
    server.wait(timeout=10)


# ---- driving a real window (under the xvfb_display fixture) ---------------------------
def headless_env() -> dict:
    """The environment without a display, for scripts that must run headless."""
    return {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}


def xdotool(display, *args, timeout=60):
    return subprocess.run(["xdotool", *args], env={**os.environ, "DISPLAY": display},
                          capture_output=True, text=True, timeout=timeout, check=True).stdout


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
