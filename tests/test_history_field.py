"""The history field (elliptic-radius thin-layer model) and ContactHistory, model level.

Expected values come from the closed form (eqs. (2.3Ph), (2.7Phb), (3.11), (8.13)) evaluated
by ``closed_form.contact_state`` / ``LoadHistory``, from conservation (the load carried), from
the discrete contact conditions recomputed here with an operator written independently, and
from limits (an instant drop has no history to remember; K F back at its maximum restores the
loading solution).  Accuracy against the 2-D solver: ``tests/test_unloading_accuracy.py``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from cartilage_contact import ContactParameters, LoadHistory
from cartilage_contact.closed_form import contact_state
from cartilage_contact.contact_history import ContactHistory
from cartilage_contact.history_field import FieldState, HistoryField
from numpy.testing import assert_allclose

DEFAULT = ContactParameters()
S_ONE = ContactParameters(body1_R1=0.02, body1_R2=0.02, body2_R1=0.2, body2_R2=0.2)
KNEE = ContactParameters(
    body1_R1=0.039, body1_R2=0.020, body2_R1=math.inf, body2_R2=-0.022, body1_k=3e-15, body2_k=3e-15
)
PARAMS = {"s<1": DEFAULT, "s=1": S_ONE, "s>1": KNEE}


def _closed(const, KF: float) -> dict[str, float]:
    """a, delta0, p0 of the loading solution for K F [N] (eqs. (2.7Phb), (2.3Ph), (3.11))."""
    a = (KF / const.C) ** (1.0 / 6.0)
    return {"a": a, "delta0": const.delta_coef * a * a, "p0": const.p0_coef * a**4}


def _residuals(const, field: HistoryField, state: FieldState, P: np.ndarray, delta0: float, dt: float, F: float):
    """Load error and contact conditions of a solved instant, recomputed here: finite-volume
    fluxes of r dQ/dr between nodes, Q = (1 + chi dt/2) P + chi (I + dt/2 P_old)."""
    dr, I, P_old = state  # noqa: E741
    n = P.size
    r = np.arange(n) * dr
    Q = (1.0 + 0.5 * const.chi * dt) * P + const.chi * (I + 0.5 * dt * P_old)
    Qe = np.append(Q, 0.0)
    r_face = r + 0.5 * dr
    flux = r_face * (Qe[1:] - Qe[:-1]) / dr  # r dQ/dr at r_j + dr/2
    area = np.where(r == 0.0, dr * dr / 8.0, r * dr)
    kappa = 0.5 * (1.0 + 1.0 / const.s**2)
    div = (flux - np.concatenate([[0.0], flux[:-1]])) / area  # (1/r) d(r dQ/dr)/dr
    gap = 2.0 * const.delta_coef * r * r - delta0 - kappa * div / const.m  # Phi - delta0 + (-Lap Q)/m
    load = 2.0 * math.pi * const.s * float(area @ P)
    scale = delta0
    on = P > 0.0
    return abs(load - F) / F, float(np.abs(gap[on]).max()) / scale, float(-min(gap[~on].min(initial=0.0), 0.0)) / scale


@pytest.mark.parametrize("pname", list(PARAMS))
def test_loading_solution_converges_to_the_closed_form(pname):
    """A step load, no history: the reduced problem has the closed form as its solution
    (module docstring of history_field); the discrete one converges to it at second order."""
    const = PARAMS[pname].derived()
    F = 1000.0
    ref = _closed(const, F)
    errors = []
    for nodes in (64, 128, 256):
        field = HistoryField(const, nodes)
        sol = field.solve(field.empty(), F, 0.0)
        geo = field.geometry(sol.dr, sol.P, sol.delta0)
        errors.append([geo.delta0 / ref["delta0"] - 1, geo.p_max / ref["p0"] - 1, geo.a / ref["a"] - 1])
        assert_allclose(geo.b, const.s * geo.a, rtol=1e-15, err_msg="b = s a")
        assert_allclose(geo.contact_area, math.pi * geo.a * geo.b, rtol=1e-14, err_msg="one ellipse: pi a b")
    errors = np.abs(np.array(errors))
    assert errors[-1].max() < 2e-3, errors
    for k, name in enumerate(("delta0", "p_max")):
        order = np.log2(errors[:-1, k] / errors[1:, k])
        assert np.all(order > 1.7), f"{pname} {name}: errors {errors[:, k]}, orders {order}"


@pytest.mark.parametrize("pname", list(PARAMS))
def test_equilibrium_and_contact_conditions_through_unloading(pname):
    """At every solve of a drop, a hold and a reload: the load carried equals F to rounding,
    and the gap vanishes in contact and is non-negative outside (recomputed independently)."""
    const = PARAMS[pname].derived()
    field = HistoryField(const, 128)
    state = field.empty()
    T = 1.0 / const.chi
    dt = 0.02 * T
    history = [(1000.0, 0.0)] + [(1000.0, dt)] * 10 + [(300.0, 0.0)] + [(300.0, dt)] * 10 + [(1500.0, 0.0)]
    for F, h in history:
        sol = field.solve(state, F, h)
        before = FieldState(sol.dr, sol.I, sol.P_old)
        load_err, gap_in, gap_out = _residuals(const, field, before, sol.P, sol.delta0, h, F)
        assert load_err < 1e-12 and gap_in < 1e-9 and gap_out < 1e-9, (F, h, load_err, gap_in, gap_out)
        I = sol.I + 0.5 * h * (sol.P_old + sol.P)  # noqa: E741
        state = FieldState(sol.dr, I, sol.P)


def test_instant_drop_has_no_history_to_remember():
    """1000 N then, an instant later, 300 N: no consolidation in between, so the zone is the
    elastic one of 300 N (closed form for K F = 300 N, eq. (2.7Phb))."""
    const = DEFAULT.derived()
    ch = ContactHistory(const)
    ch.step(1000.0, 1e-9 / const.chi)
    out = ch.outputs(300.0)
    ref = _closed(const, 300.0 + const.chi * 1000.0 * 1e-9 / const.chi)
    assert out.unloading
    assert_allclose(out.a, ref["a"], rtol=3e-3, err_msg="a after an instant drop")
    assert_allclose(out.delta0, ref["delta0"], rtol=1e-3, err_msg="delta0 after an instant drop")
    assert_allclose(out.p_max, ref["p0"], rtol=1e-3, err_msg="p_max after an instant drop")


@pytest.mark.parametrize("pname", list(PARAMS))
def test_closed_form_exact_until_the_zone_shrinks_and_again_at_the_maximum(pname):
    """Loading: the outputs are LoadHistory's to the last bit.  After a drop and a hold long
    enough for K F to regain its maximum, a, b, delta0 are the closed form's again, and the
    field's own solution agrees with it to its discretisation error."""
    const = PARAMS[pname].derived()
    T = 1.0 / const.chi
    ch = ContactHistory(const)
    lh = LoadHistory(const)
    for F in (200.0, 400.0, 800.0, 1000.0):
        got, want = ch.outputs(F), lh.outputs(F)
        assert got._replace(valid=True) == want._replace(valid=True), (F, got, want)
        ch.step(F, 0.1 * T)
        lh.step(F, 0.1 * T)
    assert ch.outputs(700.0).unloading  # K F falls below its maximum
    for _ in range(30):  # 700 N held: K F grows by 0.07 K F_max per 0.1/chi
        ch.step(700.0, 0.1 * T)
        lh.step(700.0, 0.1 * T)
    out = ch.outputs(700.0)
    assert not out.unloading and ch.state.has_unloaded
    cf = lh.outputs(700.0)
    for key in ("a", "b", "delta0", "contact_area"):
        assert getattr(out, key) == getattr(cf, key), key
    sol = ch.field.solve(ch.state.field, 700.0, 0.0)
    geo = ch.field.geometry(sol.dr, sol.P, sol.delta0)
    assert_allclose(geo.delta0, cf.delta0, rtol=2e-4, err_msg="field delta0 at K F = max")
    assert_allclose(geo.a, cf.a, rtol=5e-3, err_msg="field a at K F = max")
    # the pressure keeps the episode's memory: p_max = max of K P - chi I, K P the loading
    # solution p0 (1 - r^2/a^2)^2 of the closed form (eqs. (8.12), (3.11)) at the nodes
    field = ch.state.field
    r = np.arange(field.I.size) * field.dr
    KP = _closed(const, cf.KF)["p0"] * np.maximum(1.0 - (r / cf.a) ** 2, 0.0) ** 2
    P = KP - const.chi * field.I
    assert_allclose(out.p_max, P.max(), rtol=1e-4, err_msg="p_max = max(K P - chi I)")
    assert_allclose(out.p_max, geo.p_max, rtol=1e-3, err_msg="p_max against the obstacle problem at K F = max")
    # 3/chi after the drop the memory has decayed (like exp(-chi t)) to below 1e-3 of p_max
    assert_allclose(out.p_max, lh.outputs(700.0).p_max, rtol=1e-3, err_msg="memory of the episode decayed")


