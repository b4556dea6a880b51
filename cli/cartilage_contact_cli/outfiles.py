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

__all__ = [
    "atomic_output",
    "Terminated",
    "install_signal_handlers",
    "remove_pending",
    "deferred_signals",
    "check_signals",
]

_PENDING: set[Path] = set()
_DEFER = {"depth": 0, "received": None}


class Terminated(BaseException):
    """The process received SIGTERM or SIGHUP (exit status ``128 + signum``)."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def _raise(signum: int) -> None:
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise Terminated(signum)


def _handler(signum: int, frame) -> None:
    if _DEFER["depth"] > 0:
        _DEFER["received"] = signum  # raised by check_signals, outside the FMU
        return
    _raise(signum)


def install_signal_handlers() -> None:
    """Turn SIGINT into :class:`KeyboardInterrupt`, SIGTERM and SIGHUP into
    :class:`Terminated`, so that ``finally`` blocks run (temporary files are removed)
    before the command exits; inside :func:`deferred_signals` they wait for
    :func:`check_signals`."""
    for name in ("SIGINT", "SIGTERM", "SIGHUP"):
        signum = getattr(signal, name, None)
        if signum is not None and signal.getsignal(signum) in (signal.SIG_DFL, signal.default_int_handler, None):
            signal.signal(signum, _handler)


@contextmanager
def deferred_signals() -> Iterator[None]:
    """Hold Ctrl-C and SIGTERM while the block runs code that must not be interrupted in
    the middle (a pythonfmu FMU runs its Python code in this interpreter: an exception
    raised there would put it in the fatal state); :func:`check_signals` raises them
    at safe points, and the end of the block does."""
    _DEFER["depth"] += 1
    try:
        yield
    finally:
        _DEFER["depth"] -= 1
    check_signals()


def check_signals() -> None:
    """Raise the signal :func:`deferred_signals` held, if one came."""
    signum = _DEFER["received"]
    if signum is not None:
        _DEFER["received"] = None
        _raise(signum)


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
