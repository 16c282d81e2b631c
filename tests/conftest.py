"""Fixtures shared by the test files."""
import os
import shutil
import subprocess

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
