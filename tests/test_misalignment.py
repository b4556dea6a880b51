"""Misaligned bones: effective principal curvatures and the angle theta (issue 4, item 3)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from cartilage_contact import ContactParameters, ParameterError, contact_state
from cartilage_contact.misalignment import gap_hessian, principal_curvatures
from numpy.testing import assert_allclose


def _numerical_reference(p: ContactParameters) -> tuple[float, float, float]:
    """Independent reference: build H with matrices and diagonalise with numpy.linalg.eigh,
    then apply the issue's convention (a axis = eigenvector within 45 deg of x1)."""
    H1 = np.diag([1.0 / p.body1_R1, 1.0 / p.body1_R2])
    H2 = np.diag([1.0 / p.body2_R1, 1.0 / p.body2_R2])
    c, s = math.cos(p.psi), math.sin(p.psi)
    R = np.array([[c, -s], [s, c]])
    H = H1 + R @ H2 @ R.T
    w, V = np.linalg.eigh(H)
    # eigenvector with the larger |component along x1| is the a axis
    j = int(np.argmax(np.abs(V[0, :])))
    v = V[:, j] * np.sign(V[0, j])
    theta = math.atan2(v[1], v[0])
    return float(w[j]), float(w[1 - j]), theta


RNG = np.random.default_rng(20261213)


def _random_params(n: int) -> list[ContactParameters]:
    out = []
    while len(out) < n:
        r = RNG.uniform(0.01, 0.5, size=4) * RNG.choice([1.0, 1.0, 1.0, -1.0], size=4)
        psi = RNG.uniform(-math.pi, math.pi)
        p = ContactParameters(body1_R1=r[0], body1_R2=r[1], body2_R1=r[2], body2_R2=r[3], psi=psi)
        A, B, Cx = gap_hessian(p)
        if A + B > 0 and A * B - Cx * Cx > 1e-3 * (A * A + B * B):  # well inside the admissible set
            out.append(p)
    return out


def test_psi_zero_is_bitwise_the_aligned_formula():
    for p in [ContactParameters(), ContactParameters(body1_R1=0.03, body2_R1=math.inf, body2_R2=-0.3)]:
        k1, k2, theta = principal_curvatures(p)
        assert k1 == 1.0 / p.body1_R1 + 1.0 / p.body2_R1
        assert k2 == 1.0 / p.body1_R2 + 1.0 / p.body2_R2
        assert theta == 0.0
        assert p.derived().theta == 0.0


def test_quarter_turn_swaps_body2_radii():
    p = ContactParameters(psi=math.pi / 2)
    q = ContactParameters(body2_R1=p.body2_R2, body2_R2=p.body2_R1)
    k1, k2, theta = principal_curvatures(p)
    expected = (1.0 / q.body1_R1 + 1.0 / q.body2_R1, 1.0 / q.body1_R2 + 1.0 / q.body2_R2)
    assert_allclose((k1, k2), expected, rtol=1e-13, err_msg="psi = pi/2 must swap body 2's radii")
    assert_allclose(theta, 0.0, atol=1e-14, err_msg="psi = pi/2 keeps the axes of body 1")


def test_half_turn_is_identity():
    k1, k2, theta = principal_curvatures(ContactParameters(psi=math.pi))
    assert_allclose((k1, k2, theta), (27.0, 55.0, 0.0), rtol=1e-13, atol=1e-14, err_msg="psi = pi")


@pytest.mark.parametrize("p", _random_params(40))
def test_against_numerical_eigendecomposition(p: ContactParameters):
    k1, k2, theta = principal_curvatures(p)
    r1, r2, rtheta = _numerical_reference(p)
    scale = abs(r1) + abs(r2)
    assert_allclose((k1, k2), (r1, r2), rtol=1e-10, atol=1e-12 * scale, err_msg=f"curvatures for {p}")
    assert -math.pi / 4 <= theta <= math.pi / 4
    assert_allclose(theta, rtheta, atol=1e-9, err_msg=f"theta for {p}")


@pytest.mark.parametrize("p", _random_params(20))
def test_rotation_invariants(p: ContactParameters):
    """Trace and determinant of H = H1 + R H2 R^T, from the radii alone."""
    k1, k2, theta = principal_curvatures(p)
    k = [1.0 / p.body1_R1, 1.0 / p.body1_R2, 1.0 / p.body2_R1, 1.0 / p.body2_R2]
    c2, s2 = math.cos(p.psi) ** 2, math.sin(p.psi) ** 2
    trace = sum(k)
    # det(H1 + R H2 R^T) = det H1 + det H2 + k11 (R H2 R^T)_22 + k12 (R H2 R^T)_11
    det = k[0] * k[1] + k[2] * k[3] + k[0] * (k[2] * s2 + k[3] * c2) + k[1] * (k[2] * c2 + k[3] * s2)
    assert_allclose(k1 + k2, trace, rtol=1e-12, err_msg="trace")
    assert_allclose(k1 * k2, det, rtol=1e-10, atol=1e-12 * trace**2, err_msg="determinant")
    # curvature along theta is kappa1: the quadratic form evaluated on the unit vector
    A, B, Cx = gap_hessian(p)
    c, s = math.cos(theta), math.sin(theta)
    assert_allclose(A * c * c + 2 * Cx * c * s + B * s * s, k1, rtol=1e-10, atol=1e-12 * trace, err_msg="kappa1")


