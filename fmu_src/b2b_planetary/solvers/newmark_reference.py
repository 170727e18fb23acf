"""The numpy reference of the integrator (``newmark.py``): the same algorithm and contract,
vectorised, not compiled. It is the independent check on the compiled kernel
(tests/test_integrator.py) and the numpy backend of the Solver.

Layer: solvers (solvers and references). Uses: mesh, models, runtime."""

from __future__ import annotations

import math

import numpy as np

from ..mesh.mesh_errors import mesh_errors
from ..mesh.mesh_law import MeshTable, evaluate_table
from ..models.model import projection_matrix
from ..runtime.kernel_data import ST_MOTOR, KernelData
from ..runtime.newmark import (
    I_S,
    I_SDD,
    I_T,
    I_TQ,
    I_W,
    NEWTON_FAILED,
    NOT_FINITE,
    OK,
    U_LIMIT,
    base_size,
    state_layout,
)

__all__ = ["advance_numpy", "mesh_state_numpy"]


def _table(data: KernelData) -> MeshTable:
    return MeshTable(force=data.force_table, delta_max=data.delta_max, pitch_phase=(0.0, 0.0))


def _mesh_phases(u: np.ndarray, s: float, data: KernelData) -> np.ndarray:
    theta = (data.rigid * s + u) / data.radii
    return np.sum(data.phase_coefs * theta[data.phase_dofs], axis=1) + data.phase_offsets


def _mesh_errors(u: np.ndarray, s: float, data: KernelData) -> np.ndarray:
    return mesh_errors((data.rigid * s + u) * data.inv_radii, data.error_coefs, data.error_dofs)


def mesh_state_numpy(u: np.ndarray, s: float, data: KernelData):
    """(force N, stiffness N/m, deflection m, phase cycles) of the meshes at (u, s); the
    deflection is G·u, the force that of G·u + the manufacturing errors."""
    d = np.sum(data.mesh_coefs * u[data.mesh_dofs], axis=1)
    ph = _mesh_phases(u, s, data)
    f, k = evaluate_table(_table(data), data.mesh_type, ph, d + _mesh_errors(u, s, data))
    return f, k, d, ph


def _cells(d, mesh_type, delta_max, n_d):
    j0 = np.minimum(np.floor(np.sqrt(np.maximum(d, 0.0) / delta_max[mesh_type]) * (n_d - 1)), n_d - 2)
    return np.where(d > 0.0, j0, -1).astype(np.int64)


def _newton(data: KernelData, g, jac_fixed, rhs_fixed, u, ph, err, tol, max_iter):
    """Newton from ``u`` on the table cells, the mesh errors ``err`` (m) held: (u, converged, iterations)."""
    table, n_d = _table(data), data.force_table.shape[2]
    n = data.mass.size
    free = np.array([i for i in range(n) if i != data.structure[ST_MOTOR]])
    cell = _cells(g @ u + err, data.mesh_type, data.delta_max, n_d)
    for it in range(1, max_iter + 1):
        d_in = data.delta_max[data.mesh_type] * ((cell + 0.5) / (n_d - 1.0)) ** 2
        f, k = evaluate_table(table, data.mesh_type, ph, d_in)
        cm = np.where(cell >= 0, f - k * d_in + k * err, 0.0)
        km = np.where(cell >= 0, k, 0.0)
        jac = jac_fixed + g.T @ (km[:, None] * g)
        rhs = rhs_fixed - g.T @ cm
        u_new = np.zeros(n)
        u_new[free] = np.linalg.solve(jac[np.ix_(free, free)], rhs[free])
        du_max = np.max(np.abs(u_new - u))
        u = u_new
        if not np.all(np.isfinite(u)):
            return u, False, it
        new_cell = _cells(g @ u + err, data.mesh_type, data.delta_max, n_d)
        same = np.array_equal(new_cell, cell)
        cell = new_cell
        if same or du_max <= tol * (np.max(np.abs(u)) + 1e-15):
            return u, True, it
    return u, False, max_iter


def generalized_alpha(rho_inf: float) -> tuple[float, float, float, float]:
    """(am, af, beta, gamma) of Chung & Hulbert's generalized-alpha at spectral radius ``rho_inf`` (< 1)."""
    am, af = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0), rho_inf / (rho_inf + 1.0)
    return am, af, 0.25 * (1.0 - am + af) * (1.0 - am + af), 0.5 - am + af


