"""The native FMU in a Python-free C host: dlopen(RTLD_NOW), a step load, and
bad input reported through the logger without debug logging (issue 3)."""

from __future__ import annotations

import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from native_reference import centre_pressure, constants, geometry
from numpy.testing import assert_allclose

ROOT = Path(__file__).resolve().parents[1]
HOST_SOURCE = ROOT / "fmu_src" / "cartilage_contact_fmu" / "native" / "host" / "cc_host.c"

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="needs the system C compiler cc")


@pytest.fixture(scope="module")
def native_binary(fmus, tmp_path_factory) -> tuple[Path, str]:
    """(path of the extracted shared library, GUID of the FMU)."""
    folder = tmp_path_factory.mktemp("native_unzipped")
    with zipfile.ZipFile(fmus["native"]) as zf:
        zf.extractall(folder)
        guid = re.search(r'guid="([^"]+)"', zf.read("modelDescription.xml").decode()).group(1)
    return folder / "binaries" / "linux64" / "CartilageContactNative.so", guid


@pytest.fixture(scope="module")
def host(tmp_path_factory) -> Path:
    from cartilage_contact_fmu.native_build import fmi_headers_dir

    exe = tmp_path_factory.mktemp("host") / "cc_host"
    subprocess.run(
        ["cc", "-std=c99", "-O2", f"-I{fmi_headers_dir()}", str(HOST_SOURCE), "-o", str(exe), "-ldl"],
        check=True,
    )
    return exe


def run_host(host: Path, binary: tuple[Path, str], *args: str) -> str:
    result = subprocess.run([str(host), str(binary[0]), binary[1], *args], capture_output=True, text=True)
    assert result.returncode == 0, f"C host failed ({result.returncode}): {result.stderr}{result.stdout}"
    return result.stdout


def test_binary_depends_on_libc_and_libm_only(native_binary):
    out = subprocess.run(["ldd", str(native_binary[0])], capture_output=True, text=True, check=True).stdout
    libs = [line.split()[0] for line in out.splitlines() if line.strip()]
    allowed = re.compile(r"^(linux-vdso\.so\.1|linux-gate\.so\.1|libc\.so\.6|libm\.so\.6|/.*ld-linux.*\.so\.\d)$")
    assert libs and all(allowed.match(name) for name in libs), out
    assert any(name == "libm.so.6" for name in libs), out


def test_step_load_in_c_host_matches_closed_form(host, native_binary):
    F0 = 1000.0
    steps = [1.0, 10.0, 100.0, 1000.0, 2000.0]  # chi t from 7.5e-4 to 2.4
    out = run_host(host, native_binary, "step", repr(F0), *(repr(h) for h in steps))
    # data rows; the host prints the FMU's log lines too ("LOG ...": here the plausibility warning
    # of the default parameters at 1000 N, a strain of 0.5)
    lines = out.strip().splitlines()
    assert any(line.startswith("LOG 1 logStatusWarning host: plausibility") for line in lines), out
    rows = np.array([[float(v) for v in line.split()] for line in lines if not line.startswith("LOG ")])
    names = ("a", "b", "delta0", "p_max", "contact_area", "valid", "F_int")
    t, got = rows[:, 0], dict(zip(names, rows[:, 1:].T, strict=True))
    k = constants()
    assert_allclose(t, np.cumsum(steps), rtol=1e-15)
    KF = F0 * (1.0 + k["chi"] * t)  # eq. (8.6) for a step load
    expected = geometry(KF, k)
    for name in ("a", "b", "delta0", "contact_area"):
        assert_allclose(got[name], expected[name], rtol=1e-13, err_msg=f"C host, step load: {name}")
    p_ref = [centre_pressure(lambda tau: F0 * (1.0 + k["chi"] * tau), ti, k) for ti in t]
    assert_allclose(got["p_max"], p_ref, rtol=1e-12, err_msg="C host, step load: p_max vs eq. (8.13) by quadrature")
    assert_allclose(got["F_int"], F0 * t, rtol=1e-15)
    assert np.all(got["valid"] == 1.0)


def test_bad_input_is_logged_without_debug_logging(host, native_binary):
    out = run_host(host, native_binary, "bad")
    status = dict(re.findall(r"^STATUS (\S+) (\d)$", out, flags=re.M))
    logs = re.findall(r"^LOG (\d) (\S+) host: (.*)$", out, flags=re.M)
    assert status["setReal(F=nan)"] == "3", out
    assert status["exitInitializationMode(body1.h=-0.002)"] == "3", out
    assert status["doStep(h=0)"] == "3" and status["doStep(h=-1)"] == "3", out
    assert status["exitInitializationMode"] == "0" and status["reset"] == "0", out
    errors = [msg for code, cat, msg in logs if code == "3" and cat == "logStatusError"]
    assert any("F = nan" in m for m in errors), errors
    assert any("invalid parameter body1.h = -0.002: must be finite and > 0" in m for m in errors), errors
    assert any("step size 0.0 s" in m for m in errors), errors
    assert any("step size -1.0 s" in m for m in errors), errors