def test_growth_beyond_the_first_grid_is_followed_not_clipped():
    """10 N laid the grid (the zone over N/2 nodes); 20 kN held makes the zone 3.7 times wider:
    the grid is coarsened once (the zone then over 0.9 N nodes), and the unloading answer
    agrees with a run whose grid was laid at 20 kN."""
    const = DEFAULT.derived()
    T = 1.0 / const.chi
    grown = ContactHistory(const)
    grown.step(10.0, 1e-6 * T)
    dr_first = grown.state.field.dr
    direct = ContactHistory(const)
    for ch in (grown, direct):
        ch.step(20000.0, 0.2 * T)
    assert grown.state.field.dr == 2.0 * dr_first
    a_grown, a_direct = grown.outputs(8000.0), direct.outputs(8000.0)
    assert a_grown.unloading and a_direct.unloading
    for key in ("a", "delta0", "p_max", "contact_area"):
        assert_allclose(getattr(a_grown, key), getattr(a_direct, key), rtol=5e-3, err_msg=key)
    # inside the largest zone so far, wider than the elastic zone of the lower load
    assert _closed(const, 8000.0)["a"] < a_grown.a < _closed(const, grown.state.closed.KF_max)["a"]


def test_steps_leave_earlier_states_untouched_and_restart_bit_identical():
    """A saved ContactState is never modified by later steps (FMU states share it), and a new
    ContactHistory started from it continues bit for bit."""
    const = KNEE.derived()
    rng = np.random.default_rng(7)
    loads = 1500.0 * (1.0 + 0.8 * np.sin(np.linspace(0.0, 12.0, 120))) + rng.normal(0.0, 30.0, 120)
    ch = ContactHistory(const)
    for F in loads[:60]:
        ch.outputs(float(F))
        ch.step(float(F), 0.01)
    saved = ch.state
    copies = (saved.field.I.copy(), saved.field.P.copy())
    first = []
    for F in loads[60:]:
        first.append(ch.outputs(float(F)))
        ch.step(float(F), 0.01)
    np.testing.assert_array_equal(saved.field.I, copies[0], err_msg="saved I modified")
    np.testing.assert_array_equal(saved.field.P, copies[1], err_msg="saved P modified")
    again = ContactHistory(const, state=saved)
    for k, F in enumerate(loads[60:]):
        assert again.outputs(float(F)) == first[k], k
        again.step(float(F), 0.01)
    assert any(o.unloading for o in first)


