"""The integrator: implicit Newmark (average acceleration, gamma = 1/2, beta = 1/4) with Newton
iterations on the non-linear mesh forces — compiled (numba) and as a plain numpy reference that
must agree with it.

Everything here is arrays in, arrays out. The solver state is one flat float64 array::

    [0] t (s)  [1] motor angle s (rad)  [2] motor speed (rad/s)  [3] arm torque (N·m)
    [4] motor angular acceleration over the last step (rad/s²)
    [5:17] u (m)  [17:29] du/dt (m/s)  [29:41] d²u/dt² (m/s²)   (motion relative to rigid·s)
    [41] arm torque (N·m) at which the damping matrix was taken (so a state is self-contained)

Within one call of ``advance`` the inputs ramp linearly from the values in the state to the
targets, reached at ``t1`` (first-order hold); the interval is cut into equal internal steps
no longer than ``dt_max``, so any interval is covered exactly.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._jit import kernel
from .mesh_law import table_cell_affine, table_force, table_locate_cell

STATE_SIZE = 42
I_T, I_S, I_W, I_TQ, I_SDD, I_U, I_V, I_A, I_DAMP = 0, 1, 2, 3, 4, 5, 17, 29, 41
N = 12
MOTOR = 2
#: Coordinates left after the planets are eliminated and the motor's is removed.
CORE_SIZE = 5
# status codes written to info[0]
OK, NEWTON_FAILED, NOT_FINITE = 0, 1, 2
#: A relative displacement beyond this (m) is a diverged state: teeth deflect by microns.
U_LIMIT = 1e-2


# ----------------------------------------------------------------------------------------------
# compiled kernel


# The kernels take their data as two flat arrays (floats, ints): numba dispatches a call with a
# tuple of ~20 arrays in ~2 us, with two arrays in ~0.3 us, and the FMU calls once per step.
_N_FLOAT, _N_INT, _HEADER = 16, 7, 3


def pack_data(data: tuple, sensor: tuple) -> tuple[np.ndarray, np.ndarray]:
    """Flatten the kernel data tuple and the sensor tuple into (float blob, int blob)."""
    (mass, damp, stiff, mesh_dofs, mesh_coefs, mesh_type, phase_dofs, phase_coefs, phase_offsets,
     radii, rigid, fpt, mpt, force_tbl, delta_max, slope_tbl, dnode, leaves, core, inv_radii, nz_rows, nz_cols) = data
    angle, width, m_eff, n_pl, rb_ring, psi = sensor
    sensor_f = np.concatenate([[angle, width, m_eff, n_pl, rb_ring], np.ravel(psi)])
    floats = [mass, damp, stiff, mesh_coefs, phase_coefs, phase_offsets, radii, rigid, fpt, mpt, force_tbl, delta_max,
              slope_tbl, dnode, inv_radii, sensor_f]
    ints = [mesh_dofs, mesh_type, phase_dofs, leaves, core, nz_rows, nz_cols]
    f_off = np.concatenate([[0], np.cumsum([np.size(a) for a in floats])])
    i_sizes = [np.size(a) for a in ints]
    head = _HEADER + _N_FLOAT + 1 + _N_INT + 1
    i_off = head + np.concatenate([[0], np.cumsum(i_sizes)])
    ib = np.concatenate([[force_tbl.shape[1], force_tbl.shape[2], nz_rows.size], f_off, i_off,
                         *[np.ravel(a) for a in ints]]).astype(np.int64)
    fb = np.concatenate([np.ravel(a) for a in floats]).astype(np.float64)
    return fb, ib


def _unpack(fb, ib):
    """Views of the data tuple and the sensor tuple inside the blobs (inverse of pack_data)."""
    n_phi, n_d = ib[0], ib[1]
    fo = ib[_HEADER:_HEADER + _N_FLOAT + 1]
    io = ib[_HEADER + _N_FLOAT + 1:_HEADER + _N_FLOAT + 1 + _N_INT + 1]
    data = (fb[fo[0]:fo[1]], fb[fo[1]:fo[2]].reshape((N, N)), fb[fo[2]:fo[3]].reshape((N, N)),
            ib[io[0]:io[1]].reshape((12, 3)), fb[fo[3]:fo[4]].reshape((12, 3)), ib[io[1]:io[2]],
            ib[io[2]:io[3]].reshape((12, 2)), fb[fo[4]:fo[5]].reshape((12, 2)), fb[fo[5]:fo[6]],
            fb[fo[6]:fo[7]], fb[fo[7]:fo[8]], fb[fo[8]:fo[9]], fb[fo[9]:fo[10]],
            fb[fo[10]:fo[11]].reshape((2, n_phi, n_d)), fb[fo[11]:fo[12]],
            fb[fo[12]:fo[13]].reshape((2, n_phi, n_d - 1)), fb[fo[13]:fo[14]].reshape((2, n_d)),
            ib[io[3]:io[4]], ib[io[4]:io[5]], fb[fo[14]:fo[15]], ib[io[5]:io[6]], ib[io[6]:io[7]])
    sf = fb[fo[15]:fo[16]]
    sensor = (sf[0], sf[1], sf[2], sf[3], sf[4], sf[5:11].reshape((2, 3)))
    return data, sensor


unpack_data = _unpack  # the numpy reference uses the same views
_unpack_jit = njit(cache=True)(_unpack)

_WS_FLOAT = 2 * N * N + CORE_SIZE * CORE_SIZE + 16 * N
#: Sizes of the (float, int) scratch arrays of :func:`make_workspace`.
WORKSPACE_SIZES = (_WS_FLOAT, 12)


def make_workspace() -> tuple[np.ndarray, np.ndarray]:
    """Scratch arrays of the kernels (allocated once per solver: no allocation per step)."""
    return np.empty(WORKSPACE_SIZES[0]), np.empty(WORKSPACE_SIZES[1], dtype=np.int64)


@njit(cache=True)
def _ws_unpack(wf, wi):
    a = N * N
    c = CORE_SIZE * CORE_SIZE
    return (wf[0:a].reshape((N, N)), wf[a:2 * a].reshape((N, N)), wf[2 * a:2 * a + c].reshape((CORE_SIZE, CORE_SIZE)),
            wf[2 * a + c:2 * a + c + 16 * N].reshape((16, N)), wi)


@kernel
def _schur_solve(jac, b, leaves, core, x, s, bc):
    """Solve jac·x = b on leaves + core, eliminating first the ``leaves`` (mutually uncoupled
    coordinates: the planets) and then a dense Cholesky on the ``core``; False if not SPD.
    ``s`` (nc, nc) and ``bc`` (nc,) are scratch."""
    nc = core.shape[0]
    for i in range(nc):
        bc[i] = b[core[i]]
        for j in range(nc):
            s[i, j] = jac[core[i], core[j]]
    for p in leaves:
        inv = 1.0 / jac[p, p]
        bp = b[p] * inv
        for i in range(nc):
            cip = jac[core[i], p]
            if cip != 0.0:
                bc[i] -= cip * bp
                f = cip * inv
                for j in range(nc):
                    s[i, j] -= f * jac[p, core[j]]
    if not _cholesky_solve(s, bc):
        return False
    for i in range(nc):
        x[core[i]] = bc[i]
    for p in leaves:
        acc = b[p]
        for j in range(nc):
            acc -= jac[p, core[j]] * bc[j]
        x[p] = acc / jac[p, p]
    return True


@kernel
def _cholesky_solve(a, b):
    """Solve a·x = b in place for symmetric positive definite ``a`` (overwritten); x in b."""
    n = a.shape[0]
    for j in range(n):
        d = a[j, j]
        for k in range(j):
            d -= a[j, k] * a[j, k]
        if d <= 0.0:
            return False
        d = math.sqrt(d)
        a[j, j] = d
        for i in range(j + 1, n):
            s = a[i, j]
            for k in range(j):
                s -= a[i, k] * a[j, k]
            a[i, j] = s / d
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= a[i, k] * b[k]
        b[i] = s / a[i, i]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for k in range(i + 1, n):
            s -= a[k, i] * b[k]
        b[i] = s / a[i, i]
    return True


@kernel
def _mesh_phases(u, s, data, ph_out):
    """Mesh phases (cycles) of the 12 meshes from the gear angles at (u, s)."""
    (mass, damp, stiff, mesh_dofs, mesh_coefs, mesh_type, phase_dofs, phase_coefs, phase_offsets,
     radii, rigid, fpt, mpt, force_tbl, delta_max, slope_tbl, dnode, leaves, core, inv_radii, nz_rows, nz_cols) = data
    for j in range(12):
        ph = phase_offsets[j]
        for q in range(2):
            i = phase_dofs[j, q]
            ph += phase_coefs[j, q] * (rigid[i] * s + u[i]) * inv_radii[i]
        ph_out[j] = ph


@kernel
def _mesh_state(u, s, data, f_out, k_out, d_out, ph_out):
    """Deflection, phase, force and tangent stiffness of the 12 meshes at (u, s)."""
    (mass, damp, stiff, mesh_dofs, mesh_coefs, mesh_type, phase_dofs, phase_coefs, phase_offsets,
     radii, rigid, fpt, mpt, force_tbl, delta_max, slope_tbl, dnode, leaves, core, inv_radii, nz_rows, nz_cols) = data
    _mesh_phases(u, s, data, ph_out)
    for j in range(12):
        d = 0.0
        for q in range(3):
            d += mesh_coefs[j, q] * u[mesh_dofs[j, q]]
        f, k = table_force(force_tbl, delta_max, mesh_type[j], ph_out[j], d)
        f_out[j] = f
        k_out[j] = k
        d_out[j] = d


@kernel
def advance_kernel(state, w_target, tq_target, t1, dt_max, fb, ib, tol, max_iter, info, wf, wi):
    """Advance ``state`` in place to ``t1``; info <- (status, time, coordinate, iterations).

    ``fb, ib``: the data blobs of :func:`pack_data`; ``wf, wi``: scratch from :func:`make_workspace`.
    """
    data, _ = _unpack_jit(fb, ib)
    advance(state, w_target, tq_target, t1, dt_max, data, tol, max_iter, info, _ws_unpack(wf, wi))


@kernel
def advance(state, w_target, tq_target, t1, dt_max, data, tol, max_iter, info, ws):
    """:func:`advance_kernel` on the unpacked data and scratch (for the compiled drivers, which
    unpack once per run: building the views costs ~1 us).

    Each internal step solves the Newmark equations for u(t+h). The table law is affine in the
    deflection inside one table cell, so the step is one linear solve per cell set: Newton
    linearises every mesh on the cell its deflection lies in and stops when the solution stays
    in the same cells (then it is exact), or when the update is below ``tol``. The mesh phases
    are taken at the predicted position of the step (the elastic part of a gear angle moves
    ~1e-7 mesh cycles within a step). The mass follows the arm torque (the hung weights):
    ``M = mass + mpt·T`` at the step's end torque, like the load ``fpt·T``; the ``dM/dt·du/dt``
    term of a varying inertia is left out (docs/model.md §2).
    """
    (mass, damp, stiff, mesh_dofs, mesh_coefs, mesh_type, phase_dofs, phase_coefs, phase_offsets,
     radii, rigid, fpt, mpt, force_tbl, delta_max, slope_tbl, dnode, leaves, core, inv_radii, nz_rows, nz_cols) = data
    n_d = force_tbl.shape[2]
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
    klin, jac, s_core, vecs, cell = ws
    u, un, vn, an, rhs0, b, xsol, tmp, pm, cm, km, b_core = (
        vecs[0], vecs[1], vecs[2], vecs[3], vecs[4], vecs[5], vecs[6], vecs[7], vecs[8], vecs[9], vecs[10], vecs[11])
    # only the structural non-zeros (nz_rows, nz_cols: the pattern of M, C, K and the meshes) are
    # touched per step; the rest of jac stays zero
    for i in range(N):
        for j in range(N):
            jac[i, j] = 0.0
    for q in range(nz_rows.shape[0]):
        i = nz_rows[q]
        j = nz_cols[q]
        klin[i, j] = c1 * damp[i, j] + stiff[i, j]
        if i == j:
            klin[i, j] += c0 * mass[i]
    iters = 0
    for step in range(n_sub):
        if step == n_sub - 1:
            t_new, w_new, tq_new = t1, w_target, tq_target
        else:
            t_new = t0 + (step + 1) * h
            w_new = w0 + wdot * (step + 1) * h
            tq_new = tq0 + tqdot * (step + 1) * h
        s_new = state[I_S] + 0.5 * h * (state[I_W] + w_new)
        for i in range(N):
            un[i] = state[I_U + i]
            vn[i] = state[I_V + i]
            an[i] = state[I_A + i]
            u[i] = un[i] + h * vn[i] + 0.5 * h * h * an[i]
            tmp[i] = c1 * un[i] + vn[i]
        u[MOTOR] = 0.0
        # Newmark: (c0 M + c1 C + K) u + f_mesh(u) = F + M (c0 (un + h vn) + an) + C (c1 un + vn),
        # M and F at tq_new (klin holds c0·mass; the hung mass's c0·mpt·tq_new joins jac below)
        for i in range(N):
            m_i = mass[i] + mpt[i] * tq_new
            rhs0[i] = fpt[i] * tq_new - m_i * rigid[i] * wdot + m_i * (c0 * (un[i] + h * vn[i]) + an[i])
        for q in range(nz_rows.shape[0]):
            rhs0[nz_rows[q]] += damp[nz_rows[q], nz_cols[q]] * tmp[nz_cols[q]]
        _mesh_phases(u, s_new, data, pm)
        for j in range(12):
            d = 0.0
            for q in range(3):
                d += mesh_coefs[j, q] * u[mesh_dofs[j, q]]
            # the previous step's cells are the guess (within this call only: deterministic in the state)
            cell[j] = table_locate_cell(d, cell[j] if step > 0 else -1, dnode, mesh_type[j], n_d)
        converged = False
        for _ in range(max_iter):
            iters += 1
            for j in range(12):
                # affine law f = cm + km·delta on the current cell (exact: bilinear table)
                if cell[j] < 0:
                    cm[j] = 0.0
                    km[j] = 0.0
                else:
                    cm[j], km[j] = table_cell_affine(force_tbl, slope_tbl, dnode, mesh_type[j], pm[j], cell[j])
            for i in range(N):
                b[i] = rhs0[i]
            for q in range(nz_rows.shape[0]):
                jac[nz_rows[q], nz_cols[q]] = klin[nz_rows[q], nz_cols[q]]
            for i in range(N):
                if mpt[i] != 0.0:
                    jac[i, i] += c0 * mpt[i] * tq_new
            for j in range(12):
                for q in range(3):
                    dq = mesh_dofs[j, q]
                    cq = mesh_coefs[j, q]
                    b[dq] -= cq * cm[j]
                    for p in range(3):
                        jac[dq, mesh_dofs[j, p]] += km[j] * cq * mesh_coefs[j, p]
            xsol[MOTOR] = 0.0
            if not _schur_solve(jac, b, leaves, core, xsol, s_core, b_core):
                break
            du_max = 0.0
            u_max = 0.0
            for i in range(N):
                du = abs(xsol[i] - u[i])
                if du > du_max or du != du:
                    du_max = du
                u[i] = xsol[i]
                if abs(u[i]) > u_max:
                    u_max = abs(u[i])
            if not (du_max == du_max and u_max < 1e300):
                break
            same = True
            for j in range(12):
                d = 0.0
                for q in range(3):
                    d += mesh_coefs[j, q] * u[mesh_dofs[j, q]]
                c_new = table_locate_cell(d, cell[j], dnode, mesh_type[j], n_d)
                if c_new != cell[j]:
                    same = False
                    cell[j] = c_new
            if same or du_max <= tol * (u_max + 1e-15):
                converged = True
                break
        if not converged:
            worst = 0
            for i in range(N):
                if abs(u[i]) > abs(u[worst]) or u[i] != u[i]:
                    worst = i
            info[0] = NEWTON_FAILED
            info[1] = t_new
            info[2] = worst
            info[3] = iters
            return
        for i in range(N):
            a_i = c0 * (u[i] - un[i] - h * vn[i]) - an[i]
            v_i = c1 * (u[i] - un[i]) - vn[i]
            if not (abs(u[i]) < U_LIMIT and math.isfinite(v_i) and math.isfinite(a_i)):
                info[0] = NOT_FINITE
                info[1] = t_new
                info[2] = i
                info[3] = iters
                return
            state[I_U + i] = u[i]
            state[I_V + i] = v_i
            state[I_A + i] = a_i
        state[I_T] = t_new
        state[I_S] = s_new
        state[I_W] = w_new
        state[I_TQ] = tq_new
        state[I_SDD] = wdot
    info[0] = OK
    info[1] = state[I_T]
    info[2] = -1
    info[3] = iters


# ----------------------------------------------------------------------------------------------
# numpy reference (same algorithm, vectorised, no compilation): the check on the kernel


def mesh_state_numpy(u, s, data):
    """(force, stiffness, deflection, phase) of the 12 meshes; numpy."""
    from .mesh_law import MeshTable, evaluate_table

    (mass, damp, stiff, mesh_dofs, mesh_coefs, mesh_type, phase_dofs, phase_coefs, phase_offsets,
     radii, rigid, fpt, mpt, force_tbl, delta_max, slope_tbl, dnode, leaves, core, inv_radii, nz_rows, nz_cols) = data
    d = np.sum(mesh_coefs * u[mesh_dofs], axis=1)
    theta = (rigid * s + u) / radii
    ph = np.sum(phase_coefs * theta[phase_dofs], axis=1) + phase_offsets
    table = MeshTable(force=force_tbl, delta_max=delta_max, pitch_phase=(0.0, 0.0))
    f, k = evaluate_table(table, mesh_type, ph, d)
    return f, k, d, ph


def _cells_numpy(d, mesh_type, delta_max, n_d):
    j0 = np.minimum(np.floor(np.sqrt(np.maximum(d, 0.0) / delta_max[mesh_type]) * (n_d - 1)), n_d - 2)
    return np.where(d > 0.0, j0, -1).astype(np.int64)


def advance_numpy(state, w_target, tq_target, t1, dt_max, data, tol, max_iter, info):
    """Reference implementation of :func:`advance_kernel` (same algorithm and contract)."""
    from .mesh_law import MeshTable, evaluate_table

    (mass, damp, stiff, mesh_dofs, mesh_coefs, mesh_type, phase_dofs, phase_coefs, phase_offsets,
     radii, rigid, fpt, mpt, force_tbl, delta_max, slope_tbl, dnode, leaves, core, inv_radii, nz_rows, nz_cols) = data
    table = MeshTable(force=force_tbl, delta_max=delta_max, pitch_phase=(0.0, 0.0))
    n_d = force_tbl.shape[2]
    g = np.zeros((12, N))
    np.add.at(g, (np.repeat(np.arange(12), 3), mesh_dofs.ravel()), mesh_coefs.ravel())
    free = np.array([i for i in range(N) if i != MOTOR])
    t0 = state[I_T]
    span = t1 - t0
    n_sub = max(1, int(math.ceil(span / dt_max - 1e-9)))
    h = span / n_sub
    w0, tq0 = state[I_W], state[I_TQ]
    wdot, tqdot = (w_target - w0) / span, (tq_target - tq0) / span
    c0, c1 = 4.0 / h**2, 2.0 / h
    klin = c1 * damp + stiff + np.diag(c0 * mass)
    iters = 0
    for step in range(n_sub):
        if step == n_sub - 1:
            t_new, w_new, tq_new = t1, w_target, tq_target
        else:
            t_new = t0 + (step + 1) * h
            w_new, tq_new = w0 + wdot * (step + 1) * h, tq0 + tqdot * (step + 1) * h
        s_new = state[I_S] + 0.5 * h * (state[I_W] + w_new)
        un, vn, an = state[I_U:I_U + N].copy(), state[I_V:I_V + N].copy(), state[I_A:I_A + N].copy()
        u = un + h * vn + 0.5 * h * h * an
        u[MOTOR] = 0.0
        m_new = mass + mpt * tq_new
        rhs0 = (fpt * tq_new - m_new * rigid * wdot + m_new * (c0 * (un + h * vn) + an)
                + damp @ (c1 * un + vn))
        klin_step = klin + np.diag(c0 * mpt * tq_new)
        theta = (rigid * s_new + u) / radii
        ph = np.sum(phase_coefs * theta[phase_dofs], axis=1) + phase_offsets
        cell = _cells_numpy(g @ u, mesh_type, delta_max, n_d)
        converged = False
        for _ in range(max_iter):
            iters += 1
            d_in = delta_max[mesh_type] * ((cell + 0.5) / (n_d - 1.0)) ** 2
            f, k = evaluate_table(table, mesh_type, ph, d_in)
            cm = np.where(cell >= 0, f - k * d_in, 0.0)
            km = np.where(cell >= 0, k, 0.0)
            jac = klin_step + g.T @ (km[:, None] * g)
            rhs = rhs0 - g.T @ cm
            u_new = np.zeros(N)
            u_new[free] = np.linalg.solve(jac[np.ix_(free, free)], rhs[free])
            du_max = np.max(np.abs(u_new - u))
            u = u_new
            if not np.all(np.isfinite(u)):
                break
            new_cell = _cells_numpy(g @ u, mesh_type, delta_max, n_d)
            same = np.array_equal(new_cell, cell)
            cell = new_cell
            if same or du_max <= tol * (np.max(np.abs(u)) + 1e-15):
                converged = True
                break
        a = c0 * (u - un - h * vn) - an
        v = c1 * (u - un) - vn
        if not converged or not (np.all(np.abs(u) < U_LIMIT) and np.all(np.isfinite(a)) and np.all(np.isfinite(v))):
            bad = ~((np.abs(u) < U_LIMIT) & np.isfinite(v) & np.isfinite(a))
            info[:] = (NEWTON_FAILED if not converged else NOT_FINITE, t_new,
                       int(np.argmax(bad)) if bad.any() else int(np.argmax(np.abs(u))), iters)
            return
        state[I_U:I_U + N], state[I_V:I_V + N], state[I_A:I_A + N] = u, v, a
        state[I_T], state[I_S], state[I_W], state[I_TQ], state[I_SDD] = t_new, s_new, w_new, tq_new, wdot
    info[:] = (OK, state[I_T], -1, iters)
