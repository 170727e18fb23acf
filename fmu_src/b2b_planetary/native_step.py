"""The compiled co-simulation step as a C function (a numba ``cfunc``), for the FMU's native layer.

The FMU's C layer (``fmu_src/native/fmi2_native.c``) calls it on every fmi2DoStep without
entering Python. It is :func:`solver.step_kernel` behind a C signature; the arrays come from
:meth:`Solver.native_binding`. Imported only by the FMU (compiling it takes seconds, once).

C signature (all arrays owned by the Solver and the FMU slave)::

    int32 step(double t1, double *inputs /* motor_speed rad/s, arm_torque N·m */,
               double *state /* STATE_SIZE */, double *out /* N_OUTPUTS */,
               double *fdata, int64 n_fdata, int64 *idata, int64 n_idata,
               double *fwork /* WORK_FLOATS */, int64 *iwork /* WORK_INTS */, double *ctrl /* CTRL_SIZE */)

``ctrl`` = [dt_max (s), tol, max_iter, then the solver's info: status, time (s), coordinate,
iterations]; the return value is the status (0 = OK, see ``newmark``: NEWTON_FAILED, NOT_FINITE).
"""

from __future__ import annotations

from numba import carray, cfunc, types

from . import newmark as nm
from .kernel_data import WORKSPACE_SIZES
from .solver import OUTPUT_NAMES, step_kernel

N_OUTPUTS = len(OUTPUT_NAMES)
WORK_FLOATS, WORK_INTS = WORKSPACE_SIZES
CTRL_SIZE = 7
_INFO = 3  # ctrl[3:7] is the solver's info array

_f64p = types.CPointer(types.float64)
_i64p = types.CPointer(types.int64)
SIGNATURE = types.int32(types.float64, _f64p, _f64p, _f64p, _f64p, types.int64, _i64p, types.int64, _f64p, _i64p,
                        _f64p)


@cfunc(SIGNATURE, cache=True, error_model="numpy")
def native_step(t1, inputs, state, out, fdata, n_fdata, idata, n_idata, fwork, iwork, ctrl):
    c = carray(ctrl, CTRL_SIZE)
    u = carray(inputs, 2)
    step_kernel(carray(state, nm.STATE_SIZE), u[0], u[1], t1, c[0], carray(fdata, n_fdata), carray(idata, n_idata),
                c[1], int(c[2]), c[_INFO:], carray(fwork, WORK_FLOATS), carray(iwork, WORK_INTS),
                carray(out, N_OUTPUTS))
    return int(c[_INFO])


#: The address the C layer calls.
ADDRESS = native_step.address