def _coefficients(h: float, rho_inf: float) -> tuple:
    """(c0, c1, alpha parameters or None) of a step of h (s): Newmark's or generalized-alpha's (b2b_newmark.c)."""
    if rho_inf < 1.0:
        am, af, be, ga = generalized_alpha(rho_inf)
        return (1.0 - am) / (be * h * h * (1.0 - af)), ga / (be * h), (am, af, be, ga)
    return 4.0 / h**2, 2.0 / h, None


def _internal_step(st, h, t_new, w_new, tq_new, wdot, s_new, data, g, lay, tol, max_iter, rho_inf):
    """One internal step of the state array ``st`` (base layout) in place: (converged and finite, iterations,
    the failing coordinate)."""
    c0, c1, ga_params = _coefficients(h, rho_inf)
    klin = c1 * data.damping + data.stiffness + np.diag(c0 * data.mass)
    un, vn, an = st[lay.u].copy(), st[lay.v].copy(), st[lay.a].copy()
    m_new = data.mass + data.mass_per_torque * tq_new
    if ga_params is not None:  # the unknown is u_a = (1 - af) u(t + h) + af un, the balance at the alpha point
        am, af, be, ga = ga_params
        ka, kv, kva = (1.0 - am) * (0.5 / be - 1.0) - am, -((1.0 - af) * (1.0 - ga / be) + af), \
            -(1.0 - af) * h * (1.0 - 0.5 * ga / be)
        u = un + (1.0 - af) * (h * vn + 0.5 * h * h * an)
        s_at, tq_at = (1.0 - af) * s_new + af * st[I_S], (1.0 - af) * tq_new + af * st[I_TQ]
        rhs0 = (data.force_per_torque * tq_at - m_new * data.rigid * wdot
                + m_new * (c0 * (un + (1.0 - af) * h * vn) + ka * an)
                + data.damping @ (c1 * un + kv * vn + kva * an))
    else:
        u = un + h * vn + 0.5 * h * h * an
        s_at = s_new
        rhs0 = (data.force_per_torque * tq_new - m_new * data.rigid * wdot + m_new * (c0 * (un + h * vn) + an)
                + data.damping @ (c1 * un + vn))
    u[data.structure[ST_MOTOR]] = 0.0
    klin_step = klin + np.diag(c0 * data.mass_per_torque * tq_new)
    u, converged, it = _newton(data, g, klin_step, rhs0, u, _mesh_phases(u, s_at, data),
                               _mesh_errors(u, s_at, data), tol, max_iter)
    if ga_params is not None:
        am, af, be, ga = ga_params
        u = (u - af * un) / (1.0 - af)
        a = (u - un - h * vn) / (be * h * h) - (0.5 / be - 1.0) * an
        v = vn + h * ((1.0 - ga) * an + ga * a)
    else:
        a = c0 * (u - un - h * vn) - an
        v = c1 * (u - un) - vn
    ok = (np.abs(u) < U_LIMIT) & np.isfinite(v) & np.isfinite(a)
    if not converged or not ok.all():
        return False, it, int(np.argmax(~ok)) if not ok.all() else int(np.argmax(np.abs(u))), converged
    st[lay.u], st[lay.v], st[lay.a] = u, v, a
    st[I_T], st[I_S], st[I_W], st[I_TQ], st[I_SDD] = t_new, s_new, w_new, tq_new, wdot
    return True, it, -1, True


def _whole_steps(span: float, dt: float) -> int:
    """q >= 1 if span is q internal steps within 1e-9 of one (b2b_newmark.c whole_steps), else 0."""
    q = math.floor(span / dt + 0.5)
    return q if q >= 1 and abs(span / dt - q) <= 1e-9 else 0


def _fail(info, converged: bool, t: float, bad: int, iters: int) -> None:
    info[:] = (NEWTON_FAILED if not converged else NOT_FINITE, t, bad, iters)


def _advance_whole(state, w_target, tq_target, t1, q: int, step_args: tuple, info) -> None:
    """A whole number ``q`` of equal internal steps from a state on the grid to ``t1``."""
    t0 = state[I_T]
    span = t1 - t0
    iters = 0
    h = span / q
    w0, tq0 = state[I_W], state[I_TQ]
    wdot, tqdot = (w_target - w0) / span, (tq_target - tq0) / span
    for step in range(q):
        if step == q - 1:
            t_new, w_new, tq_new = t1, w_target, tq_target
        else:
            t_new = t0 + (step + 1) * h
            w_new, tq_new = w0 + wdot * (step + 1) * h, tq0 + tqdot * (step + 1) * h
        s_new = state[I_S] + 0.5 * h * (state[I_W] + w_new)
        ok, it, bad, converged = _internal_step(state, h, t_new, w_new, tq_new, wdot, s_new, *step_args)
        iters += it
        if not ok:
            _fail(info, converged, t_new, bad, iters)
            return
    info[:] = (OK, state[I_T], -1, iters)


