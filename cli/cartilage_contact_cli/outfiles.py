"""Output files of the command line: written whole or not at all.

:func:`atomic_output` writes to a temporary file next to the target (same folder,
so the final rename is atomic) and renames it when complete.  The file gets the
mode of any file the user creates (``0666`` less the umask, ``0644`` usually).  A
failure, Ctrl-C or a SIGTERM (:func:`install_signal_handlers` turns it into an
exception) removes the temporary file; :func:`remove_pending` is the last resort
at exit.
"""

from __future__ import annotations

import atexit
import os
import signal
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TextIO

__all__ = ["atomic_output", "Terminated", "install_signal_handlers", "remove_pending"]

_PENDING: set[Path] = set()


class Terminated(BaseException):
    """The process received SIGTERM or SIGHUP (exit status ``128 + signum``)."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def _raise_terminated(signum: int, frame) -> None:
    raise Terminated(signum)


def install_signal_handlers() -> None:
    """Turn SIGTERM and SIGHUP into :class:`Terminated`, so that ``finally`` blocks run
    (temporary files are removed) before the command exits."""
    for name in ("SIGTERM", "SIGHUP"):
        signum = getattr(signal, name, None)
        if signum is not None and signal.getsignal(signum) in (signal.SIG_DFL, None):
            signal.signal(signum, _raise_terminated)


def remove_pending() -> None:
    """Delete every temporary file :func:`atomic_output` has not finished."""
    for tmp in list(_PENDING):
        try:
            tmp.unlink()
        except FileNotFoundError:
            pass
        _PENDING.discard(tmp)


atexit.register(remove_pending)


@contextmanager
def atomic_output(path: Path) -> Iterator[TextIO]:
    """A text file handle whose content appears at ``path`` only when the block ends
    without an exception (UTF-8, ``\\n`` line ends)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    _PENDING.add(tmp)
    try:
        with open(tmp, "w", encoding="utf-8", newline="") as handle:
            yield handle
        os.replace(tmp, path)
    finally:
        try:
            tmp.unlink()
        except FileNotFoundError:
            pass
        _PENDING.discard(tmp)
