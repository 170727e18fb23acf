"""The integrator: implicit Newmark (average acceleration, gamma = 1/2, beta = 1/4) with Newton
iterations on the non-linear mesh forces, compiled (numba); ``newmark_reference.py`` is the
plain numpy reference that must agree with it.

Everything here is arrays in, arrays out. The solver state is one flat float64 array, for n
coordinates (n = 2·(3 + N), 12 on the paper's rig: the indices below are those)::

    [0] t (s)  [1] motor angle s (rad)  [2] motor speed (rad/s)  [3] arm torque (N·m)
    [4] motor angular acceleration over the last step (rad/s²)
    [5:17] u (m)  [17:29] du/dt (m/s)  [29:41] d²u/dt² (m/s²)   (motion relative to rigid·s)
    [41] arm torque (N·m) at which the damping matrix was taken (so a state is self-contained)

(in general u at [5:5+n], du/dt at [5+n:5+2n], d²u/dt² at [5+2n:5+3n], the damping torque at [5+3n]:
:func:`state_layout`). The kernels take n from the data, so one compilation serves every planet count.

Within one call of ``advance`` the inputs ramp linearly from the values in the state to the
targets, reached at ``t1`` (first-order hold); the interval is cut into equal internal steps
no longer than ``dt_max``, so any interval is covered exactly.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from ._jit import kernel
from .kernel_data import N, unpack_data_jit, workspace_views
from .mesh_errors import COEF_OFFSET, COEF_PITCH, COEF_RUNOUT, DOF_CARRIER, DOF_PITCH, DOF_RUNOUT, error_displacement
from .mesh_law import table_cell_affine, table_force, table_locate_cell
from .model import MOTOR_DOF
from .newmark_linalg import schur_solve

#: State layout (see the module docstring): scalars, then the blocks of n coordinates.
I_T, I_S, I_W, I_TQ, I_SDD = 0, 1, 2, 3, 4
I_U = 5


class StateLayout(NamedTuple):
    """Where the blocks of a state with n coordinates are: u, du/dt, d²u/dt² (slices), the damping torque."""

    u: slice
    v: slice
    a: slice
    damp: int
    size: int


def state_size(n: int) -> int:
    """Length of the state of a model with ``n`` coordinates."""
    return I_U + 3 * n + 1


def state_layout(n: int) -> StateLayout:
    """The layout of the state of a model with ``n`` coordinates."""
    return StateLayout(slice(I_U, I_U + n), slice(I_U + n, I_U + 2 * n), slice(I_U + 2 * n, I_U + 3 * n),
                       I_U + 3 * n, state_size(n))


#: The blocks of the paper's rig (n = 12): u at I_U, du/dt at I_V, d²u/dt² at I_A, then I_DAMP.
I_V = I_U + N
I_A = I_V + N
I_DAMP = I_A + N
STATE_SIZE = I_DAMP + 1
# status codes written to info[0]
OK, NEWTON_FAILED, NOT_FINITE = 0, 1, 2
#: A relative displacement beyond this (m) is a diverged state: teeth deflect by microns.
U_LIMIT = 1e-2


# ----------------------------------------------------------------------------------------------
# the meshes


@kernel
def _mesh_phases(u, s, data, ph_out):
    """Mesh phases (cycles) of the meshes from the gear angles at (u, s)."""
    for j in range(data.mesh_type.shape[0]):
        ph = data.phase_offsets[j]
        for q in range(2):
            i = data.phase_dofs[j, q]
            ph += data.phase_coefs[j, q] * (data.rigid[i] * s + u[i]) * data.inv_radii[i]
        ph_out[j] = ph


@kernel
def _mesh_deflection(u, data, j):
    """Deflection (m) of mesh ``j`` at u."""
    d = 0.0
    for q in range(3):
        d += data.mesh_coefs[j, q] * u[data.mesh_dofs[j, q]]
    return d


@kernel
def _mesh_errors(u, s, rigid, inv_radii, error_coefs, error_dofs, e_out):
    """Error displacements (m) of the meshes at (u, s) into ``e_out``. Takes the arrays it needs, not
    the data tuple: a call that is not inlined copies and reference-counts each array it takes (the
    whole tuple: ~10 µs, as much as the rest of an output step)."""
    for j in range(error_coefs.shape[0]):
        if error_coefs[j, COEF_RUNOUT] != 0.0 or error_coefs[j, COEF_PITCH] != 0.0:
            a, b, c = error_dofs[j, DOF_RUNOUT], error_dofs[j, DOF_PITCH], error_dofs[j, DOF_CARRIER]
            e_out[j] = error_displacement((rigid[a] * s + u[a]) * inv_radii[a], (rigid[b] * s + u[b]) * inv_radii[b],
                                          (rigid[c] * s + u[c]) * inv_radii[c], error_coefs[j])
        else:
            e_out[j] = error_coefs[j, COEF_OFFSET]


@kernel
def _mesh_state(u, s, data, f_out, k_out, d_out, ph_out, e_out):
    """Deflection (G·u, without the errors), phase, force, tangent stiffness and error displacement
    of the meshes at (u, s)."""
    _mesh_phases(u, s, data, ph_out)
    _mesh_errors(u, s, data.rigid, data.inv_radii, data.error_coefs, data.error_dofs, e_out)
    for j in range(data.mesh_type.shape[0]):
        d = _mesh_deflection(u, data, j)
        f, k = table_force(data.force_table, data.delta_max, data.mesh_type[j], ph_out[j], d + e_out[j])
        f_out[j] = f
        k_out[j] = k
        d_out[j] = d


# ----------------------------------------------------------------------------------------------
# one call: internal steps of Newmark + Newton


@kernel
def advance_kernel(state, w_target, tq_target, t1, dt_max, float_blob, int_blob, tol, max_iter, info, work_floats,
                   work_ints):
    """Advance ``state`` in place to ``t1``; info <- (status, time, coordinate, iterations).

    ``float_blob, int_blob``: the data of ``kernel_data.pack_data``; ``work_floats, work_ints``:
    scratch from ``kernel_data.make_workspace``.
    """
    data, _ = unpack_data_jit(float_blob, int_blob)
    advance(state, w_target, tq_target, t1, dt_max, data, tol, max_iter, info, workspace_views(work_floats, work_ints))


@kernel
def advance(state, w_target, tq_target, t1, dt_max, data, tol, max_iter, info, ws):
    """:func:`advance_kernel` on the unpacked data (``KernelData``) and scratch (``Workspace``),
    for the compiled drivers, which unpack once per run.

    Each internal step solves the Newmark equations for u(t+h). The table law is affine in the
    deflection inside one table cell, so the step is one linear solve per cell set: Newton
    linearises every mesh on the cell its deflection lies in and stops when the solution stays
    in the same cells (then it is exact), or when the update is below ``tol``. The mesh phases
    are taken at the predicted position of the step (the elastic part of a gear angle moves
    ~1e-7 mesh cycles within a step). The mass follows the arm torque (the hung weights):
    ``M = mass + mpt·T`` at the step's end torque, like the load ``fpt·T``; the ``dM/dt·du/dt``
    term of a varying inertia is left out (docs/model.md §2).
    """
    t0 = state[I_T]
    span = t1 - t0
    n_sub = int(math.ceil(span / dt_max - 1e-9))
    if n_sub < 1:
        n_sub = 1
    h = span / n_sub
    w0 = state[I_W]
    tq0 = state[I_TQ]
    wdot = (w_target - w0) / span
    tqdot = (tq_target - tq0) / span
    c0 = 4.0 / (h * h)
    c1 = 2.0 / h
    _assemble_linear_part(data, c0, c1, ws)
    turning = _errors_turn(data.error_coefs)
    # at the call's start: for good if no error turns, else replaced at each step
    n = data.mass.shape[0]
    _mesh_errors(state[I_U:I_U + n], state[I_S], data.rigid, data.inv_radii, data.error_coefs, data.error_dofs,
                 ws.mesh_error)
    iters = 0
    for step in range(n_sub):
        if step == n_sub - 1:
            t_new, w_new, tq_new = t1, w_target, tq_target
        else:
            t_new = t0 + (step + 1) * h
            w_new = w0 + wdot * (step + 1) * h
            tq_new = tq0 + tqdot * (step + 1) * h
        s_new = state[I_S] + 0.5 * h * (state[I_W] + w_new)
        _predict(state, data, tq_new, wdot, h, c0, c1, ws)
        _mesh_phases(ws.u, s_new, data, ws.phases)
        if turning:  # like the phases, at the predicted position
            _mesh_errors(ws.u, s_new, data.rigid, data.inv_radii, data.error_coefs, data.error_dofs, ws.mesh_error)
        for j in range(data.mesh_type.shape[0]):
            # the previous step's cells are the guess (within this call only: deterministic in the state)
            ws.cells[j] = table_locate_cell(_mesh_deflection(ws.u, data, j) + ws.mesh_error[j],
                                            ws.cells[j] if step > 0 else -1,
                                            data.delta_nodes, data.mesh_type[j], data.force_table.shape[2])
        converged, iters = _newton(data, tq_new, c0, tol, max_iter, ws, iters)
        if not converged:
            _report(info, NEWTON_FAILED, t_new, _largest_coordinate(ws.u), iters)
            return
        bad = _store_step(state, h, c0, c1, ws)
        if bad >= 0:
            _report(info, NOT_FINITE, t_new, bad, iters)
            return
        state[I_T] = t_new
        state[I_S] = s_new
        state[I_W] = w_new
        state[I_TQ] = tq_new
        state[I_SDD] = wdot
    _report(info, OK, state[I_T], -1, iters)


@kernel
def _report(info, status, time, coordinate, iterations):
    info[0] = status
    info[1] = time
    info[2] = coordinate
    info[3] = iterations


@kernel
def _errors_turn(error_coefs):
    """True if any mesh's error turns with the gears: only then do the steps evaluate them (no cost
    per step on a rig without run-out or pitch errors)."""
    for j in range(error_coefs.shape[0]):
        if error_coefs[j, COEF_RUNOUT] != 0.0 or error_coefs[j, COEF_PITCH] != 0.0:
            return True
    return False


@kernel
def _assemble_linear_part(data, c0, c1, ws):
    """``ws.linear`` <- c0·M + c1·C + K without the hung mass (fixed within a call), on the
    structural non-zeros; the rest of the Jacobian stays zero (only those entries are touched)."""
    jac, klin = ws.jacobian, ws.linear
    n = data.mass.shape[0]
    for i in range(n):
        for j in range(n):
            jac[i, j] = 0.0
    for q in range(data.nz_rows.shape[0]):
        i = data.nz_rows[q]
        j = data.nz_cols[q]
        klin[i, j] = c1 * data.damping[i, j] + data.stiffness[i, j]
        if i == j:
            klin[i, j] += c0 * data.mass[i]


@kernel
def _predict(state, data, tq_new, wdot, h, c0, c1, ws):
    """The step's start (``ws.u_prev``, ...), the predicted u(t+h) (``ws.u``) and the right-hand
    side without the mesh forces (``ws.rhs_fixed``).

    Newmark: (c0 M + c1 C + K) u + f_mesh(u) = F + M (c0 (un + h vn) + an) + C (c1 un + vn),
    M and F at tq_new (``ws.linear`` holds c0·mass; the hung mass's c0·mpt·tq_new joins the
    Jacobian in :func:`_assemble_step`).
    """
    u, un, vn, an, tmp, rhs0 = ws.u, ws.u_prev, ws.v_prev, ws.a_prev, ws.damped, ws.rhs_fixed
    n = data.mass.shape[0]
    for i in range(n):
        un[i] = state[I_U + i]
        vn[i] = state[I_U + n + i]
        an[i] = state[I_U + 2 * n + i]
        u[i] = un[i] + h * vn[i] + 0.5 * h * h * an[i]
        tmp[i] = c1 * un[i] + vn[i]
    u[MOTOR_DOF] = 0.0
    for i in range(n):
        m_i = data.mass[i] + data.mass_per_torque[i] * tq_new
        rhs0[i] = (data.force_per_torque[i] * tq_new - m_i * data.rigid[i] * wdot
                   + m_i * (c0 * (un[i] + h * vn[i]) + an[i]))
    for q in range(data.nz_rows.shape[0]):
        rhs0[data.nz_rows[q]] += data.damping[data.nz_rows[q], data.nz_cols[q]] * tmp[data.nz_cols[q]]


@kernel
def _newton(data, tq_new, c0, tol, max_iter, ws, iters):
    """Newton on the cells of the meshes from ``ws.cells``, ``ws.u``: (converged, iterations so far)."""
    for _ in range(max_iter):
        iters += 1
        _assemble_step(data, tq_new, c0, ws)
        ws.solution[MOTOR_DOF] = 0.0
        if not schur_solve(ws.jacobian, ws.rhs, data.leaves, data.core, ws.solution, ws.core_matrix, ws.core_rhs):
            return False, iters
        du_max, u_max = _take_solution(ws)
        if not (du_max == du_max and u_max < 1e300):
            return False, iters
        same = _relocate_cells(data, ws)
        if same or du_max <= tol * (u_max + 1e-15):
            return True, iters
    return False, iters


@kernel
def _assemble_step(data, tq_new, c0, ws):
    """The system linearised on the current cells: ``ws.jacobian``·u = ``ws.rhs``."""
    cm, km, jac, b = ws.force_offset, ws.tangent, ws.jacobian, ws.rhs
    n, n_meshes = data.mass.shape[0], data.mesh_type.shape[0]
    for j in range(n_meshes):
        # affine law f = cm + km·delta on the current cell (exact: bilinear table)
        if ws.cells[j] < 0:
            cm[j] = 0.0
            km[j] = 0.0
        else:
            cm[j], km[j] = table_cell_affine(data.force_table, data.slope_table, data.delta_nodes, data.mesh_type[j],
                                             ws.phases[j], ws.cells[j])
            if ws.mesh_error[j] != 0.0:  # f = cm + km·(delta + e): the error joins the offset
                cm[j] += km[j] * ws.mesh_error[j]
    for i in range(n):
        b[i] = ws.rhs_fixed[i]
    for q in range(data.nz_rows.shape[0]):
        jac[data.nz_rows[q], data.nz_cols[q]] = ws.linear[data.nz_rows[q], data.nz_cols[q]]
    for i in range(n):
        if data.mass_per_torque[i] != 0.0:
            jac[i, i] += c0 * data.mass_per_torque[i] * tq_new
    for j in range(n_meshes):
        for q in range(3):
            dq = data.mesh_dofs[j, q]
            cq = data.mesh_coefs[j, q]
            b[dq] -= cq * cm[j]
            for p in range(3):
                jac[dq, data.mesh_dofs[j, p]] += km[j] * cq * data.mesh_coefs[j, p]


@kernel
def _take_solution(ws):
    """``ws.u`` <- the solution; returns (largest change, largest |u|), NaN-propagating."""
    du_max = 0.0
    u_max = 0.0
    u = ws.u
    for i in range(u.shape[0]):
        du = abs(ws.solution[i] - u[i])
        if du > du_max or du != du:
            du_max = du
        u[i] = ws.solution[i]
        if abs(u[i]) > u_max:
            u_max = abs(u[i])
    return du_max, u_max


@kernel
def _relocate_cells(data, ws):
    """Move ``ws.cells`` to the cells of the deflections at ``ws.u``; True if none moved."""
    same = True
    for j in range(data.mesh_type.shape[0]):
        c_new = table_locate_cell(_mesh_deflection(ws.u, data, j) + ws.mesh_error[j], ws.cells[j], data.delta_nodes,
                                  data.mesh_type[j], data.force_table.shape[2])
        if c_new != ws.cells[j]:
            same = False
            ws.cells[j] = c_new
    return same


@kernel
def _largest_coordinate(u):
    """Index of the largest |u| (or of a NaN): where a failed Newton is reported."""
    worst = 0
    for i in range(u.shape[0]):
        if abs(u[i]) > abs(u[worst]) or u[i] != u[i]:
            worst = i
    return worst


@kernel
def _store_step(state, h, c0, c1, ws):
    """Newmark update of u, du/dt, d²u/dt² into ``state``; -1, or the first coordinate whose
    value is non-finite or beyond :data:`U_LIMIT` (the state is then partly written)."""
    u, un, vn, an = ws.u, ws.u_prev, ws.v_prev, ws.a_prev
    n = u.shape[0]
    for i in range(n):
        a_i = c0 * (u[i] - un[i] - h * vn[i]) - an[i]
        v_i = c1 * (u[i] - un[i]) - vn[i]
        if not (abs(u[i]) < U_LIMIT and math.isfinite(v_i) and math.isfinite(a_i)):
            return i
        state[I_U + i] = u[i]
        state[I_U + n + i] = v_i
        state[I_U + 2 * n + i] = a_i
    return -1
