"""pythonfmu slave of the CartilageContact FMU (FMI 2.0 co-simulation).

Thin on purpose: every number comes from :mod:`cartilage_contact`
(:class:`~cartilage_contact.ContactParameters` -> ``.derived()`` ->
:class:`~cartilage_contact.contact_history.ContactHistory`: the closed form
while the contact zone grows, the history field once it has shrunk).  This
module only registers the variables of
:data:`cartilage_contact_fmu.interface.VARIABLES` (value reference = index),
checks inputs, logs, and keeps the FMU state.

Behaviour (the README's "FMU semantics")
----------------------------------------
* Outputs have direct feedthrough: they are computed lazily from
  ``ContactHistory.outputs(F)`` for the load set last, so values read after
  ``fmi2SetReal(F)`` and before ``fmi2DoStep`` reflect the new F.
* ``fmi2DoStep(t, h)`` holds F on ``[t, t + h)``: ``ContactHistory.step(F, h)``.
  A step size ``h <= 0`` (or not finite) is refused with an error message
  naming it (FMI 2.0 requires ``communicationStepSize > 0``), and so is a
  ``currentCommunicationPoint`` that is not the end of the last step (to
  ``1e-9 (1 + |t|)``; after ``fmi2SetFMUstate`` the end of the restored step).
* NaN/inf F: the step is refused (``fmi2Discard``, the status pythonfmu
  returns for ``do_step() -> False``) with an error message naming the value;
  until a finite load is set the outputs keep the values of the load held
  last.  A finite F so large that the outputs overflow (``K F`` or ``a``
  beyond the floating-point range) makes ``fmi2GetReal``/``fmi2GetBoolean``
  of the outputs fail with an error naming F (``fmi2Fatal`` from the
  pythonfmu 0.7.0 wrapper, see below) instead of reporting ``inf``.
* F < 0: zero contact outputs; one warning per stretch of negative loads.
* ``closed_form_only = true``: the first step whose load puts K F below its
  largest value so far turns ``valid`` false with one warning; with
  ``stop_when_invalid = true`` that step is refused instead (error message,
  state not advanced).  Default: ``valid`` stays true, ``unloading`` tells
  where the history field answers.
* Invalid parameters (including ``history_nodes``):
  ``fmi2ExitInitializationMode`` logs an error naming the
  parameter and the rule, then fails through :meth:`CartilageContact._fail`:
  the pythonfmu 0.7.0 wrapper turns a Python exception into ``fmi2Fatal`` (it
  has no path to ``fmi2Error`` there; a returned ``False`` is ignored), and
  ``_fail`` balances the wrapper's double release of the slave object, which
  would otherwise crash the host at ``fmi2FreeInstance``.  ``fmi2Reset``
  recovers; ``fmi2DoStep`` before a successful initialization is refused.
  No other exception leaves the slave: getters and setters of value
  references that do not exist or are not settable, and FMU states that are
  not this FMU's, are refused the same way.
* pythonfmu forwards log messages only when logging is on
  (``loggingOn`` at instantiation or ``fmi2SetDebugLogging``).

FMU state (``fmi2GetFMUstate`` / serialization, format
:data:`STATE_FORMAT`) holds the whole internal state: the load F set last,
the load held last, the parameters, the start time, the closed-form
:class:`~cartilage_contact.HistoryState` fields (``time``, ``F_int``,
``KF_end``, ``p_centre``, ``KF_max``, ``valid``), the history field
(``dr``, ``I``, ``P`` at every radial node, the load and approach they belong
to, whether the zone has shrunk) and the two warning flags.  ``p_centre`` is
the centre pressure ``P_c = p0 - chi J`` of the closed form, stored instead
of J because ``p0 - chi J`` cancels digits once ``chi t >> 1``.  States of the
earlier format (without the history) are refused with a message saying so.
"""

from __future__ import annotations

import ctypes
import json
import math
from typing import Any, NoReturn

import numpy as np
from cartilage_contact import ContactOutputs, ContactParameters, HistoryState
from cartilage_contact.contact_history import ContactHistory, ContactState, FieldError
from cartilage_contact.history_field import FieldState
from cartilage_contact.plausibility import nominal_strain
from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status

from cartilage_contact_fmu.interface import MODEL_NAME, VARIABLES

#: Tag of the serialized FMU state (bumped when its layout changes).
STATE_FORMAT = "CartilageContact/fmu-state/2"

