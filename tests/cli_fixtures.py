"""Fixtures of the command-line tests (a pytest plugin: ``pytest_plugins = ("cli_fixtures",)``).

``cli(*args)`` runs ``python -m cartilage_contact_cli`` as a subprocess in the test's
``tmp_path`` with a private FMU cache shared by the session.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def cli_cache(tmp_path_factory) -> Path:
    """One FMU cache folder for the whole session (the FMU is built once)."""
    return tmp_path_factory.mktemp("cli_cache")


@pytest.fixture
def cli(cli_cache, tmp_path):
    """``cli(*args)`` runs the command line in ``tmp_path``; returns the CompletedProcess."""

    def run(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
        env = dict(os.environ, CARTILAGE_CONTACT_CACHE=str(cli_cache))
        return subprocess.run(
            [sys.executable, "-m", "cartilage_contact_cli", *map(str, args)],
            cwd=tmp_path,
            env=env,
            capture_output=True,
            text=True,
            timeout=timeout,
        )

    return run
