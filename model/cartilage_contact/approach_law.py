"""The closed form in displacement control: the approach ``delta0(t)`` given,
the load ``F(t)`` an output (forward dynamics).

Eqs. (2.3Ph) and (2.7Phb) give ``delta0 = c a^2`` and ``a^6 = K F / C``, so
``K F`` is a function of the approach alone::

    K F = Y(delta0) = C (delta0 / c)^3       (delta0 > 0; 0 otherwise),

``c = delta_coef = (1/8)(1/R1 + s^2/R2)``.  With ``K F = F + chi int_0^t F``
(eq. (8.6)) the load is ``F = K^-1 Y``, eq. (8.7)::

    F(t) = Y(t) - chi int_0^t Y(tau) exp(-chi (t - tau)) dtau,

the same internal state as in load control: ``dF_int/dt = Y - chi F_int``,
``F = Y - chi F_int``.  The centre pressure is ``P_c = K^-1 p0`` as there,
``p0 = p0_coef a^4 = p0_coef (delta0/c)^2`` (eq. (3.11)).  It holds while the
approach does not decrease (the zone ``a^2 = delta0/c`` does not shrink,
eq. (1.15)).

Exact stepping
--------------
Three quantities are carried, each advanced by its own recursion, all of
whose terms are positive while the approach grows (no cancellation, whatever
``chi t``): ``F_int``, the load ``F`` itself and ``P_c``.  Over a step of
length ``L`` with the approach linear, ``delta0 = d + w u``, ``u = tau/L`` in
[0, 1], ``x = chi L``::

    F_int(L) = exp(-x) F_int + L int_0^1 exp(-x (1 - u)) Y(u) du
    F(L)     = exp(-x) F(0+) + int_0^1 exp(-x (1 - u)) dY/du du
    P_c(L)   = exp(-x) P_c(0+) + int_0^1 exp(-x (1 - u)) dp0/du du

(``dF/dt + chi F = dY/dt``, eq. (8.7) differentiated).  ``Y`` is a cubic and
``p0`` a quadratic in u, so each integral is a sum of
``phi_k(x) = int_0^1 exp(-x (1 - u)) u^k du`` (:func:`phi`).  A held
approach (``w = 0``) is the case ``Y`` constant: ``F`` and ``P_c`` decay as
``exp(-x)`` (relaxation), ``F_int`` tends to ``Y/chi``.  A new approach
applied at an instant makes ``Y`` and ``p0`` jump and ``F_int`` continuous:
``F`` and ``P_c`` jump by the jumps of ``Y`` and ``p0``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from .parameters import DerivedConstants

__all__ = [
    "ApproachLaw",
    "ApproachOutputs",
    "ApproachState",
    "phi",
    "KF_from_approach",
    "APPROACH_RTOL",
]

#: Relative tolerance of the monitor of the running maximum of the approach
#: (rounding): as ``VALIDITY_RTOL`` of load control.
APPROACH_RTOL = 1e-12
_PHI_SERIES_TERMS = 24


def phi(k: int, x: float) -> float:
    """``phi_k(x) = int_0^1 exp(-x (1 - u)) u^k du`` [dimensionless], k = 0..3, x >= 0.

    Series ``k! sum_j (-x)^j / (k + j + 1)!`` for ``x < 1`` (terms below
    ``1/(j+1)!``: 24 terms reach rounding); above, ``phi_0 = -expm1(-x)/x`` and
    ``phi_k = (1 - k phi_{k-1}) / x`` (integration by parts), which amplifies
    a relative error by at most ``k/x <= 3`` per step there.
    """
    if x < 1.0:
        total = 0.0
        term = 1.0 / (k + 1)  # j = 0: k!/(k+1)!
        for j in range(_PHI_SERIES_TERMS):
            total += term
            term *= -x / (k + j + 2)
        return total
    value = -math.expm1(-x) / x
    for n in range(1, k + 1):
        value = (1.0 - n * value) / x
    return value


def KF_from_approach(delta0: float, const: DerivedConstants) -> float:
    """``Y = K F = C (delta0/c)^3`` [N] (eqs. (2.3Ph), (2.7Phb)); 0 for ``delta0 <= 0`` [m]."""
    if delta0 <= 0.0:
        return 0.0
    return const.C * (delta0 / const.delta_coef) ** 3


def _p0(delta0: float, const: DerivedConstants) -> float:
    """``p0 = p0_coef (delta0/c)^2`` [Pa] (eq. (3.11) with ``a^2 = delta0/c``)."""
    if delta0 <= 0.0:
        return 0.0
    return const.p0_coef * (delta0 / const.delta_coef) ** 2


class ApproachState(NamedTuple):
    """Everything the closed form in displacement control carries from step to step.

    Attributes
    ----------
    time : float
        Time [s].
    F_int : float
        ``int_0^t F dtau`` [N s].
    delta0_end : float
        Approach [m] held at ``time`` (the last step's end value).
    F_end : float
        Load ``F = Y - chi F_int`` [N] at ``time`` with that approach held.
    p_centre : float
        ``P_c = K^-1 p0`` [Pa] at ``time`` with that approach held (eq. (8.13)).
    delta0_max : float
        Largest approach [m] so far, at any instant (the zone's largest extent).
    valid : bool
        False once the approach fell below ``delta0_max``.
    """

    time: float = 0.0
    F_int: float = 0.0
    delta0_end: float = 0.0
    F_end: float = 0.0
    p_centre: float = 0.0
    delta0_max: float = 0.0
    valid: bool = True


class ApproachOutputs(NamedTuple):
    """Outputs with an approach applied (SI units): load ``F`` [N], semi-axes
    ``a``, ``b`` [m], ``p_max`` [Pa], ``contact_area`` [m2], tangent
    ``stiffness = dF/d delta0`` [N/m] (history fixed), ``valid``, ``unloading``
    (the approach below its largest value so far), ``delta0`` [m] applied."""

    F: float
    a: float
    b: float
    p_max: float
    contact_area: float
    stiffness: float
    valid: bool
    unloading: bool
    delta0: float


class ApproachLaw:
    """Exact stepping of the closed form in displacement control (module docstring).

    ``outputs(delta0)``: the outputs with ``delta0`` [m] applied now (direct
    feedthrough); ``step(delta0, h)`` holds it for h [s]; ``step_linear(delta0,
    rate, h)`` lets it vary linearly.  ``delta0 <= 0``: no contact.  Non-finite
    values, bad step lengths and overflowing states raise :class:`ValueError`
    naming them (state unchanged).  Below the running maximum of the approach
    the closed form is continued and flagged (``valid`` false), ``F`` and
    ``p_max`` clipped at 0.
    """

    __slots__ = ("const", "state")

    def __init__(self, const: DerivedConstants, state: ApproachState | None = None):
        self.const = const
        self.state = state if state is not None else ApproachState()

    def shrinks(self, delta0: float) -> bool:
        """Is ``delta0`` [m] below the largest approach so far (by more than
        :data:`APPROACH_RTOL`): the zone inside its largest extent?"""
        return delta0 < self.state.delta0_max * (1.0 - APPROACH_RTOL)

    def load_now(self, delta0: float) -> float:
        """``F`` [N] with ``delta0`` [m] applied now (unclipped closed form)."""
        st = self.state
        c = self.const
        return st.F_end + (KF_from_approach(delta0, c) - KF_from_approach(st.delta0_end, c))

    def outputs(self, delta0: float) -> ApproachOutputs:
        """Outputs with ``delta0`` [m] applied now (class docstring)."""
        _check_finite(delta0)
        st = self.state
        c = self.const
        unloading = self.shrinks(delta0)
        valid = st.valid and not unloading
        if delta0 <= 0.0:
            return ApproachOutputs(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, valid, unloading, delta0)
        F = self.load_now(delta0)
        p = st.p_centre + (_p0(delta0, c) - _p0(st.delta0_end, c))
        a = math.sqrt(delta0 / c.delta_coef)
        b = c.s * a
        stiffness = 3.0 * KF_from_approach(delta0, c) / delta0
        return ApproachOutputs(
            F if F > 0.0 else 0.0,
            a,
            b,
            p if p > 0.0 else 0.0,
            math.pi * a * b,
            stiffness,
            valid,
            unloading,
            delta0,
        )

    def step(self, delta0: float, h: float) -> ApproachState:
        """Hold ``delta0`` [m] for h [s] >= 0; return (and keep) the new state."""
        return self.step_linear(delta0, 0.0, h)

    def step_linear(self, delta0: float, rate: float, h: float) -> ApproachState:
        """Let the approach vary linearly, ``delta0(tau) = delta0 + rate tau``
        [m] on ``[t, t + h)`` (rate [m/s], h [s] >= 0); return (and keep) the
        new state.  Exact (module docstring); the step is cut where the
        approach crosses 0 (no contact on the side below)."""
        _check_finite(delta0)
        if not math.isfinite(rate):
            raise ValueError(f"approach rate d(delta0)/dt = {rate!r} m/s must be finite")
        if not 0.0 <= h < math.inf:
            raise ValueError(f"step length h = {h!r} s must be finite and >= 0")
        st = self.state
        c = self.const
        chi = c.chi
        d_end = delta0 + rate * h
        if not math.isfinite(d_end):
            raise ValueError(f"approach delta0 = {delta0!r} m at rate {rate!r} m/s over h = {h!r} s overflows")
        valid = st.valid and not self.shrinks(delta0)
        if rate < 0.0 and d_end < max(st.delta0_max, delta0) * (1.0 - APPROACH_RTOL):
            valid = False
        F = self.load_now(delta0)
        p = st.p_centre + (_p0(delta0, c) - _p0(st.delta0_end, c))
        F_int = st.F_int
        t_cross = -delta0 / rate if rate != 0.0 else -1.0
        cuts = [0.0, t_cross, h] if 0.0 < t_cross < h else [0.0, h]
        for ta, tb in zip(cuts[:-1], cuts[1:], strict=True):
            L = tb - ta
            x = chi * L
            decay = math.exp(-x)
            d_a = delta0 + rate * ta
            w = rate * L
            if ta > 0.0:  # starts at the zero crossing
                d_a = 0.0
            mid = d_a + 0.5 * w
            if mid > 0.0:
                F_int = decay * F_int + L * _cubic_integral(c, d_a, w, x)
                F = decay * F + _dY_integral(c, d_a, w, x)
                p = decay * p + _dp0_integral(c, d_a, w, x)
            else:  # no contact: Y = 0 on the segment
                F_int = decay * F_int
                F = decay * F
                p = decay * p
        if not all(map(math.isfinite, (F_int, F, p))):
            raise ValueError(
                f"approach delta0 = {delta0!r} m (rate {rate!r} m/s) over h = {h!r} s leaves the floating-point "
                f"range (F = {F!r} N, int F = {F_int!r} N s, P_c = {p!r} Pa)"
            )
        self.state = ApproachState(
            time=st.time + h,
            F_int=F_int,
            delta0_end=d_end,
            F_end=F,
            p_centre=p,
            delta0_max=max(st.delta0_max, delta0, d_end),
            valid=valid,
        )
        return self.state


def _check_finite(delta0: float) -> None:
    if not -math.inf < delta0 < math.inf:
        raise ValueError(f"approach delta0 = {delta0!r} m must be finite")


def _cubic_integral(c: DerivedConstants, d: float, w: float, x: float) -> float:
    """``int_0^1 exp(-x (1-u)) Y(d + w u) du`` [N], ``Y = (C/c^3) (d + w u)^3``."""
    k3 = c.C / c.delta_coef**3
    return k3 * (d**3 * phi(0, x) + 3.0 * d * d * w * phi(1, x) + 3.0 * d * w * w * phi(2, x) + w**3 * phi(3, x))


def _dY_integral(c: DerivedConstants, d: float, w: float, x: float) -> float:
    """``int_0^1 exp(-x (1-u)) dY/du du`` [N], ``dY/du = 3 (C/c^3) w (d + w u)^2``."""
    if w == 0.0:
        return 0.0
    k3 = c.C / c.delta_coef**3
    return 3.0 * k3 * w * (d * d * phi(0, x) + 2.0 * d * w * phi(1, x) + w * w * phi(2, x))


def _dp0_integral(c: DerivedConstants, d: float, w: float, x: float) -> float:
    """``int_0^1 exp(-x (1-u)) dp0/du du`` [Pa], ``dp0/du = 2 (p0_coef/c^2) w (d + w u)``."""
    if w == 0.0:
        return 0.0
    k2 = c.p0_coef / c.delta_coef**2
    return 2.0 * k2 * w * (d * phi(0, x) + w * phi(1, x))
