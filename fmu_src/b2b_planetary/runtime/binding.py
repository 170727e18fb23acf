"""The C run time from Python: the library runs the very binary the FMU ships (ctypes).

ctypes rather than an extension module or cffi: the run time is a plain C library with a dozen
entry points that must also be the FMU's own binary (so library and FMU give the same numbers bit for
bit); ctypes loads that file as it is, with nothing compiled against Python's headers and no extra
dependency. :class:`RuntimeModel` holds one instance (its data image and its memory block).

Layer: runtime (the C run time from Python). Uses: runtime.
"""

from __future__ import annotations

import ctypes
import os
from pathlib import Path

import numpy as np

__all__ = ["RuntimeModel", "library", "library_path", "B2B_OK", "B2B_NEWTON_FAILED", "B2B_NOT_FINITE",
           "B2B_STATICS_FAILED", "B2B_BAD_INPUT"]

B2B_OK, B2B_NEWTON_FAILED, B2B_NOT_FINITE, B2B_STATICS_FAILED, B2B_BAD_INPUT = 0, 1, 2, 3, 4
N_PARAMS = 10
#: Environment variable naming a run time library to use instead of the built one (a test's source build).
LIBRARY_ENV = "B2B_PLANETARY_RUNTIME_LIBRARY"


class Info(ctypes.Structure):
    """B2BInfo (b2b_model.h)."""

    _fields_ = [("status", ctypes.c_int64), ("time", ctypes.c_double), ("coordinate", ctypes.c_int64),
                ("iterations", ctypes.c_int64)]


class Params(ctypes.Structure):
    """B2BParams (b2b_model.h)."""

    _fields_ = [("value", ctypes.c_double * N_PARAMS), ("tol", ctypes.c_double), ("max_iter", ctypes.c_int64)]


_P = ctypes.c_void_p
_D = ctypes.POINTER(ctypes.c_double)
_SIGNATURES = {
    "b2b_data_bytes": (ctypes.c_size_t, []),
    "b2b_data_parse": (ctypes.c_int, [_P, _P, ctypes.c_size_t, ctypes.c_char_p, ctypes.c_size_t]),
    "b2b_state_size": (ctypes.c_int64, [_P]),
    "b2b_base_size": (ctypes.c_int64, [_P]),
    "b2b_n_outputs": (ctypes.c_int64, [_P]),
    "b2b_model_bytes": (ctypes.c_size_t, [_P]),
    "b2b_model_init": (_P, [_P, _P]),
    "b2b_model_set_params": (None, [_P, ctypes.POINTER(Params)]),
    "b2b_model_use_damping": (None, [_P, ctypes.c_double]),
    "b2b_model_damping": (_D, [_P, _D]),
    "b2b_mean_mesh_stiffness": (ctypes.c_double, [_P, ctypes.c_int64, ctypes.c_double]),
    "b2b_static_equilibrium": (ctypes.c_int, [_P, ctypes.c_double, ctypes.c_double, _D, ctypes.POINTER(Info)]),
    "b2b_initial_state": (ctypes.c_int, [_P, ctypes.c_double, ctypes.c_double, _D, ctypes.POINTER(Info)]),
    "b2b_advance": (ctypes.c_int, [_P, _D, ctypes.c_double, ctypes.c_double, ctypes.c_double, ctypes.POINTER(Info)]),
    "b2b_outputs": (None, [_P, _D, _D]),
    "b2b_step": (ctypes.c_int, [_P, _D, ctypes.c_double, ctypes.c_double, ctypes.c_double, _D,
                                ctypes.POINTER(Info)]),
    "b2b_run": (ctypes.c_int64, [_P, _D, _D, _D, _D, ctypes.c_int64, _D, ctypes.POINTER(Info)]),
}
_LIBRARY: ctypes.CDLL | None = None


def library_path() -> Path:
    """The run time library for this machine: ``$B2B_PLANETARY_RUNTIME_LIBRARY``, else the host build
    (compiled once per source version into the cache, ``runtime_build.host_library``)."""
    override = os.environ.get(LIBRARY_ENV)
    if override:
        return Path(override)
    from .runtime_build import host_library

    return host_library()


def library() -> ctypes.CDLL:
    """The loaded run time (loaded once per process)."""
    global _LIBRARY
    if _LIBRARY is None:
        lib = ctypes.CDLL(str(library_path()))
        for name, (res, args) in _SIGNATURES.items():
            fn = getattr(lib, name)
            fn.restype, fn.argtypes = res, args
        _LIBRARY = lib
    return _LIBRARY


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(_D)


