"""Exact integration of a held (piecewise-constant) load history.

Between communication points the load is held, ``F(tau) = F_n`` on
``[t_n, t_n + h)``, so ``K F`` grows linearly and the closed form needs two
running quantities (DESIGN.md section 3):

* ``F_int = int_0^t F dtau`` [N s], exact for a held load;
* the peak pressure at the ellipse centre, eq. (8.13),
  ``P_c(t) = p0(t) - chi J(t)``, ``J(t) = int_0^t p0(tau) exp(-chi (t - tau)) dtau``.

``P_c = K^-1 p0`` obeys ``dP_c/dt + chi P_c = dp0/dt`` (differentiate eq. (8.7)),
so over one held step of length h (``x = chi h``, ``Y0 = K F`` at the start,
``beta = F_n / Y0``, ``p0 = p0_coef (K F / C)^(2/3)``)::

    P_c(t_n + h) = exp(-x) P_c(t_n+) + p0(Y0) (2/3) beta G(x, beta)
    G(x, beta)   = int_0^x (1 + beta (x - v))^(-1/3) exp(-v) dv

All terms are positive, so there is no cancellation whatever x; G is
evaluated by Gauss-Legendre quadrature to rounding (relative error below
2e-15 for x from 0 to 1e9 and beta in [0, 1]: ``beta <= 1`` because
``Y0 >= F_n``).  ``J`` itself follows as ``(p0 - P_c)/chi``; it is not stored
because ``p0 - chi J`` would cancel digits once ``chi t >> 1``.

A new load applied at ``t_n`` makes ``p0`` jump and ``J`` continuous, so
``P_c`` jumps by the jump of ``p0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from .parameters import DerivedConstants

__all__ = [
    "HistoryState",
    "LoadHistory",
    "ContactOutputs",
    "creep_kernel_G",
    "VALIDITY_RTOL",
]

#: Relative tolerance of the validity monitor: K F may fall by this fraction
#: (rounding) without the history being declared invalid.
VALIDITY_RTOL = 1e-12


@lru_cache(maxsize=None)
def _gauss_legendre(n: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
    t, w = np.polynomial.legendre.leggauss(n)
    return tuple(float(v) for v in t), tuple(float(v) for v in w)


_PANEL_WIDTH = 4.0
_PANEL_NODES = 16
_PANEL_T, _PANEL_W = (np.asarray(v) for v in _gauss_legendre(_PANEL_NODES))


def creep_kernel_G(x: float, beta: float) -> float:
    """``G(x, beta) = int_0^x (1 + beta (x - v))^(-1/3) exp(-v) dv`` [dimensionless].

    The kernel of the held-load step for the centre pressure (module
    docstring).  ``x = chi h`` [dimensionless] >= 0, ``beta = F/(K F)`` in
    [0, 1].

    Gauss-Legendre quadrature in v: 2 to 10 nodes on one panel for
    ``x <= 0.5``; beyond, panels of width 4 with 16 nodes each, the range cut
    at ``v = 40 + ln(1 + beta x)/3`` where the integrand has fallen below
    ``e^-40`` of the integral.  The integrand's only singularity,
    ``v = x + 1/beta``, lies at least 1 beyond the range.
    """
    if x <= 0.0:
        return 0.0
    Z = 1.0 + beta * x
    if x <= 0.5:
        n = 2 if x <= 1e-5 else 3 if x <= 3e-4 else 5 if x <= 1e-2 else 10
        t, w = _gauss_legendre(n)
        half = 0.5 * x
        total = 0.0
        for ti, wi in zip(t, w):
            v = half * (1.0 + ti)
            total += wi * math.exp(-v) / math.cbrt(Z - beta * v)
        return half * total
    v_max = min(x, 40.0 + math.log1p(beta * x) / 3.0)
    n_panels = max(1, math.ceil(v_max / _PANEL_WIDTH))
    half = 0.5 * v_max / n_panels
    centres = half * (2.0 * np.arange(n_panels) + 1.0)
    v = centres[:, None] + half * _PANEL_T[None, :]
    f = np.exp(-v) / np.cbrt(Z - beta * v)
    return float(half * np.sum(f @ _PANEL_W))


@dataclass(frozen=True)
class ContactOutputs:
    """Outputs of the contact law at one instant (SI units).

    ``a``, ``b`` [m] semi-axes along x1, x2; ``delta0`` [m] approach;
    ``p_max`` [Pa] peak pressure (ellipse centre, eq. (8.13));
    ``contact_area`` [m2]; ``valid``: the history is inside the closed form's
    validity (K F never decreased); ``KF`` [N] the value of K F used.
    """

    a: float
    b: float
    delta0: float
    p_max: float
    contact_area: float
    valid: bool
    KF: float


@dataclass(frozen=True)
class HistoryState:
    """Everything the held-load integrator carries from step to step.

    Attributes
    ----------
    time : float
        Time [s] since the start of the experiment.
    F_int : float
        ``int_0^t F dtau`` [N s] (negative loads counted as 0).
    KF_end : float
        ``K F`` [N] at ``time`` with the load of the last step still held.
    p_centre : float
        ``P_c = p0 - chi J`` [Pa] at ``time`` with that load still held.
    KF_applied : float
        ``K F`` [N] when the last load was applied (validity monitor).
    valid : bool
        False once ``K F`` at an application fell below the previous one.
    """

    time: float = 0.0
    F_int: float = 0.0
    KF_end: float = 0.0
    p_centre: float = 0.0
    KF_applied: float = 0.0
    valid: bool = True

    def J(self, const: DerivedConstants) -> float:
        """``J = int_0^t p0 exp(-chi (t - tau)) dtau`` [Pa s] (eq. (8.13));
        ``nan``-free: returns ``int p0 dtau`` is not tracked, so 0 for chi = 0."""
        if const.chi == 0.0:
            return 0.0
        return (_p0(self.KF_end, const) - self.p_centre) / const.chi


def _p0(KF: float, const: DerivedConstants) -> float:
    """``p0 = p0_coef (K F / C)^(2/3)`` [Pa], eqs. (2.7Phb), (3.11)."""
    if KF <= 0.0:
        return 0.0
    return const.p0_coef * math.cbrt(KF / const.C) ** 2


class LoadHistory:
    """Held-load integrator of the closed form: the FMU's whole behaviour.

    Usage: ``outputs(F)`` gives the outputs with load F applied now (direct
    feedthrough); ``step(F, h)`` holds F for h seconds and advances the state.
    Loads must be finite (checked by the caller); ``F < 0`` is taken as 0.
    """

    __slots__ = ("const", "state")

    def __init__(self, const: DerivedConstants, state: HistoryState | None = None):
        self.const = const
        self.state = state if state is not None else HistoryState()

    def KF_now(self, F: float) -> float:
        """``K F = F + chi F_int`` [N] with load F applied now, eq. (8.6)."""
        return max(F, 0.0) + self.const.chi * self.state.F_int

    def application_is_valid(self, F: float) -> bool:
        """Would applying F now keep the history valid? (DESIGN.md section 1:
        ``F_{n+1} + chi I_{n+1} >= F_n + chi I_n``)."""
        st = self.state
        return st.valid and self.KF_now(F) >= st.KF_applied * (1.0 - VALIDITY_RTOL)

    def centre_pressure_now(self, F: float) -> float:
        """``P_c = p0 - chi J`` [Pa] with load F applied now (eq. (8.13))."""
        st = self.state
        return st.p_centre + (_p0(self.KF_now(F), self.const) - _p0(st.KF_end, self.const))

    def outputs(self, F: float) -> ContactOutputs:
        """Outputs with load F applied now [SI].  ``F <= 0``: no contact."""
        valid = self.application_is_valid(F)
        if F <= 0.0:
            return ContactOutputs(0.0, 0.0, 0.0, 0.0, 0.0, valid, self.KF_now(F))
        c = self.const
        KF = self.KF_now(F)
        a = math.cbrt(math.sqrt(KF / c.C))
        a2 = a * a
        b = c.s * a
        return ContactOutputs(
            a=a,
            b=b,
            delta0=c.delta_coef * a2,
            p_max=max(self.centre_pressure_now(F), 0.0),
            contact_area=math.pi * a * b,
            valid=valid,
            KF=KF,
        )

    def step(self, F: float, h: float) -> HistoryState:
        """Hold load F [N] for h [s] > 0; return (and keep) the new state."""
        st = self.state
        c = self.const
        load = max(F, 0.0)
        Y0 = load + c.chi * st.F_int
        valid = self.application_is_valid(F)
        p_start = self.centre_pressure_now(F)
        x = c.chi * h
        if x > 0.0 and load > 0.0:
            beta = load / Y0
            p_end = math.exp(-x) * p_start + _p0(Y0, c) * (2.0 / 3.0) * beta * creep_kernel_G(x, beta)
        else:
            p_end = math.exp(-x) * p_start
        F_int = st.F_int + load * h
        self.state = HistoryState(
            time=st.time + h,
            F_int=F_int,
            KF_end=load + c.chi * F_int,
            p_centre=p_end,
            KF_applied=Y0,
            valid=valid,
        )
        return self.state

    def reset(self, time: float = 0.0) -> None:
        """Back to the unloaded state at ``time`` [s]."""
        self.state = replace(HistoryState(), time=time)
