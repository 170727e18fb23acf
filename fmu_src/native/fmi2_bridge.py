"""The Python half of the project's native FMI 2.0 layer (``fmi2_native.c``); see docs/native-fmi.md.

The C library imports this module from the FMU's ``resources/`` (under the name build_fmu.py gives
it) and calls :func:`instantiate`, then the methods of :class:`NativeInstance` for everything that
is not on the hot path. Each method returns an fmi2Status; none raises. It drives a pythonfmu
:class:`Fmi2Slave` as pythonfmu's own export library would, with three additions:

- statuses: a slave that latches an error (``native_error`` is not None) makes the call fmi2Error;
  a do_step that returns False is fmi2Discard;
- messages: the slave's ``log_queue`` goes to the master's logger after every call (warnings and
  errors always, other messages with debug logging on);
- the hot path: a slave with ``native_binding()`` shares its buffers and compiled step with the C
  layer through :class:`Hot`, refreshed after every call here.
"""

from __future__ import annotations

import ctypes
import importlib
import sys
import traceback
from typing import Any

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
MAX_INPUTS = 8
_P = ctypes.c_void_p


class Hot(ctypes.Structure):
    """Mirror of ``Hot`` in fmi2_native.c (every field 8 bytes, in the same order)."""

    _fields_ = [
        ("ready", ctypes.c_int64),
        ("error", ctypes.c_int64),
        ("time", ctypes.c_double),
        ("step", _P),
        ("real", _P),
        ("n_real", ctypes.c_int64),
        ("n_inputs", ctypes.c_int64),
        ("input_vr", ctypes.c_int64 * MAX_INPUTS),
        ("input_lo", ctypes.c_double * MAX_INPUTS),
        ("input_hi", ctypes.c_double * MAX_INPUTS),
        ("input_quiet_hi", ctypes.c_double * MAX_INPUTS),
        ("inputs", _P),
        ("out", _P),
        ("state", _P),
        ("backup", _P),
        ("n_state", ctypes.c_int64),
        ("fdata", _P),
        ("n_fdata", ctypes.c_int64),
        ("idata", _P),
        ("n_idata", ctypes.c_int64),
        ("fwork", _P),
        ("iwork", _P),
        ("ctrl", _P),
    ]


_LOG_FN = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_int64, ctypes.c_char_p, ctypes.c_char_p)
_ARRAYS = ("real", "inputs", "out", "state", "backup", "fdata", "idata", "fwork", "iwork", "ctrl")


def _address(array: Any) -> int:
    return int(array.ctypes.data)


class _State:
    """An FMU state as the master holds it (never a tuple: the C layer passes it as one argument)."""

    __slots__ = ("value",)

    def __init__(self, value: Any) -> None:
        self.value = value


def _slave_class(module_name: str) -> type:
    from pythonfmu import Fmi2Slave

    module = importlib.import_module(module_name)
    found = [
        obj
        for obj in vars(module).values()
        if isinstance(obj, type) and issubclass(obj, Fmi2Slave) and obj.__module__ == module.__name__
    ]
    if len(found) != 1:
        raise RuntimeError(f"module {module_name} must define exactly one Fmi2Slave subclass, found {len(found)}")
    return found[0]


