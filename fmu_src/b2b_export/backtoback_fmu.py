"""FMI 2.0 Co-Simulation slave ``BackToBackPlanetary`` for pythonfmu (``build_fmu.py --runtime python``): a thin
forwarder to the C run time.

No model here: every FMI call goes, through ctypes, to the FMI 2.0 layer of the C run time (the very library the
self-contained FMU ships as its binary; here ``resources/runtime/<platform>/``), which loads the data image
``resources/b2b_model.bin``. The variable table (from ``b2b_planetary.solvers.interface.variables``, the one table) and
the GUID come from ``resources/b2b_interface.json``, written by the builder (:mod:`b2b_export.pythonfmu_fmu`).

Layer: the exporter's pythonfmu slave, shipped in the FMU's resources/ and run there by pythonfmu's binary: it uses
only the standard library and pythonfmu (shipped beside it by pythonfmu's builder), never the model package or
the rest of the exporter (no numpy either).

Statuses: the C layer checks every value, logs (its messages reach pythonfmu's log) and latches errors; pythonfmu
cannot return fmi2Error, so a refused call succeeds and every later fmi2DoStep answers fmi2Discard (the C layer
refuses it) until fmi2Reset or fmi2SetFMUstate of a state saved before. An FMU state is the C layer's own state
(:class:`_State`, set back directly, also out of the error state); serialized, it is the C layer's serialized
state (bytes, deserialized into the instance it is set into).
"""

from __future__ import annotations

import ctypes
import json
import platform
import sys
import weakref
from pathlib import Path
from typing import Any
from xml.etree.ElementTree import Element

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Initial, Fmi2Status

MODEL_NAME = "BackToBackPlanetary"
#: The builder's interface file in resources/ (variables, units, GUID, run time libraries).
INTERFACE_FILE = "b2b_interface.json"
#: The model-description decoration shipped beside this file (only the builder calls to_xml).
DESCRIPTION_MODULE = "b2b_fmu_description.py"
_PLATFORMS = {"linux": "linux64", "win32": "win64", "darwin": "darwin64"}


def _platform() -> str:
    """The FMI 2.0 platform folder of this process's Python: the run time ships for 64-bit x86 (and darwin64's
    universal binary, arm64 included) only."""
    name = _PLATFORMS.get(sys.platform, sys.platform)
    machine = platform.machine().lower()
    if sys.maxsize <= 2**32 or (name != "darwin64" and machine not in ("x86_64", "amd64")):
        return f"{name} ({machine}, {'64' if sys.maxsize > 2**32 else '32'}-bit)"
    return name

_LOGGER = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)


class _Callbacks(ctypes.Structure):
    """fmi2CallbackFunctions; no memory functions: the C layer then uses calloc/free."""

    _fields_ = [("logger", _LOGGER), ("allocateMemory", ctypes.c_void_p), ("freeMemory", ctypes.c_void_p),
                ("stepFinished", ctypes.c_void_p), ("componentEnvironment", ctypes.c_void_p)]


_C, _U, _D, _I = ctypes.c_void_p, ctypes.c_uint, ctypes.c_double, ctypes.c_int
_SIGNATURES = {
    "fmi2Instantiate": (_C, [ctypes.c_char_p, _I, ctypes.c_char_p, ctypes.c_char_p, ctypes.POINTER(_Callbacks),
                             _I, _I]),
    "fmi2FreeInstance": (None, [_C]),
    "fmi2SetupExperiment": (_I, [_C, _I, _D, _D, _I, _D]),
    "fmi2EnterInitializationMode": (_I, [_C]),
    "fmi2ExitInitializationMode": (_I, [_C]),
    "fmi2Terminate": (_I, [_C]),
    "fmi2DoStep": (_I, [_C, _D, _D, _I]),
    "fmi2GetFMUstate": (_I, [_C, ctypes.POINTER(_C)]),
    "fmi2SetFMUstate": (_I, [_C, _C]),
    "fmi2FreeFMUstate": (_I, [_C, ctypes.POINTER(_C)]),
    "fmi2SerializedFMUstateSize": (_I, [_C, _C, ctypes.POINTER(ctypes.c_size_t)]),
    "fmi2SerializeFMUstate": (_I, [_C, _C, ctypes.c_char_p, ctypes.c_size_t]),
    "fmi2DeSerializeFMUstate": (_I, [_C, ctypes.c_char_p, ctypes.c_size_t, ctypes.POINTER(_C)]),
    **{f"fmi2{op}{kind}": (_I, [_C, ctypes.POINTER(_U), ctypes.c_size_t, ctypes.POINTER(ctype)])
       for op in ("Get", "Set") for kind, ctype in (("Real", _D), ("Integer", _I), ("Boolean", _I),
                                                    ("String", ctypes.c_char_p))},
}
_LIBRARIES: dict[str, ctypes.CDLL] = {}


