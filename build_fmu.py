"""Build the CartilageContact FMU(s): ``python build_fmu.py [--outdir DIR]``.

Writes ``DIR/CartilageContact.fmu`` (default ``dist/``) and any other FMU
:func:`cartilage_contact_fmu.build.build_all` knows, and prints their paths.  A build
that fails (no C compiler on PATH, say) prints the reason and exits with status 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent
# usable from a plain checkout too (the project is normally installed)
for _src in (ROOT / "model", ROOT / "fmu_src"):
    if str(_src) not in sys.path:
        sys.path.append(str(_src))

from cartilage_contact_fmu.build import build_all  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--outdir", default="dist", type=Path, help="output folder (default: dist/)")
    args = parser.parse_args(argv)
    try:
        built = build_all(args.outdir)
    except (RuntimeError, OSError) as exc:  # no C compiler, compiler errors, unwritable folder
        print(f"build_fmu.py: error: {exc}", file=sys.stderr)
        return 2
    for kind, path in built.items():
        print(f"{kind}: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