class NativeInstance:
    """One fmi2Component: the slave, the logger and the shared table."""

    def __init__(self, hot_address: int, c_instance: int, log_address: int, slave_module: str, name: str,
                 guid: str, resources: str, visible: int, logging_on: int) -> None:
        self._hot = Hot.from_address(hot_address)
        self._c_instance = c_instance
        self._log_fn = _LOG_FN(log_address)
        self._cls = _slave_class(slave_module)
        self._kwargs = {"instance_name": name, "resources": resources, "visible": bool(visible)}
        self._logging_on = bool(logging_on)
        self._categories: set[str] | None = None  # None: all
        self._binding: dict | None = None  # keeps the shared arrays alive
        self.slave = self._cls(**self._kwargs)
        self._sync()

    # -- plumbing ---------------------------------------------------------------------------
    def log(self, status: int, category: str, message: str) -> None:
        quiet = status == OK and not (self._logging_on and (self._categories is None or category in self._categories))
        if not quiet:
            self._log_fn(self._c_instance, int(status), category.encode(), message.encode(errors="replace"))

    def _flush(self) -> None:
        queue = getattr(self.slave, "log_queue", None)
        while queue:
            m = queue.pop(0)
            self.log(int(m.status), str(m.category), str(m.msg))

    def _error(self) -> str | None:
        return getattr(self.slave, "native_error", None)

    def _sync(self) -> None:
        """Refresh the shared table from the slave (after every call)."""
        hot = self._hot
        hot.error = 1 if self._error() is not None else 0
        binding = self.slave.native_binding() if hasattr(self.slave, "native_binding") else None
        self._binding = binding
        if binding is None:
            hot.ready = 0
            hot.step = None
            return
        for key in _ARRAYS:
            setattr(hot, key, _address(binding[key]))
        hot.step = binding["step"]
        hot.time = binding["time"]
        hot.n_real = binding["real"].size
        hot.n_state = binding["state"].size
        hot.n_fdata = binding["fdata"].size
        hot.n_idata = binding["idata"].size
        inputs = binding["input_ranges"]
        if len(inputs) > MAX_INPUTS:
            raise ValueError(f"at most {MAX_INPUTS} hot inputs, got {len(inputs)}")
        hot.n_inputs = len(inputs)
        for i, (vr, lo, hi, quiet_hi) in enumerate(inputs):
            hot.input_vr[i], hot.input_lo[i], hot.input_hi[i], hot.input_quiet_hi[i] = vr, lo, hi, quiet_hi
        hot.ready = 1

    def _call(self, what: str, fn, *args) -> int:
        """Run ``fn(*args)``: its status (default OK); Error while the slave holds a latched error."""
        try:
            status = fn(*args)
            status = OK if status is None else int(status)
        except Exception as exc:  # a bridge never lets an exception reach C
            message = f"{what} failed: {type(exc).__name__}: {exc}"
            if hasattr(self.slave, "native_fail"):
                self.slave.native_fail(message)
            else:
                self.slave.log(message, _pythonfmu_status(ERROR))
            self.slave.log(traceback.format_exc(), _pythonfmu_status(OK))
            status = ERROR
        if self._error() is not None:
            status = ERROR
        try:
            self._flush()
            self._sync()
        except Exception as exc:
            self.log(ERROR, "logStatusError", f"{what}: the FMU's bridge failed: {type(exc).__name__}: {exc}")
            self._hot.ready, self._hot.error = 0, 1
            return ERROR
        return status

    # -- life cycle ---------------------------------------------------------------------------
    def set_debug_logging(self, on: int, categories: int, n: int) -> int:
        def run() -> None:
            self._logging_on = bool(on)
            names = [ctypes.cast(categories, ctypes.POINTER(ctypes.c_char_p))[i].decode() for i in range(n)]
            unknown = [c for c in names if c not in self.slave.log_categories]
            if unknown:
                self.log(ERROR, "logStatusError", f"fmi2SetDebugLogging: unknown log categories {unknown}; "
                         f"this FMU has {sorted(self.slave.log_categories)}")
                return ERROR
            self._categories = set(names) if names else None
            return OK

        return self._call("fmi2SetDebugLogging", run)

    def setup_experiment(self, tol_defined: int, tol: float, start: float, stop_defined: int, stop: float) -> int:
        return self._call("fmi2SetupExperiment", self.slave.setup_experiment, start,
                          stop if stop_defined else None, tol if tol_defined else None)

    def enter_initialization_mode(self) -> int:
        return self._call("fmi2EnterInitializationMode", self.slave.enter_initialization_mode)

    def exit_initialization_mode(self) -> int:
        return self._call("fmi2ExitInitializationMode", self.slave.exit_initialization_mode)

    def terminate(self) -> int:
        return self._call("fmi2Terminate", self.slave.terminate)

    def reset(self) -> int:
        def run() -> None:
            self.slave = self._cls(**self._kwargs)  # as pythonfmu does: a new slave

        return self._call("fmi2Reset", run)

    def free(self) -> int:
        self._flush()
        self._binding = None
        self._hot.ready = 0
        self.slave = None
        return OK

    def do_step(self, t: float, h: float) -> int:
        return self._call("fmi2DoStep", lambda: OK if self.slave.do_step(t, h) else DISCARD)

    def step_failed(self, t: float, h: float) -> int:
        """The compiled step failed (state already restored by C): the slave explains it."""
        return self._call("fmi2DoStep", self.slave.native_step_failed, t, h)

    # -- variables ----------------------------------------------------------------------------
    def set_real(self, vrs: int, values: int, n: int) -> int:
        vr = (ctypes.c_uint32 * n).from_address(vrs) if n else []
        val = (ctypes.c_double * n).from_address(values) if n else []
        return self._call("fmi2SetReal", self.slave.set_real, list(vr), list(val))

    def get_real(self, vrs: int, values: int, n: int) -> int:
        def run() -> int:
            vr = list((ctypes.c_uint32 * n).from_address(vrs)) if n else []
            out = self.slave.get_real(vr)
            target = (ctypes.c_double * n).from_address(values)
            for i, v in enumerate(out):
                target[i] = float(v)
            return ERROR if self._error() is not None else OK

        return self._call("fmi2GetReal", run)

    def _get(self, what: str, getter, ctype, vrs: int, values: int, n: int) -> int:
        def run() -> None:
            out = getter(list((ctypes.c_uint32 * n).from_address(vrs)) if n else [])
            target = (ctype * n).from_address(values)
            for i, v in enumerate(out):
                target[i] = v

        return self._call(what, run)

    def get_integer(self, vrs: int, values: int, n: int) -> int:
        return self._get("fmi2GetInteger", self.slave.get_integer, ctypes.c_int, vrs, values, n)

    def get_boolean(self, vrs: int, values: int, n: int) -> int:
        return self._get("fmi2GetBoolean", lambda v: [int(bool(b)) for b in self.slave.get_boolean(v)],
                         ctypes.c_int, vrs, values, n)

    def get_string(self, vrs: int, values: int, n: int) -> int:
        def getter(v: list[int]) -> list[bytes]:
            self._strings = [str(s).encode() for s in self.slave.get_string(v)]  # alive until the next call
            return self._strings

        return self._get("fmi2GetString", getter, ctypes.c_char_p, vrs, values, n)

    def _set(self, what: str, setter, ctype, vrs: int, values: int, n: int, convert=lambda v: v) -> int:
        vr = list((ctypes.c_uint32 * n).from_address(vrs)) if n else []
        val = [convert(v) for v in (ctype * n).from_address(values)] if n else []
        return self._call(what, setter, vr, val)

    def set_integer(self, vrs: int, values: int, n: int) -> int:
        return self._set("fmi2SetInteger", self.slave.set_integer, ctypes.c_int, vrs, values, n)

    def set_boolean(self, vrs: int, values: int, n: int) -> int:
        return self._set("fmi2SetBoolean", self.slave.set_boolean, ctypes.c_int, vrs, values, n, bool)

    def set_string(self, vrs: int, values: int, n: int) -> int:
        return self._set("fmi2SetString", self.slave.set_string, ctypes.c_char_p, vrs, values, n,
                         lambda b: b.decode())

    # -- FMU states ---------------------------------------------------------------------------
    def get_state(self) -> _State | None:
        holder: list[Any] = []
        status = self._call("fmi2GetFMUstate", lambda: holder.append(self.slave._get_fmu_state()))
        return _State(holder[0]) if status <= WARNING and holder else None

    def set_state(self, state: Any) -> int:
        if not isinstance(state, _State):
            self.log(ERROR, "logStatusError", "fmi2SetFMUstate: not a state of this FMU")
            return ERROR
        return self._call("fmi2SetFMUstate", self.slave._set_fmu_state, state.value)

    def serialize(self, state: Any) -> bytes | None:
        if not isinstance(state, _State):
            self.log(ERROR, "logStatusError", "fmi2SerializeFMUstate: not a state of this FMU")
            return None
        holder: list[bytes] = []
        status = self._call("fmi2SerializeFMUstate", lambda: holder.append(self.slave._fmu_state_to_bytes(state.value)))
        return bytes(holder[0]) if status <= WARNING and holder else None

    def deserialize(self, data: bytes) -> _State | None:
        holder: list[Any] = []
        check = getattr(self.slave, "native_check_state", None)

        def run() -> int:
            value = self.slave._fmu_state_from_bytes(data)
            problem = check(value) if check is not None else None
            if problem is not None:  # an error like any other: latched
                self.slave.native_fail(f"fmi2DeSerializeFMUstate: {problem}")
                return ERROR
            holder.append(value)
            return OK

        status = self._call("fmi2DeSerializeFMUstate", run)
        return _State(holder[0]) if status <= WARNING and holder else None


def _pythonfmu_status(status: int) -> Any:
    from pythonfmu.enums import Fmi2Status

    return Fmi2Status(status)


def instantiate(hot_address: int, c_instance: int, log_address: int, slave_module: str, name: str, guid: str,
                resources: str, visible: int, logging_on: int) -> NativeInstance | None:
    """Called by fmi2Instantiate; None (after logging why) if the slave cannot be made."""
    try:
        return NativeInstance(hot_address, c_instance, log_address, slave_module, name, guid, resources, visible,
                              logging_on)
    except Exception as exc:
        msg = f"fmi2Instantiate: {type(exc).__name__}: {exc}\n{traceback.format_exc()}"
        try:
            _LOG_FN(log_address)(c_instance, ERROR, b"logStatusError", msg.encode(errors="replace"))
        except Exception:
            print(msg, file=sys.stderr)
        return None


__all__ = ["Hot", "NativeInstance", "instantiate"]
