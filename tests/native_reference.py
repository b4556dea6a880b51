"""Independent expected values for the native-FMU tests, from the paper's
equations (not from the model package): s from eq. (3.8) by root finding, C by
the printed eq. (2.7Ph), p0 by eq. (3.11), delta0 by eq. (2.3Ph), and the centre
pressure P(0, t) = p0(t) - chi J(t) of eq. (8.13) by scipy quadrature."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import numpy as np
from scipy.integrate import quad
from scipy.optimize import brentq

DEFAULTS = {
    "body1.R1": 0.04,
    "body1.R2": 0.02,
    "body2.R1": 0.5,
    "body2.R2": 0.2,
    "body1.h": 2.0e-3,
    "body2.h": 2.0e-3,
    "body1.mu_s": 0.5e6,
    "body2.mu_s": 0.5e6,
    "body1.k": 2.0e-15,
    "body2.k": 2.0e-15,
}


def constants(overrides: Mapping[str, float] | None = None) -> dict[str, float]:
    """R1, R2, s, m, chi, C, delta_coef, p0_coef for aligned bones (psi = 0)."""
    p = dict(DEFAULTS)
    p.update(overrides or {})
    R1 = 1.0 / (1.0 / p["body1.R1"] + 1.0 / p["body2.R1"])  # eq. (1.1Ph2)
    R2 = 1.0 / (1.0 / p["body1.R2"] + 1.0 / p["body2.R2"])
    ratio = R2 / R1
    # eq. (3.8): R2/R1 = s^2 (3 s^2 + 1)/(3 + s^2), monotone in s > 0
    s = brentq(lambda s: s * s * (3 * s * s + 1) / (3 + s * s) - ratio, 1e-6, 1e6, xtol=1e-300, rtol=8.9e-16)
    m = 1.0 / (p["body1.h"] ** 3 / (3 * p["body1.mu_s"]) + p["body2.h"] ** 3 / (3 * p["body2.mu_s"]))  # eq. (1.10)
    chi = m * (p["body1.h"] * p["body1.k"] + p["body2.h"] * p["body2.k"])  # corrected chi (README)
    C = m * math.pi / 384.0 * ((3 * s - s**3) / R1 + (3 * s**5 - s**3) / R2)  # eq. (2.7Ph)
    return {
        "R1": R1,
        "R2": R2,
        "s": s,
        "m": m,
        "chi": chi,
        "C": C,
        "delta_coef": (1.0 / R1 + s * s / R2) / 8.0,  # eq. (2.3Ph)
        "p0_coef": m / 32.0 * s * s / (s * s + 1) * (1.0 / R1 + s * s / R2),  # eq. (3.11)
    }


def geometry(KF: np.ndarray, k: Mapping[str, float]) -> dict[str, np.ndarray]:
    """a, b, delta0, contact_area, p0 for K F (eqs. (2.7Phb), (2.3Ph), (3.11))."""
    KF = np.asarray(KF, dtype=float)
    a = (KF / k["C"]) ** (1.0 / 6.0)
    return {
        "a": a,
        "b": k["s"] * a,
        "delta0": k["delta_coef"] * a * a,
        "contact_area": math.pi * k["s"] * a * a,
        "p0": k["p0_coef"] * a**4,
    }


def centre_pressure(KF_of_t: Callable[[float], float], t: float, k: Mapping[str, float], breaks=()) -> float:
    """P(0, t) = p0(t) - chi int_0^t p0(tau) exp(-chi (t - tau)) dtau, eq. (8.13)."""
    chi = k["chi"]

    def p0(tau: float) -> float:
        return k["p0_coef"] * (max(KF_of_t(tau), 0.0) / k["C"]) ** (2.0 / 3.0)

    points = sorted({b for b in breaks if 0.0 < b < t})
    J, _ = quad(
        lambda tau: p0(tau) * math.exp(-chi * (t - tau)),
        0.0,
        t,
        points=points or None,
        epsabs=0.0,
        epsrel=1.2e-14,
        limit=400,
    )
    return p0(t) - chi * J
