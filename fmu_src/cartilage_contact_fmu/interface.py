"""The FMI interface of every CartilageContact FMU (the README's "Variables").

Declarations only, no behaviour: the order of :data:`VARIABLES` is the order
of registration, hence the value references (0, 1, 2, ...), shared by the
pythonfmu FMU and the native FMU.  Defaults of the parameters come from
:class:`cartilage_contact.ContactParameters`.
"""

from __future__ import annotations

from dataclasses import dataclass

from cartilage_contact.history_field import DEFAULT_NODES as HISTORY_NODES
from cartilage_contact.parameters import DEFAULT_PARAMETERS

MODEL_NAME = "CartilageContact"
NATIVE_MODEL_NAME = "CartilageContactNative"

#: Units used by the variables, as (name, SI base-unit exponents) for
#: ``<UnitDefinitions>``: exponents of kg, m, s (all others zero).
UNITS: dict[str, dict[str, int]] = {
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.s": {"kg": 1, "m": 1, "s": -1},
    "m": {"m": 1},
    "m2": {"m": 2},
    "Pa": {"kg": 1, "m": -1, "s": -2},
    "Pa/m3": {"kg": 1, "m": -4, "s": -2},
    "1/s": {"s": -1},
    "m4/(N.s)": {"kg": -1, "m": 3, "s": 1},
    "rad": {"rad": 1},
    "1": {},
}


@dataclass(frozen=True)
class Variable:
    """One FMI scalar variable.

    ``type`` is ``"Real"``, ``"Integer"`` or ``"Boolean"``; ``start`` is the default for
    inputs and parameters (``None`` for calculated values); ``depends_on_F``
    marks outputs with direct feedthrough of the input F.
    """

    name: str
    type: str
    causality: str
    variability: str
    unit: str | None
    start: float | bool | None
    description: str
    initial: str | None = None
    depends_on_F: bool = False


_P = DEFAULT_PARAMETERS

# fmt: off
VARIABLES: tuple[Variable, ...] = (
    Variable("F", "Real", "input", "continuous", "N", 0.0, "load F(t) pressing the bones together"),
    Variable("delta0", "Real", "output", "continuous", "m", None, "approach of the bones, eq. (2.3Ph)", depends_on_F=True),
    Variable("a", "Real", "output", "continuous", "m", None, "semi-axis of the contact ellipse along the a axis (x1 when psi = 0), eq. (2.7Phb)", depends_on_F=True),
    Variable("b", "Real", "output", "continuous", "m", None, "other semi-axis of the contact ellipse, b = s a", depends_on_F=True),
    Variable("p_max", "Real", "output", "continuous", "Pa", None, "peak contact pressure (ellipse centre), eq. (8.13)", depends_on_F=True),
    Variable("contact_area", "Real", "output", "continuous", "m2", None, "contact area pi a b", depends_on_F=True),
    Variable("valid", "Boolean", "output", "discrete", None, None, "true while the outputs are the model's answer (closed_form_only: false once K F fell below its largest value)", depends_on_F=True),
    Variable("F_int", "Real", "local", "continuous", "N.s", None, "internal state int_0^t F dtau", initial="calculated"),
    Variable("body1.R1", "Real", "parameter", "fixed", "m", _P.body1_R1, "body 1 principal radius along x1 (negative = concave, inf = flat)"),
    Variable("body1.R2", "Real", "parameter", "fixed", "m", _P.body1_R2, "body 1 principal radius along x2 (negative = concave, inf = flat)"),
    Variable("body2.R1", "Real", "parameter", "fixed", "m", _P.body2_R1, "body 2 principal radius along its x1 (negative = concave, inf = flat)"),
    Variable("body2.R2", "Real", "parameter", "fixed", "m", _P.body2_R2, "body 2 principal radius along its x2 (negative = concave, inf = flat)"),
    Variable("body1.h", "Real", "parameter", "fixed", "m", _P.body1_h, "cartilage layer thickness of body 1 (> 0)"),
    Variable("body2.h", "Real", "parameter", "fixed", "m", _P.body2_h, "cartilage layer thickness of body 2 (> 0)"),
    Variable("body1.mu_s", "Real", "parameter", "fixed", "Pa", _P.body1_mu_s, "solid-phase shear modulus of layer 1 (> 0)"),
    Variable("body2.mu_s", "Real", "parameter", "fixed", "Pa", _P.body2_mu_s, "solid-phase shear modulus of layer 2 (> 0)"),
    Variable("body1.k", "Real", "parameter", "fixed", "m4/(N.s)", _P.body1_k, "permeability of layer 1 (>= 0; 0 = purely elastic)"),
    Variable("body2.k", "Real", "parameter", "fixed", "m4/(N.s)", _P.body2_k, "permeability of layer 2 (>= 0; 0 = purely elastic)"),
    Variable("stop_when_invalid", "Boolean", "parameter", "fixed", None, False, "true: a step that leaves the validity region returns an error instead of a flag"),
    Variable("R1", "Real", "calculatedParameter", "fixed", "m", None, "effective radius along the a axis, eq. (1.1Ph2)", initial="calculated"),
    Variable("R2", "Real", "calculatedParameter", "fixed", "m", None, "effective radius along the b axis, eq. (1.1Ph2)", initial="calculated"),
    Variable("s", "Real", "calculatedParameter", "fixed", "1", None, "aspect ratio b/a of the contact ellipse, eq. (3.9)", initial="calculated"),
    Variable("chi", "Real", "calculatedParameter", "fixed", "1/s", None, "consolidation rate m (h1 k1 + h2 k2) (corrected eq. (1.10))", initial="calculated"),
    Variable("m", "Real", "calculatedParameter", "fixed", "Pa/m3", None, "layer modulus (h1^3/(3 mu1) + h2^3/(3 mu2))^-1, eq. (1.10)", initial="calculated"),
    Variable("psi", "Real", "parameter", "fixed", "rad", _P.psi, "angle from body 1's x1 axis to body 2's x1 axis (0 = aligned)"),
    Variable("theta", "Real", "output", "discrete", "rad", None, "angle from body 1's x1 axis to the a axis of the contact ellipse, in [-pi/4, pi/4]"),
    Variable("closed_form_only", "Boolean", "parameter", "fixed", None, False, "true: the closed form continued through unloading, flagged by valid; false: unloading follows the thin-layer model"),
    Variable("unloading", "Boolean", "output", "discrete", None, None, "true while K F is below its largest value so far: the zone lies inside its largest extent", depends_on_F=True),
    Variable("history_nodes", "Integer", "parameter", "fixed", None, HISTORY_NODES, "radial nodes of the unloading history field (even, 32 to 4096)"),
)
# fmt: on

VALUE_REFERENCES: dict[str, int] = {v.name: i for i, v in enumerate(VARIABLES)}
OUTPUT_NAMES: tuple[str, ...] = tuple(v.name for v in VARIABLES if v.causality == "output")
PARAMETER_NAMES: tuple[str, ...] = tuple(v.name for v in VARIABLES if v.causality == "parameter")
