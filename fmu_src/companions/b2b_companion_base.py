"""The thin FMI adapter shared by the project's companion FMUs (motor, arm-load profile).

Each companion declares its variables in one table (:class:`Var`: name, causality, unit, start, range,
description); this base registers them with pythonfmu, checks every value set against its range, latches
errors and writes units, bounds and ``InitialUnknowns`` into the model description (pythonfmu writes
neither) with the gearbox's decoration (``fmu_src/b2b_fmu_description.py``). The physics lives in separate pure
modules (``b2b_companion_motor``, ``b2b_companion_profile``).

Statuses: a bad value is logged with status fmi2Error and latched (:attr:`native_error`): the project's native
FMI layer (the companions' binary, as the gearbox's) answers fmi2Error to that call and every later one until
the instance is freed. With pythonfmu's stock binary (no C compiler at build time), which cannot return
fmi2Error, the call succeeds and every later fmi2DoStep answers fmi2Discard. No exception ever leaves an entry
point (pythonfmu would turn it into fmi2Fatal).

The module name is unique to the project (modules of FMUs in one process share one interpreter); every
companion FMU ships the same file.
"""

from __future__ import annotations

import math
from abc import abstractmethod
from dataclasses import dataclass
from pathlib import Path
from runpy import run_path
from xml.etree.ElementTree import Element

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Initial, Fmi2Status

RPM = math.pi / 30.0  # rad/s per rpm

#: unit name -> (SI base-unit exponents, display units {name: (factor, offset)}); display = factor * value + offset.
UNITS: dict[str, tuple[dict[str, int], dict[str, tuple[float, float]]]] = {
    "rad/s": ({"rad": 1, "s": -1}, {"rpm": (30.0 / math.pi, 0.0)}),
    "N.m": ({"kg": 1, "m": 2, "s": -2}, {}),
    "W": ({"kg": 1, "m": 2, "s": -3}, {}),
    "A": ({"A": 1}, {}),
    "s": ({"s": 1}, {}),
    "kg.m2": ({"kg": 1, "m": 2}, {}),
    "N.m.s/rad": ({"kg": 1, "m": 2, "s": -1, "rad": -1}, {}),
    "N.m/rad": ({"kg": 1, "m": 2, "s": -2, "rad": -1}, {}),
    "N.m/A": ({"kg": 1, "m": 2, "s": -2, "A": -1}, {}),
    "Ohm": ({"kg": 1, "m": 2, "s": -3, "A": -2}, {}),
}
DISPLAY_UNIT = {"rad/s": "rpm"}
#: The model-description decoration shared with the gearbox FMU, shipped in resources/ by build_system.py.
DESCRIPTION_MODULE = "b2b_fmu_description.py"


@dataclass(frozen=True)
class Var:
    """One companion variable; ``lo``/``hi`` are None for outputs (they are computed, never set)."""

    name: str
    causality: str  # "input", "parameter" or "output"
    unit: str
    start: float
    lo: float | None
    hi: float | None
    description: str


def problem(var: Var, value: float) -> str | None:
    """Why ``value`` is not acceptable for ``var`` (None if it is), naming the value and the allowed range."""
    if var.lo is None or var.hi is None:
        return f"{var.name} is an output and cannot be set"
    allowed = f"[{var.lo:.10g}, {var.hi:.10g}] {var.unit}"
    if not math.isfinite(value):
        return f"{var.name} = {value!r} {var.unit} is not a finite number (allowed range {allowed})"
    if not var.lo <= value <= var.hi:
        return f"{var.name} = {value!r} {var.unit} is outside the allowed range {allowed}"
    return None