def test_theta_convention_sign_and_range():
    # body 1 a cylinder along x2 (curvature along x1 only), body 2 a cylinder rotated by psi:
    # the stiffest direction turns towards +psi from x1.
    for psi in (0.1, 0.3, 0.7, -0.4):
        p = ContactParameters(body1_R1=0.05, body1_R2=math.inf, body2_R1=0.1, body2_R2=math.inf, psi=psi)
        k1, k2, theta = principal_curvatures(p)
        assert 0.0 < theta * math.copysign(1.0, psi) < abs(psi), (psi, theta)
        assert k1 > k2
    # beyond 45 degrees the a axis is the one within 45 degrees of x1, whatever its curvature
    p = ContactParameters(body1_R1=0.05, body1_R2=0.05, body2_R1=0.02, body2_R2=math.inf, psi=1.2)
    k1, k2, theta = principal_curvatures(p)
    assert_allclose(theta, 1.2 - math.pi / 2, atol=1e-14, err_msg="a axis along body 2's x2 axis")
    assert_allclose((k1, k2), (20.0, 70.0), rtol=1e-13, err_msg="curvatures of the rotated sphere+cylinder")


def test_degenerate_equal_eigenvalues():
    # two spheres: every direction is principal -> theta = 0
    p = ContactParameters(body1_R1=0.04, body1_R2=0.04, body2_R1=0.1, body2_R2=0.1, psi=0.6)
    k1, k2, theta = principal_curvatures(p)
    assert theta == 0.0
    assert_allclose((k1, k2), (35.0, 35.0), rtol=1e-14, err_msg="two spheres")
    # two identical cylinders crossed at 90 deg: H = diag(k, k)
    p = ContactParameters(body1_R1=0.05, body1_R2=math.inf, body2_R1=0.05, body2_R2=math.inf, psi=math.pi / 2)
    k1, k2, theta = principal_curvatures(p)
    assert_allclose((k1, k2, theta), (20.0, 20.0, 0.0), rtol=1e-12, atol=1e-12, err_msg="crossed cylinders")


def test_non_positive_eigenvalue_raises_named_error():
    # a concave sphere against a flatter convex one: the gap closes in every direction
    p = ContactParameters(body1_R1=-0.05, body1_R2=-0.05, body2_R1=0.1, body2_R2=0.1, psi=0.3)
    with pytest.raises(ParameterError, match="larger effective principal curvature") as err:
        principal_curvatures(p)
    assert "positive" in err.value.rule
    # a concave body 2 that over-compensates in one rotated direction
    p = ContactParameters(body1_R1=0.05, body1_R2=0.05, body2_R1=-0.04, body2_R2=1.0, psi=0.5)
    with pytest.raises(ParameterError, match="smaller effective principal curvature"):
        p.derived()


def test_closed_form_in_rotated_axes():
    """The misaligned closed form equals the aligned closed form of the equivalent aligned pair."""
    p = ContactParameters(psi=0.4)
    k1, k2, theta = principal_curvatures(p)
    q = ContactParameters(body1_R1=1.0 / k1, body1_R2=1.0 / k2, body2_R1=math.inf, body2_R2=math.inf)
    sp, sq = contact_state(800.0, p.derived()), contact_state(800.0, q.derived())
    for name in ("a", "b", "delta0", "p0"):
        assert_allclose(getattr(sp, name), getattr(sq, name), rtol=1e-12, err_msg=name)
    assert p.derived().theta == theta


def test_against_numerical_solver():
    """The thin-layer solver on the rotated gap (H from the matrices, not from principal_curvatures)
    finds the ellipse the extended closed form predicts."""
    from cartilage_contact.numerical_solver import SolverGrid, ThinLayerSolver

    p = ContactParameters(body1_R1=0.03, body1_R2=0.06, body2_R1=0.15, body2_R2=-0.5, psi=0.9)
    H1 = np.diag([1.0 / p.body1_R1, 1.0 / p.body1_R2])
    H2 = np.diag([1.0 / p.body2_R1, 1.0 / p.body2_R2])
    c, s = math.cos(p.psi), math.sin(p.psi)
    R = np.array([[c, -s], [s, c]])
    H = H1 + R @ H2 @ R.T

    def gap(x1, x2):
        return 0.5 * (H[0, 0] * x1 * x1 + 2 * H[0, 1] * x1 * x2 + H[1, 1] * x2 * x2)

    const = p.derived()
    F = 700.0
    cf = contact_state(F, const)
    L = 1.3 * float(max(cf.a, cf.b))
    r = ThinLayerSolver(gap, SolverGrid(96, 96, L, L), const.m, const.chi).step(0.0, F)
    assert_allclose(r.geometry.theta, const.theta, atol=5e-3, err_msg="theta from the solver")
    assert_allclose((r.geometry.a, r.geometry.b), (cf.a, cf.b), rtol=5e-3, err_msg="semi-axes from the solver")
