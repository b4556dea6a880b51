"""Build the native CartilageContact FMU (model identifier ``CartilageContactNative``).

:func:`build_native_fmu` compiles the C99 sources of this package's ``native/``
folder (package data, :func:`native_source_dir`) with the system C compiler
(``cc``) into ``binaries/<platform>/CartilageContactNative.so`` and packs a
co-simulation FMU that also carries its ``sources/`` (listed in
``<SourceFiles>``), so that FMI tools can compile it for another platform
(``fmpy compile``).  Nothing else is needed at run time: the binary depends on
libc and libm only.

Two headers are generated at build time, so that there is one source of truth:

* ``cc_interface.h`` from :data:`cartilage_contact_fmu.interface.VARIABLES`
  (value references, names, types, start values as exact hexadecimal floats,
  the GUID);
* ``cc_gauss.h``, the Gauss-Legendre nodes and weights of the model package
  (``numpy.polynomial.legendre.leggauss``), as exact hexadecimal floats.

The model description is the pythonfmu FMU's, produced by the same
:func:`cartilage_contact_fmu.model_description.complete_model_description`
from a skeleton of :data:`~cartilage_contact_fmu.interface.VARIABLES`, then
given the native model identifier and capabilities (``canInterpolateInputs``,
``maxOutputDerivativeOrder="1"``, memory management through the host's
callbacks) and ``<SourceFiles>``.  The standard FMI 2.0 headers are taken from
the installed fmpy package (``fmpy/c-code``), not copied into the project.
The build is reproducible: same sources and compiler, byte-identical FMU.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
import uuid
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .fmu_archive import content_guid, write_fmu_zip
from .interface import MODEL_NAME, NATIVE_MODEL_NAME, VARIABLES
from .model_description import complete_model_description

__all__ = [
    "NATIVE_FMU_FILENAME",
    "NATIVE_SOURCES",
    "build_native_fmu",
    "compile_native_library",
    "fmi_headers_dir",
    "native_source_dir",
    "write_generated_headers",
]

#: File name of the native FMU.
NATIVE_FMU_FILENAME = f"{NATIVE_MODEL_NAME}.fmu"
#: Compilation units, in the order given to the compiler and in ``<SourceFiles>``.
NATIVE_SOURCES = ("cc_fmi2.c", "cc_model.c", "cc_field.c")
#: Hand-written headers shipped with the sources.
NATIVE_HEADERS = ("cc_model.h", "cc_field.h")
#: Gauss-Legendre rules used by the model package (``creep_kernel_G`` and
#: ``linear_p0_increment``).
GAUSS_ORDERS = (2, 3, 5, 10, 16)
#: Compiler flags: C99, no fast-math, no FMA contraction (same rounding as the
#: Python model), only the FMI functions exported, no undefined symbols.
CFLAGS = (
    "-std=c99",
    "-O2",
    "-fPIC",
    "-ffp-contract=off",
    "-fvisibility=hidden",
    "-Wall",
    "-Wextra",
    "-Wpedantic",
)
_GUID_NAMESPACE = uuid.UUID("2b9e41a4-6c0d-4d8e-a3f1-7e5c0b9d2a61")
_GUID_PLACEHOLDER = "{00000000-0000-0000-0000-000000000000}"
_LOG_CATEGORIES = (
    ("logStatusWarning", "Warnings (always logged, whatever the debug-logging switch)."),
    ("logStatusDiscard", "Messages with fmi2Discard status (always logged)."),
    ("logStatusError", "Errors (always logged, whatever the debug-logging switch)."),
    ("logStatusFatal", "Messages with fmi2Fatal status (always logged)."),
    ("logAll", "Information messages, logged only with debug logging on."),
)
_DESCRIPTION = (
    "Closed-form contact of two thin biphasic cartilage layers on elliptic-paraboloid bones "
    "(Argatov & Mishuris, arXiv:1009.4490); native C99 implementation, held or linearly "
    "interpolated load input F"
)


def native_source_dir() -> Path:
    """The ``native/`` folder of this package (C sources, shipped as package data,
    so that an installed wheel builds the native FMU as an editable install does)."""
    path = Path(__file__).resolve().parent / "native"
    missing = [name for name in NATIVE_SOURCES + NATIVE_HEADERS if not (path / name).is_file()]
    if missing:
        raise FileNotFoundError(
            f"native C sources {', '.join(missing)} not found in {path} "
            "(package data missing from the installation of cartilage_contact_fmu)"
        )
    return path


def fmi_headers_dir() -> Path:
    """The standard FMI 2.0 headers shipped by fmpy (``fmpy/c-code``)."""
    import fmpy

    path = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (path / "fmi2Functions.h").is_file():
        raise FileNotFoundError(f"fmi2Functions.h not found in {path} (fmpy installation incomplete)")
    return path


def _c_double(value: float) -> str:
    """An exact C99 literal for a double."""
    value = float(value)
    if np.isnan(value):
        return "NAN"
    if np.isinf(value):
        return "INFINITY" if value > 0 else "(-INFINITY)"
    return value.hex()


def _c_identifier(name: str) -> str:
    return re.sub(r"[^0-9A-Za-z]", "_", name).upper()


def _gauss_header() -> str:
    lines = [
        "/* Generated by cartilage_contact_fmu.native_build: Gauss-Legendre nodes and weights",
        " * on [-1, 1] from numpy.polynomial.legendre.leggauss, exact hexadecimal doubles",
        " * (the same numbers as model/cartilage_contact/load_history.py). Do not edit. */",
        "#ifndef CC_GAUSS_H",
        "#define CC_GAUSS_H",
    ]
    for n in GAUSS_ORDERS:
        t, w = np.polynomial.legendre.leggauss(n)
        lines.append(f"static const double CC_GL{n}_T[{n}] = {{{', '.join(_c_double(v) for v in t)}}};")
        lines.append(f"static const double CC_GL{n}_W[{n}] = {{{', '.join(_c_double(v) for v in w)}}};")
    lines.append("#endif")
    return "\n".join(lines) + "\n"


def _interface_header(guid: str) -> str:
    lines = [
        "/* Generated by cartilage_contact_fmu.native_build from",
        " * cartilage_contact_fmu.interface.VARIABLES (value reference = index). Do not edit. */",
        "#ifndef CC_INTERFACE_H",
        "#define CC_INTERFACE_H",
        "#include <math.h>",
        f'#define CC_MODEL_IDENTIFIER "{NATIVE_MODEL_NAME}"',
        f'#define CC_GUID "{guid}"',
        f"#define CC_N_VARIABLES {len(VARIABLES)}u",
    ]
    for vr, v in enumerate(VARIABLES):
        lines.append(f"#define CC_VR_{_c_identifier(v.name)} {vr}u /* {v.name} */")
    for v in VARIABLES:
        if v.start is None:
            continue
        if v.type == "Boolean":
            lines.append(f"#define CC_START_{_c_identifier(v.name)} {1 if v.start else 0}")
        elif v.type == "Integer":
            lines.append(f"#define CC_START_{_c_identifier(v.name)} {int(v.start)}")
        else:
            lines.append(f"#define CC_START_{_c_identifier(v.name)} {_c_double(v.start)} /* {v.start!r} */")
    names = ", ".join(f'"{v.name}"' for v in VARIABLES)
    types = ", ".join(f"'{v.type[0]}'" for v in VARIABLES)
    lines.append(f"static const char *const cc_variable_names[CC_N_VARIABLES] = {{{names}}};")
    lines.append(f"static const char cc_variable_types[CC_N_VARIABLES] = {{{types}}};")
    lines.append("#endif")
    return "\n".join(lines) + "\n"


def write_generated_headers(dest: str | Path, guid: str = _GUID_PLACEHOLDER) -> list[Path]:
    """Write ``cc_gauss.h`` and ``cc_interface.h`` into ``dest``; return their paths."""
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    gauss = dest / "cc_gauss.h"
    gauss.write_text(_gauss_header())
    interface = dest / "cc_interface.h"
    interface.write_text(_interface_header(guid))
    return [gauss, interface]


def _skeleton_description() -> bytes:
    """A bare model description of the interface table, in the form that
    :func:`complete_model_description` completes (as it does pythonfmu's)."""
    root = ET.Element(
        "fmiModelDescription",
        {
            "fmiVersion": "2.0",
            "modelName": MODEL_NAME,
            "guid": _GUID_PLACEHOLDER,
            "generationTool": "cartilage_contact_fmu.native_build",
            "description": _DESCRIPTION,
            "author": "CartilageContact project",
            "license": "MIT",
            "version": "0.1.0",
        },
    )
    ET.SubElement(root, "CoSimulation", {"modelIdentifier": MODEL_NAME})
    categories = ET.SubElement(root, "LogCategories")
    for name, description in _LOG_CATEGORIES:
        ET.SubElement(categories, "Category", {"name": name, "description": description})
    variables = ET.SubElement(root, "ModelVariables")
    for vr, v in enumerate(VARIABLES):
        sv = ET.SubElement(
            variables,
            "ScalarVariable",
            {"name": v.name, "valueReference": str(vr), "causality": v.causality, "variability": v.variability},
        )
        ET.SubElement(sv, v.type)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def native_model_description(guid: str) -> bytes:
    """The model description of the native FMU (see the module docstring)."""
    completed = complete_model_description(_skeleton_description(), guid)
    root = ET.fromstring(completed)  # modelName stays CartilageContact: the same model, another implementation
    cosim = root.find("CoSimulation")
    assert cosim is not None
    cosim.attrib.update(
        {
            "modelIdentifier": NATIVE_MODEL_NAME,
            "needsExecutionTool": "false",
            "canHandleVariableCommunicationStepSize": "true",
            "canInterpolateInputs": "true",
            "maxOutputDerivativeOrder": "1",
            "canRunAsynchronuously": "false",
            "canBeInstantiatedOnlyOncePerProcess": "false",
            "canNotUseMemoryManagementFunctions": "false",
            "canGetAndSetFMUstate": "true",
            "canSerializeFMUstate": "true",
            "providesDirectionalDerivative": "false",
        }
    )
    for old in cosim.findall("SourceFiles"):
        cosim.remove(old)
    files = ET.SubElement(cosim, "SourceFiles")
    for name in NATIVE_SOURCES:
        ET.SubElement(files, "File", {"name": name})
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def compile_native_library(source_dir: str | Path, output: str | Path, cc: str | None = None) -> Path:
    """Compile the sources in ``source_dir`` (hand-written and generated) into
    the shared library ``output`` with the system C compiler.

    Parameters
    ----------
    source_dir : str or Path
        Folder holding :data:`NATIVE_SOURCES`, the headers and the generated headers.
    output : str or Path
        Path of the shared library to write.
    cc : str, optional
        Compiler command (default: ``$CC`` or ``cc``).

    Returns
    -------
    Path
        ``output``.
    """
    source_dir = Path(source_dir)
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    compiler = cc or os.environ.get("CC", "cc")
    if shutil.which(compiler) is None:
        raise RuntimeError(f"C compiler {compiler!r} not found (set CC or install cc)")
    link = ["-shared", "-lm"]
    if os.uname().sysname == "Linux":
        link += ["-Wl,-z,defs"]
    command = [
        compiler,
        *CFLAGS,
        f"-I{source_dir}",
        f"-I{fmi_headers_dir()}",
        *(str(source_dir / name) for name in NATIVE_SOURCES),
        "-o",
        str(output),
        *link,
    ]
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        raise RuntimeError(f"compiling the native FMU failed:\n{' '.join(command)}\n{result.stderr}")
    if result.stderr.strip():
        raise RuntimeError(f"the native sources compile with warnings:\n{result.stderr}")
    return output


def _platform() -> tuple[str, str]:
    import fmpy

    if fmpy.system == "windows":
        raise RuntimeError("build_native_fmu needs a Unix C compiler; on Windows use `fmpy compile` on the FMU")
    return fmpy.platform, fmpy.sharedLibraryExtension


def build_native_fmu(outdir: str | Path, cc: str | None = None) -> Path:
    """Build the native FMU into ``outdir``.

    Parameters
    ----------
    outdir : str or Path
        Output folder (created if missing).
    cc : str, optional
        C compiler command (default: ``$CC`` or ``cc``).

    Returns
    -------
    Path
        ``outdir / "CartilageContactNative.fmu"``.
    """
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    platform, extension = _platform()
    src = native_source_dir()
    with tempfile.TemporaryDirectory(prefix="cartilage_contact_native_") as tmp:
        sources_dir = Path(tmp) / "sources"
        sources_dir.mkdir()
        for name in NATIVE_SOURCES + NATIVE_HEADERS:
            shutil.copyfile(src / name, sources_dir / name)
        write_generated_headers(sources_dir, _GUID_PLACEHOLDER)
        provisional = {f"sources/{p.name}": p.read_bytes() for p in sorted(sources_dir.iterdir())}
        guid = content_guid(_GUID_NAMESPACE, provisional, native_model_description(_GUID_PLACEHOLDER))
        write_generated_headers(sources_dir, guid)
        library = compile_native_library(sources_dir, Path(tmp) / f"{NATIVE_MODEL_NAME}{extension}", cc=cc)
        entries = {f"sources/{p.name}": p.read_bytes() for p in sorted(sources_dir.iterdir())}
        entries[f"binaries/{platform}/{NATIVE_MODEL_NAME}{extension}"] = library.read_bytes()
    entries["modelDescription.xml"] = native_model_description(guid)
    dest = outdir / NATIVE_FMU_FILENAME
    write_fmu_zip(dest, entries)
    return dest
