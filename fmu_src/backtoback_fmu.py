"""FMI 2.0 Co-Simulation slave ``BackToBackPlanetary``: a thin adapter over ``b2b_planetary``.

No physics here: every number comes from :class:`b2b_planetary.solvers.solver.Solver`, the variables from
:mod:`b2b_planetary.solvers.interface`, the state codec from :mod:`b2b_planetary.runtime.fmu_state`. The FMU's binary
(the project's native FMI layer, ``fmu_src/native``; or pythonfmu's stock export library) imports this
module from the FMU's ``resources/``; it loads the model package shipped next to it (never the host's
``b2b_planetary``) under a private module name.

Statuses: an error is logged and latched (``native_error``): the native layer answers fmi2Error to it
and to every later call until fmi2Reset; a step the solver cannot make is logged with status Discard
and returns False (fmi2Discard), the state being the one before the step. Entry points catch every
exception: the stock binary would turn one into fmi2Fatal *and* free the Python instance. The native
layer steps without Python through :meth:`native_binding` (the shared buffers and the compiled step).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from runpy import run_path
from typing import Any
from xml.etree.ElementTree import Element

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Initial, Fmi2Status

MODEL_NAME = "BackToBackPlanetary"
#: Names of the files this slave expects in ``resources/`` (written by build_fmu.py).
MESH_TABLE_FILE = "mesh_table.npz"
GEARBOX_FILE = "gearbox.toml"  # the rig's description (b2b_planetary.gearbox.gearbox_file)
BUILD_INFO_FILE = "build_info.json"


#: The package loader and the FMU-state hooks, shipped next to this file (build_fmu.py), and the model-description
#: decoration (shared with the companion FMUs; only the builder calls to_xml). Run by path (runpy), they never get a
#: name in sys.modules: modules of FMUs share one interpreter, and another build's copy can never stand in for them
#: (only this slave module's own name is fixed, by pythonfmu).
_package = run_path(str(Path(__file__).with_name("backtoback_fmu_package.py")))
_state = run_path(str(Path(__file__).with_name("backtoback_fmu_state.py")))
DESCRIPTION_MODULE = "b2b_fmu_description.py"


#: The model description's text; ``dof`` = 2·(3 + N) for N planets per set.
DESCRIPTION = (
    "Back-to-back planetary gearbox with power recirculation (Hammami et al.): {dof}-DOF "
    "torsional lumped-parameter model, load-dependent mesh stiffness tables, implicit Newmark"
)


# -- the slave ------------------------------------------------------------------------------
class BackToBackPlanetary(_state["FmuStateHooks"], Fmi2Slave):
    """Back-to-back planetary gearbox rig (Hammami et al.), torsional model of 2·(3 + N) DOF (12 on the paper's rig).

    Inputs ``motor_speed`` (rad/s) and ``arm_torque`` (N.m) set before doStep(t, h) are reached
    at t + h by a linear ramp from the previous values (first-order hold, one-step lag); outputs
    change only in doStep, so there is no direct feedthrough.
    """

    author = "b2b-planetary project"
    description = DESCRIPTION.format(dof=12)  # the paper's rig; to_xml writes the shipped gearbox's count
    version = "0.1.0"
    license = "MIT"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=1e-4)
    log_categories = {
        "logStatusWarning": "Messages logged with status fmi2Warning (arm torque above the ISO 6336 limit).",
        "logStatusDiscard": "Messages logged with status fmi2Discard.",
        "logStatusError": "Messages logged with status fmi2Error: bad inputs/parameters/state, failed steps.",
        "logStatusFatal": "Messages logged with status fmi2Fatal.",
        "logAll": "All other messages (information).",
    }

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.modelName = MODEL_NAME
        resources = Path(self.resources)
        self._lib, self._digest, self._package_path = _package["load_model_package"](resources)
        self._mesh_table_path = resources / MESH_TABLE_FILE
        self._mesh = _package["mesh_law"](self._lib, self._digest, self._mesh_table_path)
        try:
            self._build_info = json.loads((resources / BUILD_INFO_FILE).read_text())
        except (OSError, ValueError):
            self._build_info = {}
        self._rig = self._lib.load_gearbox(resources / GEARBOX_FILE)
        # The rig's solver gives the input ranges of the shipped table and the parameters' start values.
        self._solver = self._lib.solvers.solver.Solver(rig=self._rig, mesh_law=self._mesh)
        self._solver_key: tuple | None = None
        self._iso_limit = float(self._solver.iso_limit)
        iface = self._lib.solvers.interface
        self._var_table = iface.variables(self._solver)  # indexed by value reference
        self._real: list[float] = []
        self._setters: dict[int, Any] = {}
        for var in self._var_table:
            self._add(var)
        vr_of = {v.name: vr for vr, v in enumerate(self._var_table)}
        self._vr_speed, self._vr_torque = 0, 1  # the two inputs come first (speed, load torque; either layout)
        self._param_vr = {name: vr_of[name] for name in iface.PARAMETERS}
        self._input_bounds = {vr: (self._var_table[vr].lo, self._var_table[vr].hi)
                              for vr in (self._vr_speed, self._vr_torque)}
        self._output_names = tuple(v.name for v in self._var_table if v.causality == "output")
        self._first_output = vr_of[self._output_names[0]]
        self._n_out = len(self._output_names)
        # One float64 buffer holds every variable; the native FMI layer reads and writes it in place
        # (inputs before doStep, outputs after), so it is never replaced, only written into.
        self._real = np.array(self._real, dtype=float)
        self._out = self._real[self._first_output :]
        self._binding: dict | None = None  # the arrays shared with the native layer

        self._phase = "instantiated"  # -> "initialization" -> "stepping"
        self._start_time = 0.0
        self._state = None  # solver state array once initialised
        self._init_inputs = (math.nan, math.nan)  # inputs initial_state() was called with
        self._error: str | None = None  # latched error message
        self._warned: set[str] = set()  # warning-once flags

    # -- variables ------------------------------------------------------------------------
    def _add(self, var: Any) -> None:
        """Register ``var`` (an ``interface.Variable``) as a Real backed by ``self._real[vr]``."""
        vr = len(self._real)
        self._real.append(float(var.start))
        causality = Fmi2Causality[var.causality]
        parameter = causality == Fmi2Causality.parameter
        setter = None
        if causality != Fmi2Causality.output:

            def setter(value: float, _vr: int = vr) -> None:
                self._set_one(_vr, value)

            self._setters[vr] = setter
        real = Real(
            var.name,
            causality=causality,
            variability=Fmi2Variability.fixed if parameter else Fmi2Variability.continuous,
            initial=Fmi2Initial.exact if parameter else None,
            description=var.description,
            getter=lambda _vr=vr: float(self._real[_vr]),
            setter=setter,
        )
        self.register_variable(real)
        assert real.value_reference == vr

    def _check_value(self, vr: int, value: float) -> str | None:
        """Why ``value`` is not acceptable for variable ``vr`` (None if it is)."""
        return self._lib.solvers.interface.problem(self._var_table[vr], value)

    def _set_one(self, vr: int, value: float) -> None:
        value = float(value)
        name = self.vars[vr].name
        if self._error is not None:
            self._log_error(
                f"fmi2SetReal({name} = {value!r}) ignored: the instance is in the error state "
                f"({self._error}); call fmi2Reset"
            )
            return
        if vr in self._param_vr.values() and self._phase == "stepping":
            self._fail(
                f"fmi2SetReal({name} = {value!r}): parameter {name} is fixed and cannot change after initialization"
            )
            return
        problem = self._check_value(vr, value)
        self._real[vr] = value
        if problem is not None:
            self._fail(f"fmi2SetReal: {problem}")

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        try:
            real, inputs = self._real, self._input_bounds
            for vr, value in zip(vrs, values, strict=True):
                # Fast path (every communication step): an input inside its range. NaN fails the
                # comparison and takes the checked path below.
                bounds = inputs.get(vr)
                if bounds is not None and self._error is None and bounds[0] <= value <= bounds[1]:
                    real[vr] = value
                    continue
                setter = self._setters.get(vr)
                if setter is None:
                    what = self.vars[vr].name if vr in self.vars else f"valueReference {vr}"
                    self._fail(f"fmi2SetReal: {what} cannot be set (not an input or parameter)")
                    continue
                setter(value)
        except Exception as exc:  # never let an exception reach pythonfmu (-> fmi2Fatal)
            self._fail(f"fmi2SetReal failed: {type(exc).__name__}: {exc}")

    def get_real(self, vrs: list[int]) -> list[float]:
        real = self._real
        try:
            if self._state is None and self._error is None and any(vr >= self._first_output for vr in vrs):
                self._provisional_outputs()
            return [float(real[vr]) for vr in vrs]
        except Exception as exc:
            self._log_error(f"fmi2GetReal failed: {type(exc).__name__}: {exc}")
            return [float(real[vr]) if 0 <= vr < len(real) else math.nan for vr in vrs]

    def _non_real(self, what: str, vrs: list[int]) -> None:
        self._log_error(f"{what}: this FMU has only Real variables (valueReferences {list(vrs)})")

    def get_integer(self, vrs: list[int]) -> list[int]:
        self._non_real("fmi2GetInteger", vrs)
        return [0] * len(vrs)

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        self._non_real("fmi2GetBoolean", vrs)
        return [False] * len(vrs)

    def get_string(self, vrs: list[int]) -> list[str]:
        self._non_real("fmi2GetString", vrs)
        return [""] * len(vrs)

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        self._fail(f"fmi2SetInteger: this FMU has only Real variables (valueReferences {list(vrs)})")

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        self._fail(f"fmi2SetBoolean: this FMU has only Real variables (valueReferences {list(vrs)})")

    def set_string(self, vrs: list[int], values: list[str]) -> None:
        self._fail(f"fmi2SetString: this FMU has only Real variables (valueReferences {list(vrs)})")

    # -- logging and errors ---------------------------------------------------------------
    def _log_error(self, msg: str) -> None:
        self.log(msg, Fmi2Status.error)

    def _fail(self, msg: str) -> bool:
        """Log ``msg`` with status Error and latch the error state; returns False (for do_step)."""
        self._log_error(msg)
        if self._error is None:
            self._error = msg
        return False

    def _discard(self, t: float, h: float, exc: Exception) -> bool:
        """A step that failed in the solver: logged with status Discard, not latched (the state is
        the one before the step); returns False (do_step's answer for fmi2Discard)."""
        self.log(f"fmi2DoStep(t = {t!r} s, h = {h!r} s): solver failed: {exc}; the state is the one at t = {t!r} s",
                 Fmi2Status.discard)
        return False

    def _warn_once(self, key: str, msg: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.log(msg, Fmi2Status.warning)

    def _check_iso(self, torque: float) -> None:
        if torque > self._iso_limit:
            self._warn_once(
                "iso6336",
                f"arm_torque = {torque!r} N.m exceeds the ISO 6336 limit of "
                f"{self._iso_limit:g} N.m for these gears (still inside the mesh tables; "
                "warned once)",
            )

    # -- the solver -----------------------------------------------------------------------
    def _param(self, name: str) -> float:
        return float(self._real[self._param_vr[name]])

    def _ensure_solver(self) -> Any:
        """The solver for the current parameter values (rebuilt only when they changed)."""
        values = {name: self._param(name) for name in self._param_vr}
        key = tuple(values.values())
        if self._solver_key != key:
            self._solver = self._lib.solvers.solver.solver_for(values, self._mesh, self._rig)
            self._solver_key = key
        return self._solver

    def _store_outputs(self) -> None:
        self._solver.output_array(self._state, self._out)

    def _provisional_outputs(self) -> None:
        """Outputs in initialization mode: the initial state for the current inputs/parameters."""
        try:
            solver = self._ensure_solver()
            w, tq = float(self._real[self._vr_speed]), float(self._real[self._vr_torque])
            state = solver.initial_state(w, tq)
            solver.output_array(state, self._out)
        except Exception as exc:  # reported for real in exitInitializationMode
            self.log(f"outputs not yet computable in initialization mode: {exc}", Fmi2Status.warning)

    # -- FMI life cycle -------------------------------------------------------------------
    def setup_experiment(
        self, start_time: float, stop_time: float | None = None, tolerance: float | None = None
    ) -> None:
        try:
            self._start_time = float(start_time)
            if not (math.isfinite(self._start_time) and self._start_time >= 0.0):
                self._fail(f"fmi2SetupExperiment: startTime = {start_time!r} s must be finite and >= 0")
        except Exception as exc:
            self._fail(f"fmi2SetupExperiment failed: {type(exc).__name__}: {exc}")

    def enter_initialization_mode(self) -> None:
        self._phase = "initialization"

    def exit_initialization_mode(self) -> None:
        try:
            if self._error is not None:
                self._log_error(f"fmi2ExitInitializationMode: the instance is in the error state ({self._error})")
                return
            for vr in [self._vr_speed, self._vr_torque, *self._param_vr.values()]:
                problem = self._check_value(vr, self._real[vr])
                if problem is not None:
                    self._fail(f"fmi2ExitInitializationMode: {problem}")
                    return
            solver = self._ensure_solver()
            w, tq = float(self._real[self._vr_speed]), float(self._real[self._vr_torque])
            state = solver.initial_state(w, tq)
            state[0] = self._start_time  # state[0] is the time (0 from initial_state)
            self._state = state
            self._init_inputs = (w, tq)
            self._phase = "stepping"
            self._check_iso(tq)
            self._store_outputs()
        except Exception as exc:
            self._fail(f"fmi2ExitInitializationMode failed: {type(exc).__name__}: {exc}")

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            if self._error is not None:
                self._log_error(
                    f"fmi2DoStep(t = {current_time!r} s) refused: the instance is in the error "
                    f"state ({self._error}); call fmi2Reset"
                )
                return False
            if self._state is None:
                return self._fail("fmi2DoStep called before fmi2ExitInitializationMode")
            h = float(step_size)
            if not (math.isfinite(h) and h > 0.0):
                return self._fail(
                    f"fmi2DoStep: communication step size h = {step_size!r} s must be finite and "
                    "> 0 (allowed range (0, inf) s); step refused"
                )
            real = self._real
            tq = float(real[self._vr_torque])
            if tq > self._iso_limit:
                self._check_iso(tq)
            state = self._state
            if abs(state[0] - current_time) > 1e-9 * max(1.0, abs(current_time)):
                return self._fail(f"fmi2DoStep: currentCommunicationPoint = {current_time!r} s does not match "
                                  f"the FMU's time {state[0]!r} s")
            state[0] = current_time
            # in place; on failure the solver leaves the state as it was
            self._solver.step(state, real[self._vr_speed], tq, current_time + h, self._out)
            return True
        except self._lib.solvers.solver.SolverError as exc:  # the state is as before the step: a retry may work
            return self._discard(current_time, step_size, exc)
        except Exception as exc:  # ValueError (input/time), anything else
            return self._fail(f"fmi2DoStep(t = {current_time!r} s, h = {step_size!r} s): {type(exc).__name__}: {exc}")

    def terminate(self) -> None:
        self._phase = "terminated"

    # -- the native FMI layer (fmu_src/native): what it shares and asks -------------------------
    @property
    def native_error(self) -> str | None:
        """The latched error message (None: no error); the native layer answers fmi2Error while set."""
        return self._error

    def native_fail(self, msg: str) -> None:
        self._fail(msg)

    def native_binding(self) -> dict | None:
        """None: the native layer asks Python for every step, which runs the C run time through the
        library (``Solver.step``). The self-contained FMU (build_fmu.py's default) has no Python at all."""
        return None

    def native_step_failed(self, t: float, h: float) -> int:
        """The compiled step failed (the native layer restored the state): explain, answer Discard."""
        self._discard(t, h, self._solver.failure(self._binding["info"]))
        return int(Fmi2Status.discard)

    @staticmethod
    def native_check_state(state: Any) -> str | None:
        """Why a deserialized state is unusable (None: usable), for fmi2DeSerializeFMUstate."""
        return getattr(state, "reason", None) if not isinstance(state, dict) else None

    # -- model description ----------------------------------------------------------------
    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        """pythonfmu's description plus units, bounds, InitialUnknowns and output dependencies."""
        root = super().to_xml(model_options or {})
        root.set("description", DESCRIPTION.format(dof=2 * (3 + self._rig.n_planets)))
        iface = self._lib.solvers.interface
        decorate = run_path(str(Path(self.resources) / DESCRIPTION_MODULE))["decorate"]
        return decorate(root, self._var_table, iface.UNITS, iface.DISPLAY_UNIT)
