"""The closed-form contact state: aspect ratio, C, delta0, p0 (issue 2, item 1).

Expected values come from the paper's equations evaluated here, from
substituting the closed form back into the equations it solves, and from
scipy quadrature.
"""

from __future__ import annotations

import math
from dataclasses import fields

import numpy as np
import pytest
from cartilage_contact import (
    ContactParameters,
    DerivedConstants,
    aspect_ratio,
    consolidation_rate_chi,
    contact_constant_C,
    contact_state,
    effective_curvatures,
    layer_modulus_m,
)
from numpy.testing import assert_allclose
from scipy import integrate

RNG = np.random.default_rng(1009_4490)

# s < 1 (R2 < R1), s = 1, s > 1 (R2 > R1), with concave and flat partners
SHAPES = {
    "s<1": ContactParameters(),
    "s=1": ContactParameters(body1_R1=0.03, body1_R2=0.03, body2_R1=0.3, body2_R2=0.3),
    "s>1": ContactParameters(body1_R1=0.015, body1_R2=0.05, body2_R1=-0.08, body2_R2=math.inf),
    "s<<1": ContactParameters(body1_R1=0.5, body1_R2=0.004, body2_R1=math.inf, body2_R2=math.inf),
}


def _random_radii(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Effective radii R1, R2 spanning four decades of R2/R1."""
    R1 = 10.0 ** RNG.uniform(-3, 0, n)
    R2 = R1 * 10.0 ** RNG.uniform(-2, 2, n)
    return R1, R2


def test_aspect_ratio_solves_eq_3_8():
    R1, R2 = _random_radii(2000)
    R1 = np.concatenate([R1, [0.05, 0.05, 0.05]])
    R2 = np.concatenate([R2, [0.05, 0.01, 0.25]])  # s = 1, s < 1, s > 1
    s = aspect_ratio(1.0 / R1, 1.0 / R2)
    assert np.all((s < 1) == (R2 < R1)) and s[-3] == pytest.approx(1.0, abs=1e-15)
    lhs = R2 / R1
    rhs = s**2 * (3 * s**2 + 1) / (3 + s**2)  # eq. (3.8)
    assert_allclose(rhs, lhs, rtol=4e-15, err_msg="s of eq. (3.9) does not satisfy eq. (3.8)")
    # and it is eq. (3.9) as printed (no cancellation trouble in this range)
    q = (R1 - R2) / (6 * R1)
    assert_allclose(s**2, np.sqrt(q**2 + R2 / R1) - q, rtol=1e-11, err_msg="eq. (3.9)")


@pytest.mark.parametrize("name", list(SHAPES))
def test_two_forms_of_C_agree(name):
    d = SHAPES[name].derived()
    s = d.s
    printed = d.m * math.pi / 384 * ((3 * s - s**3) / d.R1 + (3 * s**5 - s**3) / d.R2)  # eq. (2.7Ph)
    direct = math.pi * d.m * s**3 * (d.R1 * s**2 + d.R2) / (96 * d.R1 * d.R2 * (s**2 + 1))
    assert_allclose(d.C, printed, rtol=1e-14, err_msg=f"{name}: C vs eq. (2.7Ph)")
    assert_allclose(d.C, direct, rtol=1e-14, err_msg=f"{name}: C vs direct integral form")


def test_two_forms_of_C_agree_random():
    R1, R2 = _random_radii(500)
    s = aspect_ratio(1 / R1, 1 / R2)
    m = 1e14
    printed = m * np.pi / 384 * ((3 * s - s**3) / R1 + (3 * s**5 - s**3) / R2)
    direct = contact_constant_C(m, s, 1 / R1, 1 / R2)
    assert_allclose(direct, printed, rtol=1e-12, err_msg="C forms, random radii")


@pytest.mark.parametrize("name", list(SHAPES))
def test_integral_of_p_equals_KF(name):
    d = SHAPES[name].derived()
    KF = 1234.5
    st = contact_state(KF, d)
    a, b, p0 = float(st.a), float(st.b), float(st.p0)
    assert_allclose(b / a, d.s, rtol=1e-15, err_msg=f"{name}: b/a = s")

    def p(x2, x1):
        return p0 * max(1 - x1**2 / a**2 - x2**2 / b**2, 0.0) ** 2

    def x2_max(x1):
        return b * math.sqrt(max(1 - x1**2 / a**2, 0.0))

    val, _ = integrate.dblquad(p, -a, a, lambda x1: -x2_max(x1), x2_max, epsabs=0, epsrel=1e-12)
    assert_allclose(val, KF, rtol=1e-10, err_msg=f"{name}: int p over the ellipse vs K F (eqs. 2.7Ph, 3.5)")


@pytest.mark.parametrize("name", list(SHAPES))
def test_delta0_p0_satisfy_3_61_to_3_63(name):
    d = SHAPES[name].derived()
    KF = np.array([1e-3, 1.0, 850.0, 3.2e4])
    st = contact_state(KF, d)
    a, b, p0, delta0 = st.a, st.b, st.p0, st.delta0
    m = d.m
    assert_allclose(delta0, 4 * p0 / m * (1 / a**2 + 1 / b**2), rtol=1e-13, err_msg="eq. (3.61)")
    assert_allclose(np.full_like(a, 1 / (2 * d.R1)), 4 * p0 / (m * a**2) * (3 / a**2 + 1 / b**2), rtol=1e-13,
                    err_msg="eq. (3.62)")  # fmt: skip
    assert_allclose(np.full_like(a, 1 / (2 * d.R2)), 4 * p0 / (m * b**2) * (1 / a**2 + 3 / b**2), rtol=1e-13,
                    err_msg="eq. (3.63)")  # fmt: skip
    # eq. (2.3Ph) and (2.7Phb)
    s = d.s
    assert_allclose(delta0, (1 / d.R1 + s**2 / d.R2) * a**2 / 8, rtol=1e-14, err_msg="eq. (2.3Ph)")
    C_printed = m * math.pi / 384 * ((3 * s - s**3) / d.R1 + (3 * s**5 - s**3) / d.R2)
    assert_allclose(a**6 * C_printed, KF, rtol=1e-13, err_msg="eq. (2.7Phb)")
    assert_allclose(st.contact_area, math.pi * a * b, rtol=1e-15, err_msg="area pi a b")


def test_delta0_is_mean_gap_eq_2_3():
    """eq. (2.3): delta0 = (1/A) int_omega Phi, with Phi of eq. (1.1Ph2), by quadrature."""
    d = SHAPES["s>1"].derived()
    st = contact_state(77.0, d)
    a, b = float(st.a), float(st.b)

    def phi(x2, x1):
        return x1**2 / (2 * d.R1) + x2**2 / (2 * d.R2)

    def x2_max(x1):
        return b * math.sqrt(max(1 - x1**2 / a**2, 0.0))

    val, _ = integrate.dblquad(phi, -a, a, lambda x1: -x2_max(x1), x2_max, epsabs=0, epsrel=1e-12)
    assert_allclose(val / (math.pi * a * b), float(st.delta0), rtol=1e-10, err_msg="eq. (2.3)")


def test_no_contact_for_non_positive_KF():
    d = SHAPES["s<1"].derived()
    st = contact_state(np.array([0.0, -5.0]), d)
    for f in fields(st):
        v = getattr(st, f.name)
        assert np.all(v == 0.0) and np.all(np.isfinite(v)), f.name


def _stacked(params: list[ContactParameters]) -> DerivedConstants:
    """One DerivedConstants whose fields are arrays (one parameter set per element)."""
    ds = [p.derived() for p in params]
    return DerivedConstants(**{f.name: np.array([getattr(d, f.name) for d in ds]) for f in fields(DerivedConstants)})


def test_vectorised_over_times_and_parameter_sets():
    params = list(SHAPES.values()) + [ContactParameters(body1_h=1.5e-3, body2_mu_s=0.8e6, body1_k=0.0)]
    const = _stacked(params)
    KF = np.linspace(0.0, 3000.0, 7)[:, None]  # times along axis 0, parameter sets along axis 1
    st = contact_state(KF, const)
    assert st.a.shape == (7, len(params)) and st.p0.shape == (7, len(params))
    for j, p in enumerate(params):
        sj = contact_state(KF[:, 0], p.derived())
        for f in fields(st):
            assert_allclose(getattr(st, f.name)[:, j], getattr(sj, f.name), rtol=1e-15, atol=0,
                            err_msg=f"{f.name}, set {j}")  # fmt: skip
    # vectorised helpers agree with the scalar derived constants
    arr = {n: np.array([getattr(p, n) for p in params]) for n in ("body1_R1", "body1_R2", "body2_R1", "body2_R2")}
    k1, k2 = effective_curvatures(arr["body1_R1"], arr["body1_R2"], arr["body2_R1"], arr["body2_R2"])
    s = aspect_ratio(k1, k2)
    h1, h2 = np.array([p.body1_h for p in params]), np.array([p.body2_h for p in params])
    mu1, mu2 = np.array([p.body1_mu_s for p in params]), np.array([p.body2_mu_s for p in params])
    kk1, kk2 = np.array([p.body1_k for p in params]), np.array([p.body2_k for p in params])
    m = layer_modulus_m(h1, mu1, h2, mu2)
    chi = consolidation_rate_chi(h1, mu1, kk1, h2, mu2, kk2)
    assert_allclose(k1, const.kappa1, rtol=1e-15, err_msg="kappa1")
    assert_allclose(s, const.s, rtol=1e-15, err_msg="s")
    assert_allclose(m, const.m, rtol=1e-15, err_msg="m")
    assert_allclose(chi, const.chi, rtol=1e-15, err_msg="chi")
    assert_allclose(contact_constant_C(m, s, k1, k2), const.C, rtol=1e-15, err_msg="C")
    # broadcasting a (3, 1, 1) block of K F against the parameter axis
    st3 = contact_state(np.ones((3, 1, 1)) * 100.0, const)
    assert st3.a.shape == (3, 1, len(params))


def test_nan_load_is_refused_not_propagated():
    """A NaN K F is an upstream error: contact_state refuses it instead of returning NaN."""
    const = ContactParameters().derived()
    with pytest.raises(ValueError, match="NaN"):
        contact_state(np.array([1000.0, np.nan]), const)
