"""Sweep evaluation: all outputs at one time T for many parameter sets (no FMU).

The physics (derived constants for arrays of parameters, the centre pressure for step,
ramp and held loads) is in :mod:`cartilage_contact.vectorised`; this module maps the
command line's load types onto it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from cartilage_contact import DerivedConstants, contact_state
from cartilage_contact.vectorised import (
    centre_pressure_ramp,
    centre_pressure_step,
    creep_kernel_G_vec,
    grid_constants,
    held_history,
    ramp_factor_phi,
)

from .inputs import RampLoad, StepLoad, TableLoad

__all__ = [
    "grid_constants",
    "creep_kernel_G_vec",
    "ramp_factor_phi",
    "centre_pressure_step",
    "centre_pressure_ramp",
    "held_history",
    "evaluate_at",
    "GridResult",
    "OUTPUT_COLUMNS",
]

#: Output columns of a sweep row (FMI names, SI units), after the parameters.
OUTPUT_COLUMNS = ("R1", "R2", "s", "chi", "m", "time", "F", "a", "b", "delta0", "p_max", "contact_area", "valid")


@dataclass(frozen=True)
class GridResult:
    """Outputs at time T for each parameter set (arrays of one shape, SI units)."""

    time: float
    F: float
    KF: np.ndarray
    a: np.ndarray
    b: np.ndarray
    delta0: np.ndarray
    p_max: np.ndarray
    contact_area: np.ndarray
    valid: np.ndarray


def evaluate_at(const: DerivedConstants, load: StepLoad | RampLoad | TableLoad, T: float) -> GridResult:
    """All outputs at time T [s] under ``load`` for the parameter sets of ``const``.

    Outputs are those of the FMU with ``closed_form_only = true`` and the load at T
    applied (direct feedthrough): a, b, delta0, contact_area from K F(T) (eqs. (8.6),
    (2.7Phb), (2.3Ph)), p_max the centre pressure (eq. (8.13)), ``valid`` the closed
    form's own validity test (K F never below its largest value so far, the README's
    "The model"); while ``valid`` is true they are also the default FMU's.  A
    :class:`~.inputs.TableLoad` is held between its samples (the FMU run with the
    samples as communication points); step and ramp loads are exact.
    """
    chi = np.asarray(const.chi, dtype=float)
    if isinstance(load, StepLoad):
        F = load.F0
        F_int = load.F0 * T
        P = centre_pressure_step(const, load.F0, T)
        valid = np.ones(chi.shape, dtype=bool)
    elif isinstance(load, RampLoad):
        F = float(load.force(T))
        F_int = float(load.integral(T))
        P = centre_pressure_ramp(const, load.F1, load.T1, T)
        valid = np.ones(chi.shape, dtype=bool)
    else:
        F = float(load.force(T))
        times, loads = load.held_samples()  # at a jump (a repeated time) the FMU sees the later value
        F_int, P, valid = held_history(const, times, loads, T, F)
    KF = max(F, 0.0) + chi * F_int
    if F <= 0.0:
        zero = np.zeros(chi.shape)
        return GridResult(T, F, KF, zero, zero, zero, zero, zero, valid)
    st = contact_state(KF, const)
    return GridResult(
        time=T,
        F=F,
        KF=KF,
        a=st.a,
        b=st.b,
        delta0=st.delta0,
        p_max=np.maximum(P, 0.0),
        contact_area=st.contact_area,
        valid=valid,
    )
