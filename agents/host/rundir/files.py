"""Writing a run's files so that a fault loses nothing already written: whole-file replaces, whole-line appends,
and ``RunWriteError``, which names the file and the system's reason."""

from __future__ import annotations

import os


class RunWriteError(Exception):
    """A file of a run could not be written: ``path``, the system's ``reason``, what is kept (``after``)."""

    def __init__(self, path: str, reason: str, after: str = ""):
        super().__init__(path, reason, after)
        self.path, self.reason, self.after = path, reason, after

    def __str__(self) -> str:
        return f"cannot write {self.path}: {self.reason}" + (f"; {self.after}" if self.after else "")


def os_reason(e: BaseException):
    """The system's reason for a failed write: an OSError's, or the OS error code in TensorStore's message, of
    ``e`` or its causes; None if none."""
    import re

    while e is not None:
        if isinstance(e, OSError):
            return e.strerror or (os.strerror(e.errno) if e.errno else str(e))
        code = re.search(r"os_error_code='?(\d+)", str(e))
        if code:
            return os.strerror(int(code.group(1)))
        e = e.__cause__ or e.__context__
    return None


def write_file(path: str, text: str) -> None:
    """Write ``text`` to ``path`` atomically (a temporary file, then a rename); RunWriteError if it cannot."""
    try:
        with open(path + ".tmp", "w", newline="") as f:
            f.write(text)
        os.replace(path + ".tmp", path)
    except OSError as e:
        raise RunWriteError(e.filename or path, os_reason(e)) from None


def append_text(path: str, text: str) -> None:
    """Append ``text`` in one write call (a killed process leaves whole lines); RunWriteError if it cannot."""
    data = memoryview(text.encode())
    try:
        fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            while data:
                data = data[os.write(fd, data) :]
        finally:
            os.close(fd)
    except OSError as e:
        raise RunWriteError(path, os_reason(e)) from None
