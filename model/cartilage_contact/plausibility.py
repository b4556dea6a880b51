"""Checks of the model's assumptions on a result (README, "Plausibility").

The thin-layer model is linear (small strain of the layers) and takes the
bones as elliptic paraboloids near the contact.  A result can be checked
against both; this module holds those checks.
"""

from __future__ import annotations

__all__ = ["nominal_strain"]


def nominal_strain(delta0: float, total_thickness: float) -> float:
    """Nominal compressive strain of the two layers [dimensionless].

    ``delta0 / (h1 + h2)``: the approach of the bones (eq. (2.3Ph)) over the
    summed layer thickness.  The thin-layer model (eqs. (1.3)-(1.10)) is
    linear; it assumes this small.

    Parameters
    ----------
    delta0 : float
        Approach of the bones [m].
    total_thickness : float
        ``h1 + h2`` [m], > 0.
    """
    return delta0 / total_thickness
