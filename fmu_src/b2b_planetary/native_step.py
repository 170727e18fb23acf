"""The compiled co-simulation step as a C function (a numba ``cfunc``), for the FMU's native layer.

The FMU's C layer (``fmu_src/native/fmi2_native.c``) calls it on every fmi2DoStep without
entering Python. It is :func:`solver.step_kernel` behind a C signature; the arrays come from
:meth:`Solver.native_binding`. Imported only by the FMU (compiling it takes seconds, once).

C signature (all arrays owned by the Solver and the FMU slave)::

    int32 step(double t1, double *inputs /* motor_speed rad/s, arm_torque N·m */,
               double *state /* state_layout(n).size */, double *out /* outputs */,
               double *fdata, int64 n_fdata, int64 *idata, int64 n_idata,
               double *fwork, int64 *iwork /* workspace_sizes(n, meshes) */, double *ctrl /* CTRL_SIZE */)

The sizes (n coordinates, 4·N meshes: 12 and 12 on the paper's rig) are read off ``idata``, so one
compiled step serves any planet count.

``ctrl`` = [dt_max (s), tol, max_iter, then the solver's info: status, time (s), coordinate,
iterations]; the return value is the status (0 = OK, see ``newmark``: NEWTON_FAILED, NOT_FINITE).
"""

from __future__ import annotations

from numba import carray, cfunc, njit, types

from . import newmark as nm
from .kernel_data import data_sizes, workspace_sizes
from .sensors import n_outputs
from .solver import step_kernel

_state_size, _workspace_sizes, _n_outputs = (njit(f) for f in (nm.state_size, workspace_sizes, n_outputs))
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
    ints = carray(idata, n_idata)
    n, n_meshes = data_sizes(ints)
    n_work, _ = _workspace_sizes(n, n_meshes)
    step_kernel(carray(state, _state_size(n)), u[0], u[1], t1, c[0], carray(fdata, n_fdata), ints,
                c[1], int(c[2]), c[_INFO:], carray(fwork, n_work), carray(iwork, n_meshes),
                carray(out, _n_outputs(n_meshes)))
    return int(c[_INFO])


#: The address the C layer calls.
ADDRESS = native_step.address