def _aligned(nbytes: int) -> tuple[np.ndarray, int]:
    """A zeroed buffer of ``nbytes`` and the address of its first 16-byte aligned byte."""
    buf = np.zeros(nbytes + 16, dtype=np.uint8)
    addr = buf.ctypes.data
    return buf, addr + (-addr) % 16


class RuntimeModel:
    """One instance of the C model on a data image (``runtime_data.image``)."""

    def __init__(self, image: bytes) -> None:
        lib = self._lib = library()
        self._image, image_addr = _aligned(len(image))
        ctypes.memmove(image_addr, image, len(image))
        self._data, data_addr = _aligned(lib.b2b_data_bytes())
        err = ctypes.create_string_buffer(256)
        if lib.b2b_data_parse(data_addr, image_addr, len(image), err, len(err)) != 0:
            raise ValueError(err.value.decode())
        self.state_size = int(lib.b2b_state_size(data_addr))
        self.n_outputs = int(lib.b2b_n_outputs(data_addr))
        self._mem, mem_addr = _aligned(lib.b2b_model_bytes(data_addr))
        self._m = lib.b2b_model_init(mem_addr, data_addr)
        if not self._m:
            raise RuntimeError("b2b_model_init failed")
        self.info = Info()
        self._info_ref = ctypes.byref(self.info)
        self._n = (int(lib.b2b_base_size(data_addr)) - 6) // 3
        self._step_arrays: tuple = (None, None)
        self._step_ptrs: tuple = (None, None)

    def set_params(self, values: dict[str, float] | list[float], tol: float, max_iter: int) -> None:
        """Parameters in B2B_P_* order (``runtime_data.PARAMETER_ORDER``)."""
        p = Params()
        for i, v in enumerate(values):
            p.value[i] = float(v)
        p.tol, p.max_iter = float(tol), int(max_iter)
        self._lib.b2b_model_set_params(self._m, ctypes.byref(p))

    def info_array(self) -> np.ndarray:
        """The last call's report as [status, time, coordinate, iterations] (Solver.failure's form)."""
        i = self.info
        return np.array([i.status, i.time, i.coordinate, i.iterations], dtype=float)

    def damping(self, arm_torque: float) -> np.ndarray:
        """The damping matrix (n, n) the run time takes at ``arm_torque`` (N·m), a copy."""
        self._lib.b2b_model_use_damping(self._m, float(arm_torque))
        ptr = self._lib.b2b_model_damping(self._m, None)
        return np.ctypeslib.as_array(ptr, shape=(self._n * self._n,)).reshape(self._n, self._n).copy()

    def mean_mesh_stiffness(self, mesh_type: int, load: float) -> float:
        return float(self._lib.b2b_mean_mesh_stiffness(self._m, int(mesh_type), float(load)))

    def static_equilibrium(self, arm_torque: float, motor_angle: float) -> tuple[int, np.ndarray]:
        u = np.zeros(self._n)
        status = self._lib.b2b_static_equilibrium(self._m, float(arm_torque), float(motor_angle), _ptr(u),
                                                  self._info_ref)
        return status, u

    def initial_state(self, motor_speed: float, arm_torque: float) -> tuple[int, np.ndarray]:
        state = np.zeros(self.state_size)
        status = self._lib.b2b_initial_state(self._m, float(motor_speed), float(arm_torque), _ptr(state),
                                             self._info_ref)
        return status, state

    def advance(self, state: np.ndarray, w: float, tq: float, t1: float) -> int:
        """Advance ``state`` (float64, contiguous) in place."""
        return self._lib.b2b_advance(self._m, _ptr(state), w, tq, t1, self._info_ref)

    def outputs(self, state: np.ndarray, out: np.ndarray) -> None:
        self._lib.b2b_outputs(self._m, _ptr(state), _ptr(out))

    def step(self, state: np.ndarray, w: float, tq: float, t1: float, out: np.ndarray) -> int:
        # a co-simulation loop passes the same two arrays every step: their pointers are made once
        # (``a.ctypes.data_as`` costs microseconds; the arrays are kept alive here, so the pointers stay valid)
        if state is not self._step_arrays[0] or out is not self._step_arrays[1]:
            self._step_arrays = (state, out)
            self._step_ptrs = (_ptr(state), _ptr(out))
        ps, po = self._step_ptrs
        return self._lib.b2b_step(self._m, ps, w, tq, t1, po, self._info_ref)

    def run(self, state: np.ndarray, w: np.ndarray, tq: np.ndarray, t_grid: np.ndarray, out: np.ndarray) -> int:
        return int(self._lib.b2b_run(self._m, _ptr(state), _ptr(w), _ptr(tq), _ptr(t_grid), t_grid.size, _ptr(out),
                                     self._info_ref))