def test_linear_input_unloads_within_a_step():
    """With a linearly varying load, K F can peak inside the step: the running maximum takes
    the peak (eq. (8.6) quadratic in time) and the field sub-steps through the decrease."""
    const = DEFAULT.derived()
    ch = ContactHistory(const)
    ch.step(1000.0, 10.0)
    ch.step_linear(1000.0, -50.0, 10.0)  # to 500 N: dF/dt + chi F < 0 throughout
    st = ch.state
    assert st.has_unloaded and st.closed.KF_max == pytest.approx(1000.0 + const.chi * 1e4, rel=1e-12)
    out = ch.outputs(500.0)
    lh = LoadHistory(const, st.closed)
    assert out.unloading and out.valid and not lh.outputs(500.0).valid
    assert st.field_load == 500.0 and out.a < lh.outputs(500.0).a


@pytest.mark.parametrize("nodes", [0, 31, 33, 100001, 2.5])
def test_bad_resolution_refused_by_name(nodes):
    with pytest.raises(ValueError, match="history_nodes"):
        ContactHistory(DEFAULT.derived(), nodes=nodes)


def test_closed_form_only_and_chi_zero_run_no_field():
    """closed_form_only: the closed form continued, flagged; k = 0 (chi = 0): no memory, the
    closed form is exact for any history, and valid stays true."""
    const = DEFAULT.derived()
    cfo = ContactHistory(const, closed_form_only=True)
    cfo.step(1000.0, 100.0)
    out = cfo.outputs(300.0)
    assert cfo.field is None and out.unloading and not out.valid
    elastic = ContactParameters(body1_k=0.0, body2_k=0.0).derived()
    ch = ContactHistory(elastic)
    ch.step(1000.0, 100.0)
    out = ch.outputs(300.0)
    state = contact_state(300.0, elastic)
    assert ch.field is None and out.unloading and out.valid
    assert_allclose(out.a, float(state.a), rtol=1e-14, err_msg="chi = 0: a of the current load")
