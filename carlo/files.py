"""Writing files so that nothing is lost: a reader sees the old file or the new one."""
from __future__ import annotations

import errno
import os
import tempfile

import numpy as np


def write_atomically(path: str, write, suffix: str = ".tmp") -> str:
    """Call write(temporary path) in `path`'s folder, then rename the result onto `path`.

    `suffix` ends the temporary name (some writers pick the format from it). The file gets
    the usual permissions of a new file (mkstemp's would be private). Returns `path`.
    """
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=folder, prefix=f".{os.path.basename(path)}.",
                                         suffix=suffix)
    os.close(handle)
    _being_written.add(temporary)
    try:
        write(temporary)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temporary, 0o666 & ~umask)
        os.replace(temporary, path)
    finally:
        _being_written.discard(temporary)
        if os.path.exists(temporary):
            os.remove(temporary)
    return path


_being_written: set = set()  # write_atomically's temporary files not yet renamed


def remove_partial_files():
    """Remove the temporary files that write_atomically is writing now: for a process about
    to end at once (os._exit), which runs no `finally`, so that it leaves no half-written
    file behind."""
    for temporary in list(_being_written):
        try:
            os.remove(temporary)
        except OSError:  # renamed or removed meanwhile
            pass


def check_writable(folder: str):
    """Raise the OSError (PermissionError, NotADirectoryError, ...) that writing a file in
    `folder` would raise, at once rather than after the work that the file keeps. A folder
    not yet there is checked at its nearest existing parent, where write_atomically would
    make it; nothing is made, and the trial file, anonymous where the system allows, is gone
    when this returns."""
    existing = os.path.abspath(folder)
    while not os.path.lexists(existing):
        existing = os.path.dirname(existing)
    if not os.path.isdir(existing):
        raise NotADirectoryError(errno.ENOTDIR, os.strerror(errno.ENOTDIR), existing)
    with tempfile.TemporaryFile(dir=existing):
        pass


def save_figure(figure, path: str, dpi: int = 100) -> str:
    """Save a matplotlib figure as a PNG at `path`, atomically. Returns `path`."""
    return write_atomically(path, lambda temporary: figure.savefig(temporary, format="png", dpi=dpi),
                            ".png")


def save_array(path: str, array) -> str:
    """np.save to a temporary file beside `path`, then a rename: a reader sees the old
    array or the new one, never half of one. Returns `path`."""
    return write_atomically(path, lambda temporary: np.save(temporary, array), ".npy")