def _library(path: Path) -> ctypes.CDLL:
    """The C run time at ``path``, loaded once per process."""
    key = str(path)
    if key not in _LIBRARIES:
        lib = ctypes.CDLL(key)
        for name, (res, args) in _SIGNATURES.items():
            fn = getattr(lib, name)
            fn.restype, fn.argtypes = res, args
        _LIBRARIES[key] = lib
    return _LIBRARIES[key]


def _array(ctype, values) -> Any:
    return (ctype * len(values))(*values)


class BackToBackPlanetary(Fmi2Slave):
    """The gearbox rig's FMU, its every call answered by the C run time (see the module docstring)."""

    author = "b2b-planetary project"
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
        self._c = None
        resources = Path(self.resources)
        self._iface = json.loads((resources / INTERFACE_FILE).read_text(encoding="utf-8"))
        self.guid = self._iface["guid"]  # the data image's, which the C layer checks
        self.description = self._iface["description"]
        for row in self._iface["variables"]:
            self._register(row)
        here = _platform()
        library = self._iface["libraries"].get(here)
        if library is None:
            raise RuntimeError(f"this FMU ships the C run time for {', '.join(self._iface['libraries'])} only, "
                               f"not for {here}")
        self._lib = _library(resources / library)
        # The C layer calls back through a weak reference: a bound method would tie the instance to itself and
        # leave its C instance alive until the cyclic collector runs (pythonfmu's fmi2Reset makes a new one).
        on_log = weakref.WeakMethod(self._on_log)

        def logger(*args) -> None:
            method = on_log()
            if method is not None:
                method(*args)

        self._logger = _LOGGER(logger)  # kept alive as long as the instance
        self._callbacks = _Callbacks(logger=self._logger)
        self._c = self._lib.fmi2Instantiate(self.instance_name.encode(), 1, self.guid.encode(),
                                            resources.resolve().as_uri().encode(), ctypes.byref(self._callbacks),
                                            0, 1)
        if not self._c:
            raise RuntimeError("the C run time refused fmi2Instantiate: " +
                               "; ".join(m.msg for m in self.log_queue))

    def _register(self, row: list) -> None:
        name, causality, _unit, _start, _lo, _hi, description = row
        parameter = causality == "parameter"
        # get_real/set_real go to the C layer; pythonfmu's own per-variable getter would be a closure over the
        # instance (a reference cycle), so it gets one that is never called
        self.register_variable(Real(
            name, causality=Fmi2Causality[causality],
            variability=Fmi2Variability.fixed if parameter else Fmi2Variability.continuous,
            initial=Fmi2Initial.exact if parameter else None, description=description, getter=_unused_getter))

    def _on_log(self, _env, _name, status: int, category: bytes, message: bytes) -> None:
        # the C layer passes the message as the format, '%' doubled (no varargs to read)
        text = (message or b"").decode("utf-8", "replace").replace("%%", "%")
        self.log(text, Fmi2Status(status) if 0 <= status <= 4 else Fmi2Status.error,
                 (category or b"logAll").decode())

    def __del__(self) -> None:
        if getattr(self, "_c", None):
            self._lib.fmi2FreeInstance(self._c)
            self._c = None

    # -- variables ------------------------------------------------------------------------
    def get_real(self, vrs: list[int]) -> list[float]:
        values = (ctypes.c_double * len(vrs))()
        self._lib.fmi2GetReal(self._c, _array(_U, vrs), len(vrs), values)
        return list(values)

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        self._lib.fmi2SetReal(self._c, _array(_U, vrs), len(vrs), _array(_D, values))

    def _non_real(self, what: str, vrs: list[int], values=None) -> None:
        """The C layer's answer to a non-Real access (an error: this FMU has only Real variables)."""
        n = len(vrs)
        getattr(self._lib, what)(self._c, _array(_U, vrs), n, (_I * n)(*(values or [0] * n)))

    def get_integer(self, vrs: list[int]) -> list[int]:
        self._non_real("fmi2GetInteger", vrs)
        return [0] * len(vrs)

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        self._non_real("fmi2GetBoolean", vrs)
        return [False] * len(vrs)

    def get_string(self, vrs: list[int]) -> list[str]:
        self._lib.fmi2GetString(self._c, _array(_U, vrs), len(vrs), (ctypes.c_char_p * len(vrs))())
        return [""] * len(vrs)

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        self._non_real("fmi2SetInteger", vrs, [int(v) for v in values])

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        self._non_real("fmi2SetBoolean", vrs, [int(bool(v)) for v in values])

    def set_string(self, vrs: list[int], values: list[str]) -> None:
        strings = (ctypes.c_char_p * len(vrs))(*(str(v).encode() for v in values))
        self._lib.fmi2SetString(self._c, _array(_U, vrs), len(vrs), strings)

    # -- life cycle -------------------------------------------------------------------------
    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        self._lib.fmi2SetupExperiment(self._c, tolerance is not None, tolerance or 0.0, float(start_time),
                                      stop_time is not None, stop_time or 0.0)

    def enter_initialization_mode(self) -> None:
        self._lib.fmi2EnterInitializationMode(self._c)

    def exit_initialization_mode(self) -> None:
        self._lib.fmi2ExitInitializationMode(self._c)

    def do_step(self, current_time: float, step_size: float) -> bool:
        """fmi2OK or fmi2Warning: True; anything else False (pythonfmu answers fmi2Discard)."""
        # noSetFMUStatePriorToCurrentPoint false: this FMU's states can be set back
        return self._lib.fmi2DoStep(self._c, float(current_time), float(step_size), 0) in (0, 1)

    def terminate(self) -> None:
        self._lib.fmi2Terminate(self._c)

    # -- FMU state: the C layer's own, serialized as the C layer serializes it ------------------------------------
    def _get_fmu_state(self) -> _State:
        handle = ctypes.c_void_p()
        if self._lib.fmi2GetFMUstate(self._c, ctypes.byref(handle)) != 0:
            handle = ctypes.c_void_p()  # logged by the C layer; setting this state is refused
        return _State(self, handle)

    def _fmu_state_bytes(self, state: ctypes.c_void_p) -> bytes:
        size = ctypes.c_size_t()
        if not state or self._lib.fmi2SerializedFMUstateSize(self._c, state, ctypes.byref(size)) != 0:
            return b""
        buf = ctypes.create_string_buffer(size.value)
        if self._lib.fmi2SerializeFMUstate(self._c, state, buf, size.value) != 0:
            return b""
        return buf.raw

    def _set_fmu_state(self, state: _State | bytes) -> None:
        if isinstance(state, _State) and state.slave is self:
            self._lib.fmi2SetFMUstate(self._c, state.handle)  # a refused (NULL) state: logged and latched
            return
        data = state.to_bytes() if isinstance(state, _State) else bytes(state) if isinstance(state, bytes) else b""
        handle = ctypes.c_void_p()
        if self._lib.fmi2DeSerializeFMUstate(self._c, data, len(data), ctypes.byref(handle)) != 0:
            return  # logged and latched by the C layer
        try:
            self._lib.fmi2SetFMUstate(self._c, handle)
        finally:
            self._lib.fmi2FreeFMUstate(self._c, ctypes.byref(handle))

    @staticmethod
    def _fmu_state_to_bytes(state: _State | bytes) -> bytes:
        return state.to_bytes() if isinstance(state, _State) else bytes(state)

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> bytes:
        return bytes(state)  # deserialized by the instance it is set into (_set_fmu_state)

    # -- model description (the builder only) ------------------------------------------------------
    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        """pythonfmu's description plus units, bounds, InitialUnknowns and output dependencies."""
        from runpy import run_path  # run by path: no name in sys.modules

        root = super().to_xml(model_options or {})
        decorate = run_path(str(Path(self.resources) / DESCRIPTION_MODULE))["decorate"]
        return decorate(root, [_Var(*row) for row in self._iface["variables"]],
                        {k: tuple(v) for k, v in self._iface["units"].items()}, self._iface["display_unit"])


def _unused_getter() -> float:
    raise RuntimeError("the variables are read through get_real, from the C layer")


class _State:
    """An FMU state of one instance: the C layer's handle, freed when pythonfmu frees the state. It holds its
    instance, so the C instance outlives it."""

    def __init__(self, slave: BackToBackPlanetary, handle: ctypes.c_void_p) -> None:
        self.slave, self.handle = slave, handle

    def to_bytes(self) -> bytes:
        return self.slave._fmu_state_bytes(self.handle)

    def __del__(self) -> None:
        if self.handle and getattr(self.slave, "_c", None):
            self.slave._lib.fmi2FreeFMUstate(self.slave._c, ctypes.byref(self.handle))
            self.handle = ctypes.c_void_p()


class _Var:
    """One row of the interface file as ``decorate`` reads it."""

    def __init__(self, name, causality, unit, start, lo, hi, description) -> None:
        self.name, self.causality, self.unit, self.start = name, causality, unit, start
        self.lo, self.hi, self.description = lo, hi, description
