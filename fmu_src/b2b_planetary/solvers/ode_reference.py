"""The same equations of motion as a first-order ODE for scipy's ``solve_ivp``: a second route to
check (and benchmark) the Newmark solver of the C run time. Constant motor speed; a constant or linearly
ramped arm torque (with the hung mass following it).

What it is independent of, and what not: the time stepping (LSODA's, not Newmark's), the static
equilibrium (numpy's ``Solver.static_equilibrium_numpy``, not the C run time's) and the damping matrix
(numpy's ``Solver.damping_matrix``) are its own. It shares the rest with the kernel: the model arrays
(M, K_struct, the projection G, the load vector, from ``build_model``), the mesh law (the same table,
evaluated by ``newmark_reference.mesh_state_numpy`` on the solver's data) and the excitation (the mesh
phases and the manufacturing errors in that data). An error in those is in both routes and cannot show.

Layer: solvers (solvers and references). Uses: solvers."""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from .newmark_reference import mesh_state_numpy
from .solver import Solver

__all__ = ["solve_reference"]


def solve_reference(solver: Solver, motor_speed: float, arm_torque: float, t_eval: np.ndarray,
                    method: str = "LSODA", rtol: float = 1e-9, atol: float = 1e-15,
                    torque_rate: float = 0.0) -> np.ndarray:
    """Relative displacements u(t) (len(t_eval), coordinates) in m, from the static equilibrium at t = 0.

    ``M(T) u'' + C u' + K u + G^T f(G u, phase(t, u)) = F(T)`` on the free coordinates (11 on the
    paper's rig), with the analytic Jacobian (the mesh tangent stiffness) for implicit methods; the arm torque is
    ``T(t) = arm_torque + torque_rate·t`` (N·m, N·m/s), M(T) holds the hung mass (no dM/dt term,
    like the Newmark solver), C stays that of the initial torque.
    """
    # numpy's statics and damping (not the C run time's); the model arrays, mesh law and excitation are shared
    state = solver.initial_state(motor_speed, arm_torque)
    state[solver.layout.u] = solver.static_equilibrium_numpy(arm_torque)
    data = solver._data()
    m = solver.model
    free = np.array(m.free_dofs)
    nf = free.size
    g = m.projection
    damp = solver.damping_matrix(arm_torque)[np.ix_(free, free)]
    stiff = m.k_struct[np.ix_(free, free)]
    gf = g[:, free]
    n = len(m.radii)
    u_full = np.zeros(n)

    def mesh(t: float, y: np.ndarray):
        u_full[free] = y[:nf]
        f, k, _, _ = mesh_state_numpy(u_full, motor_speed * t, data)
        return f, k

    def load(t: float) -> tuple[np.ndarray, np.ndarray]:
        torque = arm_torque + torque_rate * t
        return 1.0 / m.mass_at(torque)[free], (m.force_per_torque * torque)[free]

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        f, _ = mesh(t, y)
        u, v = y[:nf], y[nf:]
        minv, force = load(t)
        acc = minv * (force - damp @ v - stiff @ u - gf.T @ f)
        return np.concatenate([v, acc])

    def jac(t: float, y: np.ndarray) -> np.ndarray:
        _, k = mesh(t, y)
        minv, _ = load(t)
        kt = stiff + gf.T @ (k[:, None] * gf)
        out = np.zeros((2 * nf, 2 * nf))
        out[:nf, nf:] = np.eye(nf)
        out[nf:, :nf] = -minv[:, None] * kt
        out[nf:, nf:] = -minv[:, None] * damp
        return out

    y0 = np.concatenate([state[solver.layout.u][free], np.zeros(nf)])
    kwargs = {"jac": jac} if method in ("LSODA", "Radau", "BDF") else {}
    sol = solve_ivp(rhs, (0.0, float(t_eval[-1])), y0, method=method, t_eval=t_eval, rtol=rtol, atol=atol,
                    **kwargs)
    if not sol.success:
        raise RuntimeError(f"solve_ivp failed: {sol.message}")
    u = np.zeros((t_eval.size, n))
    u[:, free] = sol.y[:nf].T
    return u