_REAL_PARAMETERS = tuple(v.name for v in VARIABLES if v.causality == "parameter" and v.type == "Real")
_SETTABLE = (Fmi2Causality.input, Fmi2Causality.parameter)
_HISTORY_FIELDS = ("time", "F_int", "KF_end", "p_centre", "KF_max", "valid")
#: Outputs while the parameters are invalid (before a successful initialization).
_NO_CONTACT = ContactOutputs(a=0.0, b=0.0, delta0=0.0, p_max=0.0, contact_area=0.0, valid=True, KF=0.0)


class CartilageContact(Fmi2Slave):
    """The Argatov-Mishuris closed-form contact law as an FMI 2.0 CS slave."""

    author = "CartilageContact project"
    description = (
        "Closed-form contact of two thin biphasic cartilage layers on elliptic-paraboloid bones "
        "(Argatov & Mishuris, arXiv:1009.4490), held-load input F"
    )
    license = "MIT"
    version = "0.1.0"

    def __init__(self, **kwargs: Any):
        super().__init__(**kwargs)
        self.modelName = MODEL_NAME
        self._F = 0.0
        self._F_held = 0.0
        self._par: dict[str, Any] = {v.name: v.start for v in VARIABLES if v.causality == "parameter"}
        self._start_time = 0.0
        self._history: ContactHistory | None = None
        self._provisional: ContactHistory | None = None
        self._out = None
        self._negative_warned = False
        self._invalid_warned = False
        for index, v in enumerate(VARIABLES):
            var = self._make_variable(v)
            self.register_variable(var, nested=False)
            if var.value_reference != index:  # pragma: no cover - guards the interface contract
                raise RuntimeError(f"value reference of {v.name} is {var.value_reference}, expected {index}")
        # getter tables for the fast get_real / get_boolean below
        self._real_getters = {vr: var.getter for vr, var in self.vars.items() if isinstance(var, Real)}
        self._boolean_getters = {vr: var.getter for vr, var in self.vars.items() if isinstance(var, Boolean)}
        self._integer_getters = {vr: var.getter for vr, var in self.vars.items() if isinstance(var, Integer)}
        settable = {vr: var for vr, var in self.vars.items() if var.causality in _SETTABLE}
        self._real_setters = {vr: var.setter for vr, var in settable.items() if isinstance(var, Real)}
        self._boolean_setters = {vr: var.setter for vr, var in settable.items() if isinstance(var, Boolean)}
        self._integer_setters = {vr: var.setter for vr, var in settable.items() if isinstance(var, Integer)}

    # ----------------------------------------------------------- registration
    def _make_variable(self, v):
        kwargs: dict[str, Any] = {
            "causality": Fmi2Causality[v.causality],
            "variability": Fmi2Variability[v.variability],
            "description": v.description,
        }
        if v.initial is not None:
            kwargs["initial"] = Fmi2Initial[v.initial]
        name = v.name
        if name == "F":
            getter, setter = (lambda: self._F), self._set_F
        elif v.causality == "parameter":
            getter = lambda name=name: self._par[name]  # noqa: E731
            setter = lambda value, name=name: self._set_parameter(name, value)  # noqa: E731
        elif name == "F_int":
            getter, setter = self._F_int, None
        elif name == "strain":
            getter, setter = self._strain, None
        elif name == "theta" or v.causality == "calculatedParameter":
            getter, setter = (lambda name=name: self._constant(name)), None
        else:  # outputs with feedthrough of F
            getter, setter = (lambda name=name: getattr(self._outputs(), name)), None
        cls = {"Real": Real, "Boolean": Boolean, "Integer": Integer}[v.type]
        return cls(name, getter=getter, setter=setter, **kwargs)

    # ------------------------------------------------------------ set / get
    def get_real(self, vrs: list[int]) -> list[float]:
        """As :meth:`Fmi2Slave.get_real`, through a table (called every step)."""
        getters = self._real_getters
        try:
            return [float(getters[vr]()) for vr in vrs]
        except KeyError as exc:
            self._fail(f"fmi2GetReal: value reference {exc.args[0]} is not a Real of this FMU")
        except Exception as exc:  # noqa: BLE001 - see _fail
            self._fail(f"fmi2GetReal failed: {exc!r}")

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        """As :meth:`Fmi2Slave.get_boolean`, through a table."""
        getters = self._boolean_getters
        try:
            return [bool(getters[vr]()) for vr in vrs]
        except KeyError as exc:
            self._fail(f"fmi2GetBoolean: value reference {exc.args[0]} is not a Boolean of this FMU")
        except Exception as exc:  # noqa: BLE001 - see _fail
            self._fail(f"fmi2GetBoolean failed: {exc!r}")

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        """As :meth:`Fmi2Slave.set_real`; a value reference that is not a
        settable Real is refused through :meth:`_fail`."""
        self._set_values(self._real_setters, vrs, values, "Real", float)

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        """As :meth:`Fmi2Slave.set_boolean`, refusing what is not a settable Boolean."""
        self._set_values(self._boolean_setters, vrs, values, "Boolean", bool)

    def get_integer(self, vrs: list[int]) -> list[int]:
        """As :meth:`Fmi2Slave.get_integer`, through a table."""
        getters = self._integer_getters
        try:
            return [int(getters[vr]()) for vr in vrs]
        except KeyError as exc:
            self._fail(f"fmi2GetInteger: value reference {exc.args[0]} is not an Integer of this FMU")

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        """As :meth:`Fmi2Slave.set_integer`, refusing what is not a settable Integer."""
        self._set_values(self._integer_setters, vrs, values, "Integer", int)

    def _set_values(self, setters: dict, vrs: list[int], values: list, kind: str, convert) -> None:
        """fmi2Set<kind>: each value through its setter, converted; a value reference that is
        not a settable variable of that type is refused through :meth:`_fail`."""
        for vr, value in zip(vrs, values, strict=True):
            setter = setters.get(vr)
            if setter is None:
                self._fail(f"fmi2Set{kind}: value reference {vr} is not a settable {kind} of this FMU")
            setter(convert(value))

    def get_string(self, vrs: list[int]) -> list[str]:
        self._fail("fmi2GetString: this FMU has no String variables")

    def set_string(self, vrs: list[int], values: list[str]) -> None:
        self._fail("fmi2SetString: this FMU has no String variables")

    def _fail(self, message: str) -> NoReturn:
        """Log ``message`` as an error and fail the current FMI call.

        pythonfmu 0.7.0's C wrapper turns a Python exception into
        ``fmi2Fatal`` (its only non-OK status outside ``fmi2DoStep``), but on
        the way it releases its references to the slave object, its class and
        its log queue without forgetting them, and releases them again in
        ``fmi2FreeInstance``/``fmi2Reset``: a plain ``raise`` makes the host
        crash later (double free).  One extra reference to each of the three,
        owned by nobody, balances that; if the wrapper ever stops releasing
        twice, the cost is a small leak, never a crash.
        """
        self.log(message, Fmi2Status.error)
        for obj in (self, type(self), self.log_queue):
            ctypes.pythonapi.Py_IncRef(ctypes.py_object(obj))
        raise RuntimeError(message)

    def _set_F(self, value: float) -> None:
        self._F = value
        self._out = None

    def _set_parameter(self, name: str, value: Any) -> None:
        if self._history is not None:
            self.log(f"{name} is a fixed parameter: set after initialization ignored", Fmi2Status.error)
            return
        self._par[name] = value
        self._provisional = None
        self._out = None

    def _new_history(
        self, par: dict[str, Any] | None = None, start_time: float | None = None, state: ContactState | None = None
    ) -> ContactHistory:
        """A :class:`ContactHistory` for the parameters ``par`` (default: those set) from
        ``start_time`` (default: the experiment's); raises :class:`ParameterError` or
        :class:`ValueError` naming a bad parameter."""
        par = self._par if par is None else par
        const = ContactParameters.from_fmi({name: par[name] for name in _REAL_PARAMETERS}).derived()
        return ContactHistory(
            const,
            closed_form_only=par["closed_form_only"],
            nodes=par["history_nodes"],
            state=state,
            time=self._start_time if start_time is None else start_time,
        )

    def _current_history(self) -> ContactHistory | None:
        """The load history; before initialization a provisional one built
        from the parameters set so far, ``None`` while they are invalid."""
        history = self._history
        if history is None:
            history = self._provisional
            if history is None:
                try:
                    history = self._provisional = self._new_history()
                except ValueError:  # ParameterError included
                    return None
        return history

    def _outputs(self) -> ContactOutputs:
        out = self._out
        if out is None:
            history = self._current_history()
            if history is None:
                return _NO_CONTACT
            F = self._F
            if not math.isfinite(F):
                F = self._F_held
            out = history.outputs(F)
            if not all(map(math.isfinite, (out.a, out.b, out.delta0, out.p_max, out.contact_area))):
                # a finite F so large that K F = F + chi int F overflows: refuse the read
                # (get_real/get_boolean turn this into an error naming F), never report inf
                raise ValueError(
                    f"the outputs are not finite with F = {F!r} N (K F = {out.KF!r} N): "
                    "load out of floating-point range"
                )
            self._out = out
        return out

    def _F_int(self) -> float:
        history = self._current_history()
        return 0.0 if history is None else history.closed.state.F_int

    def _strain(self) -> float:
        """Output ``strain``: the approach over the summed layer thickness."""
        return nominal_strain(self._outputs().delta0, self._par["body1.h"] + self._par["body2.h"])

    def _constant(self, name: str) -> float:
        """A derived constant; 0 while the parameters are invalid (never NaN)."""
        history = self._current_history()
        return 0.0 if history is None else getattr(history.const, name)

    # --------------------------------------------------------- FMI calls
    def setup_experiment(self, start_time: float, stop_time: float | None = None, tolerance: float | None = None):
        self._start_time = float(start_time)
        self._provisional = None
        self._out = None

    def exit_initialization_mode(self):
        try:
            history = self._new_history()
        except ValueError as exc:  # ParameterError included
            self._fail(f"initialization refused: {exc}")
        except Exception as exc:  # noqa: BLE001 - see _fail
            self._fail(f"initialization failed: {exc!r}")
        self._history = history
        self._provisional = None
        self._out = None

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            return self._do_step(current_time, step_size)
        except Exception as exc:  # noqa: BLE001 - no exception may reach pythonfmu's wrapper (see _fail)
            self.log(f"fmi2DoStep at t = {current_time!r} s failed: {exc!r}; step refused", Fmi2Status.error)
            return False

    def _do_step(self, current_time: float, step_size: float) -> bool:
        history = self._history
        if history is None:
            self.log("fmi2DoStep before a successful initialization: step refused", Fmi2Status.error)
            return False
        if not (math.isfinite(step_size) and step_size > 0.0):  # FMI 2.0: communicationStepSize > 0
            self.log(
                f"fmi2DoStep: communication step size {step_size!r} s is invalid (must be finite and > 0): "
                "step refused",
                Fmi2Status.error,
            )
            return False
        closed = history.closed
        expected = closed.state.time
        if not abs(current_time - expected) <= 1e-9 * (1.0 + abs(expected)):  # also refuses a NaN time
            self.log(
                f"fmi2DoStep: currentCommunicationPoint = {current_time!r} s, expected {expected!r} s "
                "(the end of the last step): step refused",
                Fmi2Status.error,
            )
            return False
        F = self._F
        if not math.isfinite(F):
            self.log(f"load F = {F!r} N at t = {current_time!r} s is not finite: step refused", Fmi2Status.error)
            return False
        state = closed.state
        leaves_validity = history.closed_form_only and state.valid and not closed.application_is_valid(F)
        if leaves_validity:
            detail = (
                f"applying F = {F!r} N at t = {current_time!r} s puts K F = {closed.KF_now(F)!r} N below its "
                f"largest value so far, {state.KF_max!r} N: the contact zone shrinks, outside the closed "
                "form's validity (closed_form_only = true)"
            )
            if self._par["stop_when_invalid"]:
                self.log(f"{detail}; stop_when_invalid = true: step refused", Fmi2Status.error)
                return False
        try:
            history.step(F, step_size)
        except FieldError as exc:
            self.log(f"at t = {current_time!r} s with F = {F!r} N: {exc}; step refused", Fmi2Status.error)
            return False
        if F < 0.0:
            if not self._negative_warned:
                self._negative_warned = True
                self.log(
                    f"load F = {F!r} N < 0 at t = {current_time!r} s: tension carries no contact; "
                    "contact outputs are zero and the load history takes F as 0",
                    Fmi2Status.warning,
                )
        else:
            self._negative_warned = False
        if leaves_validity and not self._invalid_warned:
            self._invalid_warned = True
            self.log(f"{detail}; valid = false from now on", Fmi2Status.warning)
        self._F_held = F
        self._out = None
        return True

    # -------------------------------------------------------------- FMU state
    def _get_fmu_state(self) -> dict[str, Any]:
        history = self._history
        return {
            "format": STATE_FORMAT,
            "F": self._F,
            "F_held": self._F_held,
            "parameters": dict(self._par),
            "start_time": self._start_time,
            "initialized": history is not None,
            "history": None if history is None else _history_to_dict(history.state),
            "negative_warned": self._negative_warned,
            "invalid_warned": self._invalid_warned,
        }

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        if not isinstance(state, dict) or state.get("format") != STATE_FORMAT:
            found = state.get("format") if isinstance(state, dict) else None
            if isinstance(found, str) and found.startswith("CartilageContact/fmu-state/"):
                self._fail(
                    f"fmi2SetFMUstate: an FMU state of format {found} (another version of this FMU) cannot be "
                    f"restored: this FMU reads {STATE_FORMAT}, whose state also carries the unloading history"
                )
            reason = state.get("error", "") if isinstance(state, dict) else ""
            self._fail(f"fmi2SetFMUstate: not a {STATE_FORMAT} FMU state {reason}".rstrip())
        try:  # build everything first: a bad state leaves the instance as it was
            par = dict(state["parameters"])
            if set(par) != set(self._par):
                raise ValueError(f"parameter names {sorted(par)}")
            values = {name: float(state[name]) for name in ("F", "F_held", "start_time")}
            flags = {name: bool(state[name]) for name in ("negative_warned", "invalid_warned")}
            history = None
            if state["initialized"]:
                history = self._new_history(par, values["start_time"], _history_from_dict(state["history"]))
        except Exception as exc:  # noqa: BLE001 - see _fail
            self._fail(f"fmi2SetFMUstate: invalid {STATE_FORMAT} FMU state: {exc!r}")
        self._par = par
        self._F, self._F_held, self._start_time = values["F"], values["F_held"], values["start_time"]
        self._negative_warned, self._invalid_warned = flags["negative_warned"], flags["invalid_warned"]
        self._history = history
        self._provisional = None
        self._out = None

    @staticmethod
    def _fmu_state_to_bytes(state: dict[str, Any]) -> bytes:
        # json writes floats with repr (exact round trip) and inf as Infinity
        return json.dumps(state, sort_keys=True, allow_nan=True).encode("utf-8")

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> dict[str, Any]:
        # no exception may leave the slave (see _fail); a bad blob is refused by _set_fmu_state
        try:
            decoded = json.loads(state.decode("utf-8"))
        except ValueError as exc:
            return {"format": None, "error": f"(undecodable: {exc})"}
        if not isinstance(decoded, dict):
            return {"format": None, "error": "(not a JSON object)"}
        return decoded