def _advance_dense(state, w_target, tq_target, t1, dt_max, base: int, lay, step_args: tuple, info) -> None:
    """Any other step: the grid state (kept after the base state, its flag first) goes on over every grid point
    before ``t1``; a state off the grid interpolates between it and a provisional step beyond."""
    flag = base
    iters = 0
    grid = state[flag + 1:flag + 1 + base]
    if state[flag] == 0.0:
        grid[:] = state[:base]
    tg, tc = grid[I_T], state[I_T]
    vals = {"w": (grid[I_W], state[I_W], w_target), "tq": (grid[I_TQ], state[I_TQ], tq_target)}

    def hold(key, t):
        vg, vc, v1 = vals[key]
        if t >= t1:
            return v1
        if t <= tc:
            return vg + (vc - vg) * ((t - tg) / (tc - tg)) if tc > tg else vc
        return vc + (v1 - vc) * ((t - tc) / (t1 - tc))

    def integral(a, b):
        cuts = [a] + [k for k in (tc, t1) if a < k < b] + [b]
        return sum(0.5 * (y - x) * (hold("w", x) + hold("w", y)) for x, y in zip(cuts[:-1], cuts[1:], strict=True))

    span = t1 - tg
    q = _whole_steps(span, dt_max)
    h = span / q if q else dt_max
    n_full = q if q else int(math.floor(span / dt_max))
    for step in range(n_full):
        ta, tb = grid[I_T], t1 if q and step == n_full - 1 else tg + (step + 1) * h
        w_new, tq_new = hold("w", tb), hold("tq", tb)
        ok, it, bad, converged = _internal_step(grid, h, tb, w_new, tq_new, (w_new - grid[I_W]) / (tb - ta),
                                                grid[I_S] + integral(ta, tb), *step_args)
        iters += it
        if not ok:
            _fail(info, converged, tb, bad, iters)
            return
    if q:
        state[:base] = grid
        state[flag] = 0.0
        info[:] = (OK, t1, -1, iters)
        return
    nxt = grid.copy()
    ta = grid[I_T]
    ok, it, bad, converged = _internal_step(nxt, h, ta + dt_max, w_target, tq_target, (w_target - grid[I_W]) / dt_max,
                                            grid[I_S] + integral(ta, ta + dt_max), *step_args)
    iters += it
    if not ok:
        _fail(info, converged, ta + dt_max, bad, iters)
        return
    theta = (t1 - ta) / dt_max
    blocks = slice(lay.u.start, lay.a.stop)
    state[blocks] = grid[blocks] + theta * (nxt[blocks] - grid[blocks])
    state[I_S] = grid[I_S] + integral(ta, t1)
    state[I_SDD] = (w_target - state[I_W]) / (t1 - tc) if t1 > tc else grid[I_SDD]
    state[I_T], state[I_W], state[I_TQ] = t1, w_target, tq_target
    state[flag] = 1.0
    info[:] = (OK, t1, -1, iters)


def advance_numpy(state, w_target, tq_target, t1, dt_max, data: KernelData, tol, max_iter, info,
                  rho_inf: float = 1.0) -> None:
    """Reference implementation of the C run time's b2b_advance (same algorithm and contract): equal steps for
    a whole number of internal steps from a state on the grid, dense output otherwise (docs/runtime.md,
    "Communication steps"); ``rho_inf`` < 1: generalized-alpha (b2b_newmark.c, predict). The "mean" output
    filter is the C run time's only."""
    g = projection_matrix(data.mesh_dofs, data.mesh_coefs, data.mass.size)
    n = data.mass.size
    lay = state_layout(n)
    base = base_size(n)  # the grid flag, then the grid state (b2b_model.h)
    t0 = state[I_T]
    span = t1 - t0
    if span == 0.0:
        info[:] = (OK, t0, -1, 0)
        return
    q = _whole_steps(span, dt_max)
    step_args = (data, g, lay, tol, max_iter, rho_inf)
    if state[base] == 0.0 and q:
        _advance_whole(state, w_target, tq_target, t1, q, step_args, info)
    else:
        _advance_dense(state, w_target, tq_target, t1, dt_max, base, lay, step_args, info)
