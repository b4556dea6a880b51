"""The closed-form contact state for a given value of K F (Argatov & Mishuris).

For an elliptic-paraboloid gap and a load history whose contact zone never
shrinks, everything but the pressure field depends on the load only through
``K F(t) = F(t) + chi int_0^t F dtau`` (operator K, eq. (8.6)).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .parameters import DerivedConstants

__all__ = ["ClosedFormState", "operator_K", "contact_state", "semi_axis_a", "p0_from_KF"]


def operator_K(F: ArrayLike, F_int: ArrayLike, chi: ArrayLike) -> np.ndarray:
    """``K F = F + chi int_0^t F dtau`` [N], eq. (8.6).

    Parameters
    ----------
    F : array_like
        Load [N].
    F_int : array_like
        Its time integral int_0^t F dtau [N s].
    chi : array_like
        Consolidation rate [1/s].
    """
    return np.asarray(F, dtype=float) + np.asarray(chi, dtype=float) * np.asarray(F_int, dtype=float)


def semi_axis_a(KF: ArrayLike, C: ArrayLike) -> np.ndarray:
    """Semi-axis a [m] along x1: ``a^6 = K F / C``, eq. (2.7Phb).

    ``K F <= 0`` gives 0 (no contact).

    Raises
    ------
    ValueError
        if any K F is NaN (a NaN load or load integral upstream).
    """
    KF = np.asarray(KF, dtype=float)
    if np.isnan(KF).any():
        raise ValueError(f"K F contains NaN ({int(np.isnan(KF).sum())} of {KF.size} values): check the load history")
    return np.cbrt(np.sqrt(np.maximum(KF, 0.0) / np.asarray(C, dtype=float)))


def p0_from_KF(KF: ArrayLike, const: DerivedConstants) -> np.ndarray:
    """Auxiliary pressure p0 [Pa], eq. (3.11) with a from eq. (2.7Phb):
    ``p0 = p0_coef (K F / C)^(2/3)``."""
    a = semi_axis_a(KF, const.C)
    return const.p0_coef * a**4


@dataclass(frozen=True)
class ClosedFormState:
    """Contact quantities for given K F (arrays broadcast like the input).

    Attributes
    ----------
    a, b : ndarray
        Semi-axes [m] along x1 and x2 (``b = s a``).
    delta0 : ndarray
        Approach of the bones [m], eq. (2.3Ph).
    p0 : ndarray
        Auxiliary pressure [Pa], eq. (3.11): the peak of ``K P``.
    contact_area : ndarray
        ``pi a b`` [m2].
    """

    a: np.ndarray
    b: np.ndarray
    delta0: np.ndarray
    p0: np.ndarray
    contact_area: np.ndarray


def contact_state(KF: ArrayLike, const: DerivedConstants) -> ClosedFormState:
    """The closed-form state for K F [N], eqs. (2.7Phb), (3.7), (2.3Ph), (3.11).

    Parameters
    ----------
    KF : array_like
        ``K F(t)`` [N]; values <= 0 give no contact (all zeros).
    const : DerivedConstants
        Derived constants; its fields may themselves be arrays of the same
        shape (one parameter set per element) for vectorised sweeps.
    """
    a = semi_axis_a(KF, const.C)
    a2 = a * a
    b = const.s * a
    return ClosedFormState(
        a=a,
        b=b,
        delta0=const.delta_coef * a2,
        p0=const.p0_coef * a2 * a2,
        contact_area=np.pi * a * b,
    )
