"""``cartilage-contact build`` and ``--help`` of every subcommand."""

from __future__ import annotations

from pathlib import Path

import pytest
from fmpy import read_model_description

pytest_plugins = ("cli_fixtures",)


def test_build_writes_the_fmus(cli, tmp_path):
    r = cli("build", "--outdir", "dist")
    assert r.returncode == 0, r.stderr
    paths = dict(line.split(": ", 1) for line in r.stdout.strip().splitlines())
    assert Path(paths["python"]).name == "CartilageContact.fmu"
    md = read_model_description(str(tmp_path / "dist" / "CartilageContact.fmu"))
    assert md.modelName == "CartilageContact" and md.coSimulation is not None
    for kind, path in paths.items():
        assert (tmp_path / path).is_file() or Path(path).is_file(), f"{kind}: {path}"


@pytest.mark.parametrize("command", ["", "build", "simulate", "field", "sweep", "presets"])
def test_help(cli, command):
    r = cli(*([command] if command else []), "--help")
    assert r.returncode == 0, r.stderr
    assert "usage: cartilage-contact" in r.stdout
