"""The error types of the command line and the wording helpers of its messages."""

from __future__ import annotations

import difflib
import numbers
from collections.abc import Iterable

__all__ = ["InputError", "BuildError", "closest", "number", "plural"]


class InputError(Exception):
    """Bad user input: a parameter file, a load specification or an option.

    The message names the offending key or value, where it is (file and line)
    and the rule it breaks; the command line prints it and exits with status 2
    before anything is written.
    """


class BuildError(Exception):
    """An FMU could not be built here (no C compiler, a failed compilation).

    The command line prints the message and exits with status 2.
    """


def closest(name: str, valid: Iterable[str]) -> str:
    """`` (did you mean 'body1.h'?)`` for the nearest valid name, else ``""``."""
    match = difflib.get_close_matches(name, list(valid), n=1, cutoff=0.6)
    return f" (did you mean {match[0]!r}?)" if match else ""


def number(value: object) -> str:
    """A number as a message shows it: ``0.004``, never ``np.float64(0.004)``.

    Real numbers (Python or NumPy) give the shortest text that reads back to the
    same double; Booleans ``true``/``false``; anything else its ``repr``.
    """
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        return repr(float(value))
    return repr(value)


def plural(n: int, word: str, many: str | None = None) -> str:
    """``"1 point"``, ``"2 points"`` (``many`` for an irregular plural)."""
    return f"{n} {word if n == 1 else (many or word + 's')}"