class CompanionSlave(Fmi2Slave):
    """Registers :attr:`VARIABLES` (value reference = table index) and calls the subclass's
    :meth:`initialize` (at fmi2ExitInitializationMode) and :meth:`advance` (in fmi2DoStep)."""

    VARIABLES: tuple[Var, ...] = ()

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.value = {v.name: float(v.start) for v in self.VARIABLES}
        self._error: str | None = None
        self._time = 0.0
        self._started = False
        for vr, var in enumerate(self.VARIABLES):
            causality = Fmi2Causality[var.causality]
            parameter = causality == Fmi2Causality.parameter
            setter = None if causality == Fmi2Causality.output else (lambda x, _v=var: self._set_checked(_v, x))
            real = Real(var.name, causality=causality,
                        variability=Fmi2Variability.fixed if parameter else Fmi2Variability.continuous,
                        initial=Fmi2Initial.exact if parameter else None, description=var.description,
                        getter=lambda _n=var.name: self.value[_n], setter=setter)
            self.register_variable(real)
            assert real.value_reference == vr

    # -- to implement ------------------------------------------------------------------------
    @abstractmethod
    def initialize(self, start_time: float) -> str | None:
        """Set the initial state and outputs from inputs and parameters; return a problem or None."""

    @abstractmethod
    def advance(self, t: float, h: float) -> None:
        """Advance the state from ``t`` to ``t + h`` with the inputs held, and update the outputs."""

    # -- FMI entry points ----------------------------------------------------------------------
    def _set_checked(self, var: Var, value: float) -> None:
        value = float(value)
        if self._error is not None:
            self.log(f"fmi2SetReal({var.name} = {value!r}) ignored: the instance is in the error state ({self._error})",
                     Fmi2Status.error)
            return
        if var.causality == "parameter" and self._started:
            self._fail(f"fmi2SetReal({var.name} = {value!r}): parameter {var.name} is fixed after initialization")
            return
        why = problem(var, value)
        if why is not None:
            self._fail(f"fmi2SetReal: {why}")
            return
        self.value[var.name] = value

    def _fail(self, msg: str) -> None:
        self._error = msg
        self.log(msg, Fmi2Status.error)

    @property
    def native_error(self) -> str | None:
        """The latched error (the native layer answers fmi2Error while it is set)."""
        return self._error

    def native_fail(self, msg: str) -> None:
        self._fail(msg)

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        try:
            for vr, value in zip(vrs, values, strict=True):
                var = self.VARIABLES[vr] if 0 <= vr < len(self.VARIABLES) else None
                if var is None or var.causality == "output":
                    self._fail(f"fmi2SetReal: valueReference {vr} cannot be set (not an input or parameter)")
                    continue
                self._set_checked(var, value)
        except Exception as exc:
            self._fail(f"fmi2SetReal failed: {type(exc).__name__}: {exc}")

    def setup_experiment(self, start_time: float, stop_time: float | None, tolerance: float | None) -> None:
        self._time = float(start_time)

    def enter_initialization_mode(self) -> None:
        self._refresh_initial()

    def _refresh_initial(self) -> None:
        """Initial outputs from the current inputs and parameters (a master reads them in initialization mode)."""
        try:
            why = self.initialize(self._time)
        except Exception as exc:
            why = f"initialization failed: {type(exc).__name__}: {exc}"
        if why is not None and self._error is None:
            self._fail(why)

    def get_real(self, vrs: list[int]) -> list[float]:
        if not self._started and self._error is None:
            self._refresh_initial()  # outputs follow the inputs a master sets during initialization
        return [self.value[self.VARIABLES[vr].name] if 0 <= vr < len(self.VARIABLES) else math.nan for vr in vrs]

    def exit_initialization_mode(self) -> None:
        self._refresh_initial()
        self._started = True

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._error is not None:
            self.log(f"fmi2DoStep refused: the instance is in the error state ({self._error})", Fmi2Status.discard)
            return False
        if not (math.isfinite(step_size) and step_size > 0.0):
            self._fail(f"fmi2DoStep: communication step size h = {step_size!r} s must be finite and > 0")
            return False
        try:
            self.advance(float(current_time), float(step_size))
        except Exception as exc:
            self._fail(f"fmi2DoStep(t = {current_time!r}, h = {step_size!r}) failed: {type(exc).__name__}: {exc}")
            return False
        self._time = float(current_time) + float(step_size)
        return True

    # -- model description ---------------------------------------------------------------------
    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        """pythonfmu's description plus units, display units, bounds and the model structure."""
        root = super().to_xml(model_options or {})
        # run by path (no name in sys.modules): a gearbox FMU of another build may ship another copy
        decorate = run_path(str(Path(self.resources) / DESCRIPTION_MODULE))["decorate"]
        return decorate(root, self.VARIABLES, UNITS, DISPLAY_UNIT)
