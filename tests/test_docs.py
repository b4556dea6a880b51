"""The repository stands alone: every file path its docs and code cite exists in it, and
nothing points outside it (the design notes and the shared folder the project was
started from are not part of the repository)."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
#: Top-level folders a citation starts with (``img/`` is relative to ``docs/``).
TOP = ("docs", "examples", "tests", "benchmarks", "cli", "model", "fmu_src", "crosscheck", ".ci")
#: Folders the code writes into when it runs, cited as destinations, not shipped.
GENERATED = ("examples/out", "out/", "dist/")
SUFFIXES = (".md", ".py", ".toml", ".txt", ".c", ".h", ".cfg", ".yml", ".yaml", ".opt")
# written in two pieces, so that this file does not cite them itself
FORBIDDEN = ("DESIGN" + ".md", ".." + "/shared", "work/" + "shared")

_TOPS = "|".join(re.escape(t) for t in TOP)
PATH_RE = re.compile(rf"(?<![\w./-])((?:{_TOPS}|img)/[A-Za-z0-9_./+*-]*[A-Za-z0-9_*])")
LINK_RE = re.compile(r"\]\(([^)\s#]+)(?:#[^)]*)?\)")


def _tracked() -> list[Path]:
    out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    files = [ROOT / p for p in out.split("\0") if p]
    return [p for p in files if p.suffix in SUFFIXES and p.is_file()]


def _exists(token: str, citing: Path) -> bool:
    token = token.rstrip(".")
    for base in (ROOT, citing.parent, ROOT / "docs"):
        if "*" in token:  # a pattern (tests/data/unloading/approach_drop*.csv): something must match it
            if any(base.glob(token)):
                return True
            continue
        candidate = base / token
        if candidate.exists():
            return True
        # module.CONSTANT (tests/fmu_runner.DIFFERENCES): the module is the cited file
        stem, dot, attr = token.rpartition(".")
        if dot and attr.isidentifier() and (base / f"{stem}.py").is_file():
            return True
    return False


def _skipped(token: str) -> bool:
    if any(token.startswith(g) or f"/{g}" in token for g in GENERATED):
        return True
    if token.endswith("_") or re.search(r"\b[A-Z]{3,}\b", Path(token).stem):
        return True  # a prefix (tests/test_fmu_*) or a placeholder (tests/data/unloading/CASE.csv)
    return False


def _citations() -> list[tuple[Path, int, str]]:
    found = []
    for path in _tracked():
        if path == Path(__file__).resolve():
            continue
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue
        for lineno, line in enumerate(text.splitlines(), 1):
            tokens = PATH_RE.findall(line)
            if path.suffix == ".md":
                tokens += [t for t in LINK_RE.findall(line) if "://" not in t and not t.startswith("mailto:")]
            found += [(path, lineno, t) for t in tokens]
    return found


def test_the_scan_finds_citations():
    tokens = {t for _, _, t in _citations()}
    assert "docs/readme_cli.md" in tokens and "img/cli_sweep.png" in tokens, "the scanner reads the docs"


def test_every_cited_path_exists():
    missing = [f"{p.relative_to(ROOT)}:{n}: {t}" for p, n, t in _citations() if not _skipped(t) and not _exists(t, p)]
    assert not missing, "cited but not in the repository:\n" + "\n".join(missing)


@pytest.mark.parametrize("needle", FORBIDDEN)
def test_nothing_points_outside_the_repository(needle):
    hits = []
    for path in _tracked():
        if path == Path(__file__).resolve():
            continue
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue
        hits += [f"{path.relative_to(ROOT)}:{n}" for n, line in enumerate(text.splitlines(), 1) if needle in line]
    assert not hits, f"{needle!r} cited in: {', '.join(hits)}"
