"""The one error type of the command line: bad user input (exit status 2)."""

from __future__ import annotations

import difflib
from collections.abc import Iterable

__all__ = ["InputError", "closest"]


class InputError(Exception):
    """Bad user input: a parameter file, a load specification or an option.

    The message names the offending key or value, where it is (file and line)
    and the rule it breaks; the command line prints it and exits with status 2
    before anything is written.
    """


def closest(name: str, valid: Iterable[str]) -> str:
    """`` (did you mean 'body1.h'?)`` for the nearest valid name, else ``""``."""
    match = difflib.get_close_matches(name, list(valid), n=1, cutoff=0.6)
    return f" (did you mean {match[0]!r}?)" if match else ""
