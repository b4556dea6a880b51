"""Reproducible FMU archives, shared by the pythonfmu and the native build.

Both FMUs get a GUID derived from their content (a UUID 5 of a SHA-256 over
every file and the model description written with a placeholder GUID) and a
zip with fixed timestamps and permissions, entries in sorted order after
``modelDescription.xml``: building the same sources twice gives byte-identical
FMUs.
"""

from __future__ import annotations

import hashlib
import uuid
import zipfile
from pathlib import Path

__all__ = ["content_guid", "write_fmu_zip"]

_ZIP_DATE = (1980, 1, 1, 0, 0, 0)


def content_guid(namespace: uuid.UUID, entries: dict[str, bytes], description: bytes) -> str:
    """``{uuid5}`` of the files ``entries`` and the model ``description`` (without its GUID)."""
    digest = hashlib.sha256()
    for name in sorted(entries):
        digest.update(name.encode() + b"\0" + hashlib.sha256(entries[name]).digest())
    digest.update(b"modelDescription.xml\0" + hashlib.sha256(description).digest())
    return "{" + str(uuid.uuid5(namespace, digest.hexdigest())) + "}"


def write_fmu_zip(path: Path, entries: dict[str, bytes]) -> None:
    """Write ``entries`` (archive name -> bytes) to the FMU ``path``, atomically."""
    tmp = path.with_suffix(".fmu.part")
    with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name in ["modelDescription.xml"] + sorted(n for n in entries if n != "modelDescription.xml"):
            info = zipfile.ZipInfo(name, date_time=_ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            mode = 0o755 if name.startswith("binaries/") else 0o644
            info.external_attr = (0o100000 | mode) << 16
            zf.writestr(info, entries[name])
    tmp.replace(path)
