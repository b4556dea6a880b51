"""The contact pressure field P(x1, x2, t), eqs. (8.12)-(8.17) (Argatov & Mishuris).

For a load history whose contact zone never shrinks (``K F`` non-decreasing,
eq. (1.15)), ``K P = p`` with ``p = p0(t) (1 - x1^2/a^2 - x2^2/b^2)_+^2``
(eqs. (3.5), (8.8)), so ``P = K^-1 p`` (eqs. (8.7), (8.11), (8.12)).

Everything depends on the point only through the *elliptic radius squared*
``rho = x1^2 + x2^2/s^2`` [m2], because ``b = s a``.  With
``A(t) = a(t)^2 = (K F(t)/C)^(1/3)`` [m2] (eq. (2.7Phb)) and
``p0 = p0_coef A^2`` (eq. (3.11)), ``p = p0_coef (A(t) - rho)_+^2`` and a point
enters the contact zone at ``t*(rho)``, the first time with ``A > rho``, i.e.
``K F(t*) = C rho^3`` (eq. (8.15); ``t* = 0`` inside the initial zone, eq. (8.13)).

Evaluation (no cancellation)
----------------------------
Eq. (8.14) is ``P = p0_coef [(A_t - rho)^2 - chi int_{t*}^t (A - rho)^2 w dtau]``,
``w = exp(-chi (t - tau))``, a difference of two positive terms.  With
``delta = A_t - rho`` and ``D(tau) = A_t - A(tau)`` (``0 <= D <= delta`` on
``[t*, t]``), ``(A - rho)^2 = delta^2 - D (2 delta - D)`` and
``chi int_{t*}^t w = 1 - exp(-chi (t - t*))``, so exactly::

    P = p0_coef [ delta^2 exp(-chi (t - t*)) + chi int_{t*}^t D (2 delta - D) w dtau ]

Both terms are non-negative (P >= 0 holds to rounding, as eq. (1.11) asks)
and the sum loses no digits near the contour or after long creep.

The integral runs over a panel mesh of ``[t_on, t]`` (``t_on``: first time
with ``K F > 0``): the load's breakpoints, panels of ``chi`` x width <= 2,
and panels graded geometrically towards a piece start where ``K F`` is small
compared with its growth over the piece (the ``A ~ tau^(1/3)`` onset of a ramp),
with Gauss-Legendre nodes on each panel.  Point-independent panel moments
``int D w`` and ``int D^2 w`` are summed from the end; per point only the
panel holding ``t*`` is integrated afresh, from ``t*``.  ``t*`` is found by
bisection of ``K F(tau) > C rho^3`` inside that panel (an error dt in ``t*``
changes P by O(dt^3)).  For the held loads of an FMU master
(:class:`SampledLoad` with ``interpolation="hold"``) ``K F`` jumps at each
application and the contact zone jumps with it; eq. (8.12) with its Heaviside
factor covers that (``t*`` is then the application time).

Maximum at the centre: integrating eq. (8.7) by parts,
``P = p0_coef int_[0,t] exp(-chi (t - tau)) d_tau (A(tau) - rho)_+^2``; while A
grows, every increment ``(A2 - rho)_+^2 - (A1 - rho)_+^2`` (A2 >= A1) is
non-increasing in rho, and the weights are positive.  So P is non-increasing
in rho for every admissible history, and ``max P = P(0, 0, t)`` (eq. (8.13)),
the FMU's ``p_max``.

Validity: the field is the solution only while ``K F`` never decreases
(``dF/dt + chi F >= 0``, eq. (1.15)).  The evaluation checks this on
its time mesh and raises :class:`ValueError` otherwise.  A held load that
steps *down* makes ``K F`` jump down, so held histories must be non-decreasing
(the FMU's monitor, which compares ``K F`` at applications only, is weaker).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .parameters import DerivedConstants

__all__ = [
    "LoadPath",
    "CallableLoad",
    "SampledLoad",
    "step_load",
    "ramp_load",
    "ramp_hold_load",
    "held_load",
    "PressureField",
    "FieldMaximum",
    "pressure",
    "centre_pressure",
    "t_star",
    "t_star_step",
    "pressure_maximum",
]

#: Gauss-Legendre nodes per panel.
_NODES = 20
#: Geometric grading ratio towards a (near-)singular piece start.
_SIGMA = 0.25
#: Maximum number of grading levels (0.25**24 ~ 4e-15).
_MAX_LEVELS = 24
#: Largest chi x panel width inside the near region.
_CHI_WIDTH = 2.0
#: Panels further back than this many 1/chi carry weights < exp(-60): one panel per piece.
_FAR = 60.0
#: Relative tolerance (of K F(t)) for the monotonicity check.
_KF_RTOL = 1e-12
#: Bisection steps for t* inside one panel (2^-48 of its width).
_BISECTIONS = 48


# --------------------------------------------------------------------------- load paths


def _as_float_array(x: ArrayLike, name: str) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr[~np.isfinite(arr)].ravel()[:3]}")
    return arr


class LoadPath:
    """A load history F(t) [N] for t >= 0 (base class).

    Subclasses give ``F`` (right-continuous), ``F_int`` = ``int_0^t F dtau``
    [N s] and the breakpoints where F or its derivative may be non-smooth.
    All methods take and return NumPy arrays (vectorised).
    """

    #: Sub-panels per smooth piece (callables get more, their smoothness is unknown).
    subdivisions: int = 1

    def F(self, t: np.ndarray) -> np.ndarray:  # pragma: no cover - interface
        """Load F(t) [N] (right-continuous at jumps)."""
        raise NotImplementedError

    def F_int(self, t: np.ndarray) -> np.ndarray:  # pragma: no cover - interface
        """``int_0^t F dtau`` [N s]."""
        raise NotImplementedError

    def F_left(self, t: np.ndarray) -> np.ndarray:
        """Left limit F(t-) [N] (differs from F at a jump)."""
        t = np.asarray(t, dtype=float)
        return np.where(t > 0.0, self.F(np.nextafter(t, -np.inf)), 0.0)

    def breakpoints(self, t_end: float) -> np.ndarray:
        """Times in (0, t_end) [s] where F may jump or have a kink."""
        return np.empty(0)

    def KF(self, t: ArrayLike, chi: float) -> np.ndarray:
        """``K F(t) = F + chi int_0^t F dtau`` [N], eq. (8.6) (right value)."""
        t = np.asarray(t, dtype=float)
        return self.F(t) + chi * self.F_int(t)

    def KF_left(self, t: ArrayLike, chi: float) -> np.ndarray:
        """``K F(t-)`` [N] (left limit; F_int is continuous)."""
        t = np.asarray(t, dtype=float)
        return self.F_left(t) + chi * self.F_int(t)

    def onset(self, chi: float, t_end: float) -> float:
        """``t_on`` [s]: the last time in [0, t_end] with ``K F <= 0`` before
        contact starts (0 if ``K F(0) > 0``).  Assumes ``K F(t_end) > 0``."""
        if float(self.KF(0.0, chi)) > 0.0:
            return 0.0
        lo, hi = 0.0, float(t_end)
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if mid <= lo or mid >= hi:
                break
            if float(self.KF(mid, chi)) > 0.0:
                hi = mid
            else:
                lo = mid
        return lo


class CallableLoad(LoadPath):
    """Load given by vectorised callables.

    Parameters
    ----------
    F : callable
        ``F(t)`` [N] for an array t [s] >= 0, non-negative, right-continuous.
    F_int : callable
        ``int_0^t F dtau`` [N s], exact (it enters ``K F``, eq. (8.6)).
    breakpoints : sequence of float, optional
        Times [s] where F jumps or has a kink (e.g. the end of a ramp).  The
        quadrature splits there; between breakpoints F should be smooth.
    subdivisions : int, optional
        Panels per smooth piece before grading (default 4).
    """

    def __init__(
        self,
        F: Callable[[np.ndarray], ArrayLike],
        F_int: Callable[[np.ndarray], ArrayLike],
        breakpoints: Sequence[float] = (),
        subdivisions: int = 4,
    ):
        self._F = F
        self._F_int = F_int
        bp = _as_float_array(breakpoints, "breakpoints").ravel()
        self._breakpoints = np.unique(bp[bp > 0.0])
        if subdivisions < 1:
            raise ValueError(f"subdivisions must be >= 1, got {subdivisions}")
        self.subdivisions = int(subdivisions)

    def F(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return np.broadcast_to(np.asarray(self._F(t), dtype=float), t.shape)

    def F_int(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return np.broadcast_to(np.asarray(self._F_int(t), dtype=float), t.shape)

    def breakpoints(self, t_end: float) -> np.ndarray:
        return self._breakpoints[self._breakpoints < t_end]


class SampledLoad(LoadPath):
    """Load given by samples ``(t_i, F_i)``, held or linearly interpolated.

    Parameters
    ----------
    times : array_like
        Sample times [s], strictly increasing, ``times[0] >= 0``.
    loads : array_like
        Loads [N] >= 0 at those times.
    interpolation : {"hold", "linear"}
        ``"hold"``: F = F_i on ``[t_i, t_{i+1})`` (the FMI 2.0 co-simulation
        master's semantics without input derivatives (README, "Semantics"):
        the load set before ``doStep(t_i, h)`` holds over the step).
        ``"linear"``: F piecewise linear through the samples.
        In both cases F = 0 before ``times[0]`` and F = ``loads[-1]`` after
        ``times[-1]``.
    """

    def __init__(self, times: ArrayLike, loads: ArrayLike, interpolation: str = "hold"):
        t = _as_float_array(times, "times").ravel()
        F = _as_float_array(loads, "loads").ravel()
        if t.size == 0 or t.size != F.size:
            raise ValueError(f"times and loads must be non-empty and of equal length, got {t.size} and {F.size}")
        if t[0] < 0.0 or np.any(np.diff(t) <= 0.0):
            raise ValueError("times must be >= 0 and strictly increasing")
        if np.any(F < 0.0):
            i = int(np.argmax(F < 0.0))
            raise ValueError(
                f"loads[{i}] = {F[i]!r} < 0: a tensile load carries no contact; pass max(F, 0) if that is meant"
            )
        if interpolation not in ("hold", "linear"):
            raise ValueError(f"interpolation must be 'hold' or 'linear', got {interpolation!r}")
        self.times = t
        self.loads = F
        self.interpolation = interpolation
        dt = np.diff(t)
        if interpolation == "hold":
            pieces = F[:-1] * dt
        else:
            pieces = 0.5 * (F[:-1] + F[1:]) * dt
        #: int_0^{t_i} F dtau at the sample times [N s].
        self._I = np.concatenate(([0.0], np.cumsum(pieces)))

    def _index(self, t: np.ndarray) -> np.ndarray:
        return np.searchsorted(self.times, t, side="right") - 1

    def F(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        i = self._index(t)
        ic = np.clip(i, 0, self.times.size - 1)
        if self.interpolation == "hold":
            value = self.loads[ic]
        else:
            value = np.interp(t, self.times, self.loads)
        return np.where(i >= 0, value, 0.0)

    def F_left(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        if self.interpolation == "linear":
            return np.where(t > self.times[0], self.F(t), 0.0)
        i = np.searchsorted(self.times, t, side="left") - 1
        return np.where(i >= 0, self.loads[np.clip(i, 0, None)], 0.0)

    def F_int(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        i = self._index(t)
        ic = np.clip(i, 0, self.times.size - 1)
        u = t - self.times[ic]
        if self.interpolation == "hold":
            extra = self.loads[ic] * u
        else:
            nxt = np.clip(ic + 1, 0, self.times.size - 1)
            span = self.times[nxt] - self.times[ic]
            slope = np.where(nxt > ic, (self.loads[nxt] - self.loads[ic]) / np.where(span > 0, span, 1.0), 0.0)
            # Past the last sample the load is held: slope 0 there.
            slope = np.where(t < self.times[-1], slope, 0.0)
            extra = self.loads[ic] * u + 0.5 * slope * u * u
        return np.where(i >= 0, self._I[ic] + extra, 0.0)

    def breakpoints(self, t_end: float) -> np.ndarray:
        return self.times[(self.times > 0.0) & (self.times < t_end)]

    def onset(self, chi: float, t_end: float) -> float:
        positive = np.nonzero(self.loads > 0.0)[0]
        if positive.size == 0:
            return math.inf
        i = int(positive[0])
        if self.interpolation == "linear" and i > 0:
            return float(self.times[i - 1])
        return float(self.times[i])


def step_load(F0: float) -> CallableLoad:
    """Step load ``F(t) = F0`` [N] for t >= 0 (the paper's "stepwise loading", eq. (8.16))."""
    F0 = float(F0)
    if not (math.isfinite(F0) and F0 > 0.0):
        raise ValueError(f"step load F0 = {F0!r} must be finite and > 0")
    return CallableLoad(lambda t: np.full_like(t, F0), lambda t: F0 * t, subdivisions=1)


def ramp_load(rate: float) -> CallableLoad:
    """Ramp ``F(t) = rate t`` [N] (rate [N/s] > 0) from zero."""
    rate = float(rate)
    if not (math.isfinite(rate) and rate > 0.0):
        raise ValueError(f"ramp rate = {rate!r} must be finite and > 0")
    return CallableLoad(lambda t: rate * t, lambda t: 0.5 * rate * t * t)


def ramp_hold_load(F_max: float, t_ramp: float) -> CallableLoad:
    """Ramp from 0 to ``F_max`` [N] over ``t_ramp`` [s], then hold."""
    F_max, t_ramp = float(F_max), float(t_ramp)
    if not (math.isfinite(F_max) and F_max > 0.0 and math.isfinite(t_ramp) and t_ramp > 0.0):
        raise ValueError(f"ramp-hold needs finite F_max > 0 and t_ramp > 0, got {F_max!r}, {t_ramp!r}")

    def F(t: np.ndarray) -> np.ndarray:
        return F_max * np.minimum(t / t_ramp, 1.0)

    def F_int(t: np.ndarray) -> np.ndarray:
        return np.where(t < t_ramp, 0.5 * F_max * t * t / t_ramp, F_max * (t - 0.5 * t_ramp))

    return CallableLoad(F, F_int, breakpoints=(t_ramp,))


def held_load(times: ArrayLike, loads: ArrayLike) -> SampledLoad:
    """The held (piecewise-constant) history an FMU sees: load ``loads[i]`` [N]
    set before ``doStep(times[i], times[i+1] - times[i])``; the last one holds
    on.  Same as ``SampledLoad(times, loads, "hold")``."""
    return SampledLoad(times, loads, "hold")


def _as_load_path(load: LoadPath | float | tuple) -> LoadPath:
    if isinstance(load, LoadPath):
        return load
    if isinstance(load, tuple) and len(load) == 2 and all(callable(f) for f in load):
        return CallableLoad(load[0], load[1])
    if isinstance(load, (int, float)) and not isinstance(load, bool):
        return step_load(load)
    raise TypeError(
        "load must be a LoadPath (CallableLoad, SampledLoad, step_load(...)), a number (step load) "
        f"or a pair of callables (F, F_int); got {type(load).__name__}"
    )


# --------------------------------------------------------------------------- the field


@dataclass(frozen=True)
class _Tables:
    """Quadrature tables of ``[t_on, t]`` for one evaluation time t."""

    t: float
    A_t: float  # a(t)^2 [m2]
    KF_t: float  # K F(t) [N]
    edges: np.ndarray  # panel edges b_0 = t_on < ... < b_N = t
    V: np.ndarray  # [KF(b_0+), KF(b_1-), KF(b_1+), ..., KF(b_N-), KF(t)], non-decreasing
    R1: np.ndarray  # suffix sums of int D w over panels j.., length N+1
    R2: np.ndarray  # suffix sums of int D^2 w


@dataclass(frozen=True)
class FieldMaximum:
    """Maximum of P over the contact zone at one time.

    Attributes
    ----------
    value : float
        ``max P`` [Pa].
    rho : float
        ``x1^2 + x2^2/s^2`` [m2] where it is attained (0 = centre).  P
        depends on the point only through rho, so the maximum holds on the
        whole ellipse ``rho = const``.
    x1, x2 : float
        One such point [m] (on the x1 axis: ``x1 = sqrt(rho)``, ``x2 = 0``).
    at_centre : bool
        True when the maximum is at the centre (rho = 0).
    """

    value: float
    rho: float
    x1: float
    x2: float
    at_centre: bool


class PressureField:
    """Contact pressure P(x1, x2, t) [Pa] for a monotone load history, eq. (8.12).

    Parameters
    ----------
    const : DerivedConstants
        Derived constants (scalar fields): ``s``, ``chi`` [1/s], ``C`` [N/m6],
        ``p0_coef`` [Pa/m4].
    load : LoadPath, float or (F, F_int)
        The load history: a :class:`LoadPath` (:func:`step_load`,
        :func:`ramp_hold_load`, :class:`SampledLoad`, :func:`held_load`,
        :class:`CallableLoad`), a number (step load [N]) or a pair of
        vectorised callables ``(F(t) [N], int_0^t F [N s])``.
    nodes : int, optional
        Gauss-Legendre nodes per panel (default 20).

    Notes
    -----
    Coordinates x1, x2 [m] are along the principal axes of the gap (``a``
    along x1).  Results are cached per evaluation time (tables of the time
    mesh), so evaluating many points at one time is cheap.
    """

    def __init__(self, const: DerivedConstants, load: LoadPath | float | tuple, *, nodes: int = _NODES):
        self.const = const
        self.load = _as_load_path(load)
        for name in ("s", "chi", "C", "p0_coef"):
            v = getattr(const, name)
            if np.ndim(v) != 0:
                raise ValueError(f"PressureField needs scalar constants; const.{name} has shape {np.shape(v)}")
        self._s = float(const.s)
        self._chi = float(const.chi)
        self._C = float(const.C)
        self._p0c = float(const.p0_coef)
        xi, wi = np.polynomial.legendre.leggauss(int(nodes))
        self._xi = xi
        self._wi = wi
        self._cache: OrderedDict[float, _Tables | None] = OrderedDict()
        self._t_on: float | None = None

    # ----------------------------------------------------------------- basics

    def KF(self, t: ArrayLike) -> np.ndarray:
        """``K F(t)`` [N], eq. (8.6)."""
        return self.load.KF(_times(t), self._chi)

    def A(self, t: ArrayLike) -> np.ndarray:
        """``a(t)^2 = (K F/C)^(1/3)`` [m2], eq. (2.7Phb)."""
        return np.cbrt(np.maximum(self.KF(t), 0.0) / self._C)

    def semi_axes(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Semi-axes ``a(t)`` along x1 and ``b(t) = s a(t)`` along x2 [m], eqs. (2.7Phb), (3.7)."""
        a = np.sqrt(self.A(t))
        return a, self._s * a

    def p0(self, t: ArrayLike) -> np.ndarray:
        """Auxiliary pressure ``p0(t) = p0_coef a^4`` [Pa], eq. (3.11): the peak of ``K P``."""
        A = self.A(t)
        return self._p0c * A * A

    def rho(self, x1: ArrayLike, x2: ArrayLike) -> np.ndarray:
        """``rho = x1^2 + x2^2/s^2`` [m2]: the point lies on the contour when ``rho = a(t)^2``."""
        x1 = _as_float_array(x1, "x1")
        x2 = _as_float_array(x2, "x2")
        return x1 * x1 + (x2 / self._s) ** 2

    # ----------------------------------------------------------------- tables

    def _onset(self, t: float) -> float:
        if self._t_on is None:
            self._t_on = float(self.load.onset(self._chi, t))
        return self._t_on

    def _tables(self, t: float) -> _Tables | None:
        if t in self._cache:
            self._cache.move_to_end(t)
            return self._cache[t]
        tab = self._build_tables(t)
        self._cache[t] = tab
        if len(self._cache) > 16:
            self._cache.popitem(last=False)
        return tab

    def _build_tables(self, t: float) -> _Tables | None:
        chi, load = self._chi, self.load
        KF_t = float(load.KF(t, chi))
        if not math.isfinite(KF_t):
            raise ValueError(f"K F({t!r} s) = {KF_t!r} N is not finite: the load history gives F or int F = NaN/inf")
        if not KF_t > 0.0:
            return None
        t_on = self._onset(t)
        if not t_on <= t:  # pragma: no cover - guarded by KF_t > 0
            return None
        # Pieces between breakpoints (and the start of the far region).
        cuts = [t_on, t]
        bp = load.breakpoints(t)
        cuts.extend(float(b) for b in bp if t_on < b < t)
        t_far = t - _FAR / chi if chi > 0.0 else -math.inf
        if t_on < t_far:
            cuts.append(t_far)
        cuts = np.unique(np.asarray(cuts, dtype=float))
        edges = [cuts[:1]]
        if cuts.size > 1:
            starts, ends = cuts[:-1], cuts[1:]
            KF_s = load.KF(starts, chi)
            KF_e = load.KF_left(ends, chi)
            for lo, hi, k0, k1 in zip(starts.tolist(), ends.tolist(), KF_s.tolist(), KF_e.tolist(), strict=True):
                edges.append(self._piece_edges(lo, hi, k0, k1, far=hi <= t_far)[1:])
        b = np.concatenate(edges)
        N = b.size - 1
        # Node tables.
        if N > 0:
            half = 0.5 * (b[1:] - b[:-1])
            mid = 0.5 * (b[1:] + b[:-1])
            tau = mid[:, None] + half[:, None] * self._xi[None, :]
            KF_nodes = load.KF(tau, chi)
            KF_start = load.KF(b[:-1], chi)
            KF_end = load.KF_left(b[1:], chi)
            seq = np.concatenate([KF_start[:, None], KF_nodes, KF_end[:, None]], axis=1).ravel()
            seq = np.append(seq, KF_t)
            _check_monotone(seq, np.concatenate([np.repeat(b[:-1], self._xi.size + 2), [t]]), KF_t)
            A_t = math.cbrt(KF_t / self._C)
            A_nodes = np.cbrt(np.maximum(KF_nodes, 0.0) / self._C)
            D = np.clip(A_t - A_nodes, 0.0, None)
            w = np.exp(-chi * (t - tau)) * half[:, None] * self._wi[None, :]
            S1 = np.sum(D * w, axis=1)
            S2 = np.sum(D * D * w, axis=1)
            R1 = np.append(np.cumsum(S1[::-1])[::-1], 0.0)
            R2 = np.append(np.cumsum(S2[::-1])[::-1], 0.0)
            V = np.empty(2 * N + 1)
            V[0:-1:2] = KF_start
            V[1:-1:2] = KF_end
            V[-1] = KF_t
        else:
            A_t = math.cbrt(KF_t / self._C)
            V = np.array([KF_t])
            R1 = R2 = np.zeros(1)
        V = np.maximum.accumulate(V)
        return _Tables(t=t, A_t=A_t, KF_t=KF_t, edges=b, V=V, R1=R1, R2=R2)

    def _piece_edges(self, lo: float, hi: float, KF_lo: float, KF_hi: float, far: bool) -> np.ndarray:
        """Panel edges of one smooth piece [lo, hi]."""
        if far:
            return np.array([lo, hi])
        W = hi - lo
        n = max(self.load.subdivisions, math.ceil(self._chi * W / _CHI_WIDTH))
        w1 = W / n
        # Distance from lo to the (extrapolated) zero of K F, estimated from the secant.
        if KF_lo <= 0.0:
            levels = _MAX_LEVELS
        elif KF_hi > KF_lo:
            d = KF_lo * W / (KF_hi - KF_lo)
            levels = 0 if d >= w1 else min(_MAX_LEVELS, math.ceil(math.log(d / w1) / math.log(_SIGMA)))
        else:
            levels = 0
        if n == 1 and not levels:
            return np.array([lo, hi])
        sub = lo + W * np.arange(n + 1) / n
        sub[-1] = hi
        if levels:
            graded = lo + w1 * _SIGMA ** np.arange(levels, 0, -1)
            sub = np.concatenate([[lo], graded, sub[1:]])
        return sub

    # ----------------------------------------------------------------- t*

    def _locate(self, tab: _Tables, r: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Panel index j and t* for points with ``rho < A_t``; ``in_panel`` is
        False where t* is the panel start ``b_j`` (initial zone or a jump)."""
        target = self._C * r**3
        k = np.searchsorted(tab.V, target, side="right")
        k = np.where(target > 0.0, k, 0)  # the centre enters at t_on exactly
        # rho < A_t may still give C rho^3 >= K F(t) by rounding: such points enter at t
        k = np.minimum(k, tab.V.size - 1)
        j = k // 2
        in_panel = (k % 2) == 1
        ts = tab.edges[np.minimum(j, tab.edges.size - 1)].copy()
        if np.any(in_panel):
            jj = j[in_panel]
            lo = tab.edges[jj].copy()
            hi = tab.edges[jj + 1].copy()
            tg = target[in_panel]
            for _ in range(_BISECTIONS):
                mid = 0.5 * (lo + hi)
                above = self.load.KF(mid, self._chi) > tg
                hi = np.where(above, mid, hi)
                lo = np.where(above, lo, mid)
            ts[in_panel] = 0.5 * (lo + hi)
        return j, in_panel, ts

    def t_star(self, x1: ArrayLike, x2: ArrayLike, t_max: float) -> np.ndarray:
        """``t*(x1, x2)`` [s]: when the contact contour first reaches the point,
        eq. (8.15) ``K F(t*) = C (x1^2 + x2^2/s^2)^3``, solved for a general
        monotone load (bracketed bisection).

        Parameters
        ----------
        x1, x2 : array_like
            Coordinates [m] (broadcast together).
        t_max : float
            Horizon [s]: points not reached by ``t_max`` get ``inf``.

        Returns
        -------
        ndarray
            ``t*`` [s]; ``t_on`` (0 for a load applied at t = 0) inside the
            initial contact zone (eq. (8.13)); ``inf`` if not reached.
        """
        rho = self.rho(x1, x2)
        t_max = _scalar_time(t_max)
        out = np.full(rho.shape, np.inf)
        tab = self._tables(t_max)
        if tab is None:
            return out
        inside = rho < tab.A_t
        if np.any(inside):
            _, _, ts = self._locate(tab, rho[inside])
            out[inside] = ts
        return out

    # ----------------------------------------------------------------- P

    def profile(self, rho: ArrayLike, t: float) -> np.ndarray:
        """P [Pa] as a function of ``rho = x1^2 + x2^2/s^2`` [m2] at time t [s].

        Eq. (8.12), evaluated as ``p0_coef [delta^2 e^{-chi (t - t*)} +
        chi int_{t*}^t D (2 delta - D) e^{-chi (t - tau)} dtau]`` (module
        docstring); 0 outside the contact zone (eq. (1.11b)).
        """
        rho = _as_float_array(rho, "rho")
        t = _scalar_time(t)
        out = np.zeros(rho.shape)
        tab = self._tables(t)
        if tab is None:
            return out
        inside = rho < tab.A_t
        if not np.any(inside):
            return out
        r = rho[inside]
        delta = tab.A_t - r
        j, in_panel, ts = self._locate(tab, r)
        chi = self._chi
        if chi == 0.0:
            out[inside] = self._p0c * delta * delta
            return out
        # Full panels after t*: from j+1 when t* lies inside panel j, from j when t* = b_j.
        first_full = np.where(in_panel, j + 1, j)
        integral = 2.0 * delta * tab.R1[first_full] - tab.R2[first_full]
        if np.any(in_panel):
            sel = np.nonzero(in_panel)[0]
            lo = ts[sel]
            hi = tab.edges[j[sel] + 1]
            half = 0.5 * (hi - lo)
            tau = 0.5 * (hi + lo)[:, None] + half[:, None] * self._xi[None, :]
            A = np.cbrt(np.maximum(self.load.KF(tau, chi), 0.0) / self._C)
            d = delta[sel][:, None]
            D = np.clip(tab.A_t - A, 0.0, d)
            g = D * (2.0 * d - D) * np.exp(-chi * (t - tau))
            integral[sel] += half * (g @ self._wi)
        out[inside] = self._p0c * (delta * delta * np.exp(-chi * (t - ts)) + chi * integral)
        return out

    def pressure(self, x1: ArrayLike, x2: ArrayLike, t: ArrayLike) -> np.ndarray:
        """Contact pressure ``P(x1, x2, t)`` [Pa], eqs. (8.12)-(8.14).

        Parameters
        ----------
        x1, x2 : array_like
            Coordinates [m] along the principal axes of the gap.
        t : array_like
            Time(s) [s] >= 0; broadcast with x1, x2 (each distinct time builds
            its own quadrature tables, so prefer few times and many points).

        Returns
        -------
        ndarray
            P [Pa], >= 0, of the broadcast shape; 0 outside the contact ellipse.
        """
        x1b, x2b, tb = np.broadcast_arrays(
            _as_float_array(x1, "x1"), _as_float_array(x2, "x2"), _as_float_array(t, "t")
        )
        rho = self.rho(x1b, x2b)
        out = np.zeros(rho.shape)
        if tb.size == 0:
            return out
        times = np.unique(tb)
        if times.size == 1:
            return self.profile(rho, float(times[0]))
        for tv in times:
            sel = tb == tv
            out[sel] = self.profile(rho[sel], float(tv))
        return out

    def centre_pressure(self, t: ArrayLike) -> np.ndarray:
        """Centre pressure ``P(0, 0, t) = p0(t) - chi J(t)`` [Pa], eq. (8.13)
        (vectorised over t; the quantity the FMU reports as ``p_max``)."""
        t = _times(t)
        flat = t.ravel()
        out = np.array([self.profile(np.zeros(1), float(tv))[0] for tv in flat])
        return out.reshape(t.shape)

    def maximum(self, t: float, n_grid: int = 513) -> FieldMaximum:
        """Maximum of P over the contact zone at time t [s].

        P is sampled at ``n_grid`` radii ``r = sqrt(rho)`` in ``[0, a(t)]``
        and the best sample refined by bounded scalar minimisation.
        """
        from scipy.optimize import minimize_scalar  # noqa: PLC0415

        t = _scalar_time(t)
        tab = self._tables(t)
        if tab is None:
            return FieldMaximum(0.0, 0.0, 0.0, 0.0, True)
        a_t = math.sqrt(tab.A_t)
        r = a_t * np.linspace(0.0, 1.0, n_grid)
        P = self.profile(r * r, t)
        i = int(np.argmax(P))
        if i == 0:
            return FieldMaximum(float(P[0]), 0.0, 0.0, 0.0, True)
        lo, hi = r[i - 1], r[min(i + 1, n_grid - 1)]
        res = minimize_scalar(
            lambda x: -self.profile(np.array([x * x]), t)[0],
            bounds=(lo, hi),
            method="bounded",
            options={"xatol": 1e-12 * a_t},
        )
        best_r, best_P = (float(res.x), float(-res.fun)) if -res.fun > P[i] else (float(r[i]), float(P[i]))
        return FieldMaximum(best_P, best_r * best_r, best_r, 0.0, False)


def _check_monotone(seq: np.ndarray, when: np.ndarray, KF_t: float) -> None:
    drops = np.diff(seq) < -_KF_RTOL * KF_t
    if np.any(drops):
        i = int(np.argmax(drops))
        raise ValueError(
            f"K F decreases near t = {when[i + 1]:.6g} s (from {seq[i]:.6g} N to {seq[i + 1]:.6g} N): the "
            "closed-form pressure field needs a contact zone that never shrinks, dF/dt + chi F >= 0 "
            "(eq. (1.15)); a held load must not step down"
        )


def _times(t: ArrayLike) -> np.ndarray:
    t = _as_float_array(t, "t")
    if np.any(t < 0.0):
        raise ValueError(f"times must be >= 0, got {t[t < 0.0].ravel()[:3]}")
    return t


def _scalar_time(t: float) -> float:
    arr = _times(t)
    if arr.ndim != 0 and arr.size != 1:
        raise ValueError(f"expected a single time, got shape {arr.shape}")
    return float(arr.reshape(()))


# --------------------------------------------------------------------------- functional API


def pressure(
    const: DerivedConstants, load: LoadPath | float | tuple, x1: ArrayLike, x2: ArrayLike, t: ArrayLike
) -> np.ndarray:
    """Contact pressure ``P(x1, x2, t)`` [Pa], eq. (8.12) (see :class:`PressureField`).

    Parameters
    ----------
    const : DerivedConstants
        Derived constants of one parameter set.
    load : LoadPath, float or (F, F_int)
        Load history (a number is a step load [N]).
    x1, x2 : array_like
        Coordinates [m]; t : array_like, time(s) [s]; broadcast together.
    """
    return PressureField(const, load).pressure(x1, x2, t)


def centre_pressure(const: DerivedConstants, load: LoadPath | float | tuple, t: ArrayLike) -> np.ndarray:
    """Centre pressure ``P(0, 0, t) = p0 - chi J`` [Pa], eq. (8.13), vectorised over t [s]."""
    return PressureField(const, load).centre_pressure(t)


def t_star(
    const: DerivedConstants, load: LoadPath | float | tuple, x1: ArrayLike, x2: ArrayLike, t_max: float
) -> np.ndarray:
    """Entry time ``t*(x1, x2)`` [s] of eq. (8.15) for a general monotone load;
    ``inf`` where the contour has not reached the point by ``t_max`` [s]."""
    return PressureField(const, load).t_star(x1, x2, t_max)


def t_star_step(const: DerivedConstants, F0: float, x1: ArrayLike, x2: ArrayLike) -> np.ndarray:
    """``t*`` [s] for a step load F0 [N], eqs. (8.16), (8.16b), (8.17):
    ``t* = (1/chi) ((x1^2 + x2^2/s^2)^3 / a(0)^6 - 1) H(...)``, ``a(0)^6 = F0/C``.

    ``inf`` outside the initial zone when chi = 0 (the zone never grows).
    """
    rho = np.asarray(x1, dtype=float) ** 2 + (np.asarray(x2, dtype=float) / const.s) ** 2
    a0_6 = float(F0) / const.C
    excess = rho**3 / a0_6 - 1.0
    if const.chi == 0.0:
        return np.where(excess > 0.0, np.inf, 0.0)
    return np.where(excess > 0.0, excess / const.chi, 0.0)


def pressure_maximum(const: DerivedConstants, load: LoadPath | float | tuple, t: float) -> FieldMaximum:
    """Maximum of ``P(., ., t)`` over the contact zone and where it is (see :meth:`PressureField.maximum`)."""
    return PressureField(const, load).maximum(t)