def _history_to_dict(state: ContactState) -> dict[str, Any]:
    """The JSON-ready form of a :class:`ContactState` (floats exact through repr)."""
    out: dict[str, Any] = {k: getattr(state.closed, k) for k in _HISTORY_FIELDS}
    field = state.field
    out["field"] = None if field is None else {"dr": field.dr, "I": field.I.tolist(), "P": field.P.tolist()}
    out["field_load"] = state.field_load
    out["field_delta0"] = state.field_delta0
    out["has_unloaded"] = state.has_unloaded
    return out


def _finite(name: str, value: Any) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"history field {name} = {value!r} is not finite")
    return value


def _history_from_dict(data: dict[str, Any]) -> ContactState:
    """Inverse of :func:`_history_to_dict`; a field that is not finite (or a
    negative pressure, history or spacing) raises :class:`ValueError` naming it."""
    fields: dict[str, Any] = {k: _finite(k, data[k]) for k in _HISTORY_FIELDS if k != "valid"}
    fields["valid"] = bool(data["valid"])
    field = None
    if data["field"] is not None:
        raw = data["field"]
        dr = _finite("dr", raw["dr"])
        I = np.array(raw["I"], dtype=float)  # noqa: E741
        P = np.array(raw["P"], dtype=float)
        for name, arr in (("I", I), ("P", P)):
            if arr.ndim != 1 or not np.isfinite(arr).all() or (arr < 0.0).any():
                raise ValueError(f"history field {name} must be a list of finite values >= 0")
        if dr < 0.0 or I.shape != P.shape:
            raise ValueError(f"history field dr = {dr!r} < 0 or I and P of different lengths")
        field = FieldState(dr, I, P)
    return ContactState(
        HistoryState(**fields),
        field,
        _finite("field_load", data["field_load"]),
        _finite("field_delta0", data["field_delta0"]),
        bool(data["has_unloaded"]),
    )
