"""A non-editable install (``pip install .``, a wheel) carries everything the
packages need at run time: setuptools' ``build_py`` (the step that fills a wheel)
is run on a copy of the packages and ``pyproject.toml``, and every file of the
source packages, Python or not (the C sources of the native FMU, the presets),
must be in its output."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from cartilage_contact_fmu.native_build import NATIVE_HEADERS, NATIVE_SOURCES, native_source_dir

ROOT = Path(__file__).resolve().parents[1]
#: Installed package -> its folder in the source tree (``[tool.setuptools] package-dir``).
PACKAGES = {
    "cartilage_contact": "model/cartilage_contact",
    "cartilage_contact_fmu": "fmu_src/cartilage_contact_fmu",
    "cartilage_contact_cli": "cli/cartilage_contact_cli",
}


def _files(root: Path) -> set[str]:
    return {
        p.relative_to(root).as_posix()
        for p in root.rglob("*")
        if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc"
    }


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> tuple[Path, str]:
    """``build_py`` output folder and its stderr."""
    src = tmp_path_factory.mktemp("src")
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copyfile(ROOT / name, src / name)
    for folder in PACKAGES.values():
        shutil.copytree(ROOT / folder, src / folder, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    out = tmp_path_factory.mktemp("build_lib")
    command = [sys.executable, "-c", "from setuptools import setup; setup()", "-q", "build_py", "--build-lib", str(out)]
    result = subprocess.run(command, cwd=src, capture_output=True, text=True)
    assert result.returncode == 0, f"{' '.join(command)}\n{result.stdout}\n{result.stderr}"
    return out, result.stderr


def test_native_sources_are_in_the_package():
    folder = native_source_dir()
    package = ROOT / PACKAGES["cartilage_contact_fmu"]
    assert folder.is_relative_to(package), f"native sources at {folder}, outside the package {package}"
    for name in NATIVE_SOURCES + NATIVE_HEADERS:
        assert (folder / name).is_file(), f"{name} missing from {folder}"


@pytest.mark.parametrize("package", sorted(PACKAGES))
def test_build_carries_every_file_of_the_package(built, package):
    out, _ = built
    missing = sorted(_files(ROOT / PACKAGES[package]) - _files(out / package))
    assert not missing, f"files of {package} missing from the build (see [tool.setuptools.package-data]): {missing}"


def test_data_folders_are_declared_packages(built):
    # setuptools ships undeclared data sub-folders only with a deprecation warning (to be dropped)
    _, stderr = built
    assert "as data is deprecated" not in stderr, stderr


def test_build_fmu_script_without_a_c_compiler_says_so(tmp_path):
    """``python build_fmu.py`` without a C compiler on PATH: a message naming the compiler and
    exit status 2, no traceback (issue 12, item 2)."""
    root = Path(__file__).resolve().parent.parent
    env = dict(os.environ, PATH=str(tmp_path / "nothing"))
    env.pop("CC", None)
    r = subprocess.run(
        [sys.executable, str(root / "build_fmu.py"), "--outdir", str(tmp_path / "out")],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr and "C compiler" in r.stderr, r.stderr
