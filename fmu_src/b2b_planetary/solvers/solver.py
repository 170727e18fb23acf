"""The solver: static equilibrium, ``advance`` over any interval, outputs, ``simulate``.

The FMU calls :meth:`Solver.advance` once per communication step; :func:`simulate` applies the
same input semantics as a co-simulation master (inputs sampled at the start of each output step,
reached at its end), so the library and the FMU agree on the same grid.

Layer: solvers (solvers and references). Uses: rig, geometry, mesh, models, runtime, solvers.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from ..geometry.kinematics import arm_torque_at_mesh_load
from ..mesh.mesh_law import RING_PLANET, SUN_PLANET, MeshLaw
from ..mesh.mesh_tables import default_mesh_law
from ..models.model import DAMPING_REFERENCE_TORQUE, Model, build_model
from ..rig.parameters import DEFAULT_RIG, ISO6336_TORQUE_LIMIT, Rig, SensorParams
from ..runtime import kernel_data as kd
from ..runtime import newmark as nm
from . import interface
from .newmark_reference import advance_numpy, mesh_state_numpy
from .sensors import OUTPUT_NAMES, OUTPUT_UNITS, output_blocks, output_names, output_units, outputs_numpy
from .solver_inputs import (
    DEFAULT_DT,
    INPUT_NAMES,
    MOTOR_SPEED_RANGE,
    check_number,
    check_samples,
    check_state,
    sample_input,
)

#: The C run time's refusal of a step (b2b_model.h: B2B_BAD_INPUT) and its bound on internal steps per call.
B2B_BAD_INPUT = 4
MAX_INTERNAL_STEPS = 10_000_000

__all__ = ["Solver", "SolverError", "simulate", "solver_for", "OUTPUT_NAMES", "OUTPUT_UNITS", "DEFAULT_DT",
           "default_mesh_law"]

class SolverError(RuntimeError):
    """The integration failed: ``time`` (s) and ``coordinate`` (name) say where."""

    def __init__(self, message: str, time: float, coordinate: str) -> None:
        super().__init__(message)
        self.time = time
        self.coordinate = coordinate


class Solver:
    """The back-to-back model, ready to integrate.

    ``rig``: the rig (default the paper's); ``mesh_law``: default :func:`default_mesh_law`;
    ``dt``: the longest internal step (s); ``backend``: "c" (the C run time the FMU runs,
    fmu_src/runtime/) or "numpy" (the independent reference); ``rho_inf``: the integrator's spectral
    radius at infinite frequency in [0, 1] (1: Newmark's average acceleration, the default; below 1:
    generalized-alpha, numerical dissipation of the high modes); ``output_filter``: "sample" (outputs at
    the communication points) or "mean" (every acceleration output averaged over the last communication
    step; the C backend only). The FMU's parameters of the same names.
    """

    def __init__(self, rig: Rig | None = None, mesh_law: MeshLaw | None = None, dt: float = DEFAULT_DT,
                 backend: str = "c", tol: float = 1e-10, max_iter: int = 30, rho_inf: float = 1.0,
                 output_filter: str = "sample") -> None:
        self.rig = DEFAULT_RIG if rig is None else rig
        if not isinstance(self.rig, Rig):
            raise ValueError(f"rig must be a b2b_planetary.Rig, got {type(self.rig).__name__}")
        self.mesh_law = default_mesh_law(self.rig) if mesh_law is None else mesh_law
        if not isinstance(self.mesh_law, MeshLaw):
            raise ValueError(f"mesh_law must be a MeshLaw, got {type(self.mesh_law).__name__}")
        self.dt = check_number("dt", dt, 1e-8, 1e-3, "s")
        #: The integrator's spectral radius at infinite frequency (1: Newmark, < 1: generalized-alpha).
        self.rho_inf = check_number("rho_inf", rho_inf, 0.0, 1.0, "")
        if output_filter not in ("sample", "mean"):
            raise ValueError(f"output_filter must be 'sample' or 'mean', got {output_filter!r}")
        #: "sample" (outputs at the communication points) or "mean" (accelerations averaged over each step).
        self.output_filter = output_filter
        if backend == "numpy" and output_filter != "sample":
            raise ValueError("output_filter 'mean' needs backend 'c' (the numpy reference samples its outputs)")
        if backend not in ("c", "numpy"):
            raise ValueError(f"backend must be 'c' or 'numpy', got {backend!r}")
        self.backend = backend
        self.tol, self.max_iter = float(tol), int(max_iter)
        self.model: Model = build_model(self.rig, self.mesh_law)
        m = self.model
        table = self.mesh_law.table
        f_cap = min(float(np.min(table.force[t, :, -1])) for t in (SUN_PLANET, RING_PLANET))
        self.arm_torque_range = (0.0, math.floor(arm_torque_at_mesh_load(f_cap, m.n_planets, m.mesh_radius)))
        self.motor_speed_range = MOTOR_SPEED_RANGE
        #: The load torque (N·m) above which ISO 6336 predicts pitting (paper, Table 1: 1100 N·m of arm torque,
        #: i.e. a mesh force): a stage's output torque of the same mesh force.
        self.iso_limit = ISO6336_TORQUE_LIMIT * m.mesh_radius / m.geometry.rb_ring
        #: The two inputs' names: the rig's (motor_speed, arm_torque) or a single stage's (input_speed,
        #: output_torque); the Solver's arguments keep the rig's names for both.
        self.input_names = INPUT_NAMES[self.rig.layout]
        #: The outputs (names, units; the per-mesh column blocks of ``run``) and the state's layout
        #: for this rig's planet count.
        self.output_names = output_names(m.n_planets, m.kind, rig_layout := self.rig.layout)
        self.output_units = output_units(m.n_planets, m.kind, rig_layout)
        self._output_blocks = output_blocks(m.n_planets, rig_layout)
        self.coordinate_names = m.coordinate_names
        self.layout = nm.state_layout(len(m.radii))
        sensor = kd.SensorData(angle=float(self.rig.sensor.angle), window_width=float(self.rig.sensor.window_width),
                               effective_mass=float(self.rig.sensor.effective_mass), n_planets=float(m.n_planets),
                               rb_ring=float(m.mesh_radius), planet_angles=np.ascontiguousarray(m.planet_angles),
                               radius=float(self.rig.gears.rim_radius_ring))
        self._float_blob, self._int_blob = kd.pack_data(self._build_kernel_data(), sensor)
        # views into the blobs: the numpy backend and the statics read them, _use_damping_of writes them
        self._data_views, self._sensor = kd.unpack_data(self._float_blob, self._int_blob)
        self._damping = self._data_views.damping
        self._damping_torque: float | None = None
        self._runtime = None  # the C run time's instance (built on first use: runtime_model)
        self._info = np.zeros(4)
        self._out = np.zeros(len(self.output_names))
        self._backup = np.zeros(self.layout.size)

    # -- set-up ---------------------------------------------------------------------------
    def damping_matrix(self, arm_torque: float) -> np.ndarray:
        """Rayleigh C = alpha·M + beta·K_mean (N·s/m), K_mean at the mean mesh stiffness and M with the
        hung mass, both under ``arm_torque`` (N·m), plus the meshes' viscous damping when the rig has a
        ``mesh_damping_ratio`` (``Model.mesh_damping_matrix``). The solver keeps C of the initial arm torque
        for a whole run (``state[I_DAMP]``), also when the torque and with it M vary. The numpy reference of
        the C run time's (b2b_statics.c)."""
        m = self.model
        k_mean = m.damping_mesh_stiffness(self.mesh_law, arm_torque)
        c = (self.rig.rayleigh_mass * np.diag(m.mass_at(arm_torque))
             + self.rig.rayleigh_stiffness * m.stiffness_matrix(k_mean))
        if self.rig.mesh_damping_ratio > 0.0:
            c = c + m.mesh_damping_matrix(k_mean, arm_torque, self.rig.mesh_damping_ratio)
        if m.support_damping is not None:  # lateral-torsional: the bearings' and pins' dashpots
            c = c + m.support_damping
        return c

    def _data(self) -> kd.KernelData:
        return self._data_views

    def _use_damping_of(self, state: np.ndarray) -> None:
        """Make the damping matrix the one the state was started with (state[I_DAMP], N·m)."""
        tq = float(state[self.layout.damp])
        if self._damping_torque != tq:
            self._damping[:] = self.damping_matrix(tq)
            self._damping_torque = tq

    def _build_kernel_data(self) -> kd.KernelData:
        """The arrays the kernels take, built once (the damping is set per run: zero here)."""
        m = self.model
        t = self.mesh_law.table
        nodes = t.delta_grid
        slope = np.ascontiguousarray(np.diff(t.force, axis=2) / np.diff(nodes, axis=1)[:, None, :])
        g = m.projection
        n = len(m.radii)
        c_support = np.zeros((n, n)) if m.support_damping is None else m.support_damping
        coupling = np.abs(g.T) @ np.abs(g) + np.abs(m.k_struct) + np.abs(c_support)
        if m.leaf_blocks is None:  # torsional: each planet one coordinate
            blocks = np.array([[i] for i, name in enumerate(m.coordinate_names) if "planet" in name], dtype=np.int64)
        else:
            blocks = m.leaf_blocks
        block_of = np.full(n, -1)
        for b, rows in enumerate(blocks):
            block_of[rows] = b
        leaves = blocks.ravel()
        across = coupling[np.ix_(leaves, leaves)] * (block_of[leaves][:, None] != block_of[leaves][None, :])
        if np.any(across):
            raise AssertionError("the planets' blocks must be mutually uncoupled for the Schur solve")
        core = [i for i in m.free_dofs if block_of[i] < 0]
        nz_rows, nz_cols = np.nonzero(coupling + np.eye(n))
        error_coefs, error_dofs = m.error_tables()
        rings = np.zeros((2, 2), dtype=np.int64) if m.ring_translation is None else m.ring_translation
        test_ring = rings[-1]  # a single stage's one ring twice
        lt = m.kind == "lateral-torsional"
        structure = np.array([m.mesh_dofs.shape[1], blocks.shape[1], int(lt), int(lt and self.rig.sensor_window),
                              test_ring[0], test_ring[1], rings[0, 0], rings[0, 1], len(m.sets), m.motor_dof,
                              m.load_dof], dtype=np.int64)
        return kd.KernelData(
            mass=m.mass, damping=np.zeros((n, n)), stiffness=m.k_struct, mesh_dofs=m.mesh_dofs,
            mesh_coefs=m.mesh_coefs, mesh_type=m.mesh_type, phase_dofs=m.phase_dofs, phase_coefs=m.phase_coefs,
            phase_offsets=m.phase_offsets, radii=m.radii, rigid=m.rigid, force_per_torque=m.force_per_torque,
            mass_per_torque=m.mass_per_torque, force_table=t.force, delta_max=t.delta_max, slope_table=slope,
            delta_nodes=np.ascontiguousarray(nodes), leaves=leaves,
            core=np.array(core, dtype=np.int64), inv_radii=1.0 / m.radii, nz_rows=nz_rows, nz_cols=nz_cols,
            error_coefs=error_coefs, error_dofs=error_dofs, support_damping=np.ascontiguousarray(c_support),
            structure=structure)

    def check_inputs(self, motor_speed: float, arm_torque: float) -> tuple[float, float]:
        """Validated (motor_speed rad/s, arm_torque N·m); ValueError names the input and its range."""
        w = check_number(self.input_names[0], motor_speed, *self.motor_speed_range, "rad/s")
        tq = check_number(self.input_names[1], arm_torque, *self.arm_torque_range, "N.m")
        return w, tq

    @property
    def runtime_model(self):
        """The C run time's instance of this model (``runtime.binding.RuntimeModel``), with this solver's
        parameters; its data image is :meth:`runtime_image`."""
        if self._runtime is None:
            from ..runtime.binding import RuntimeModel
            from ..runtime.runtime_data import PARAMETER_ORDER

            rt = RuntimeModel(self.runtime_image())
            values = {"internal_step": self.dt, "rayleigh_stiffness": self.rig.rayleigh_stiffness,
                      "rayleigh_mass": self.rig.rayleigh_mass, "sensor_angle": self.rig.sensor.angle,
                      "sensor_window_width": self.rig.sensor.window_width,
                      "sensor_effective_mass": self.rig.sensor.effective_mass, "arm_length": self.rig.arm_length,
                      "hung_mass": 1.0 if self.rig.hung_mass else 0.0, "rho_inf": self.rho_inf,
                      "output_filter": 1.0 if self.output_filter == "mean" else 0.0}
            rt.set_params([values[k] for k in PARAMETER_ORDER], self.tol, self.max_iter)
            self._runtime = rt
        return self._runtime

    def runtime_image(self, guid: str = "library", model_identifier: str = "BackToBackPlanetary") -> bytes:
        """The C run time's data image of this model (the FMU's ``resources/b2b_model.bin``)."""
        from ..runtime.runtime_data import image

        return image(self._data_views, self._sensor, interface.variables(self), self.coordinate_names,
                     interface.RANGE_REASONS, guid=guid, model_identifier=model_identifier,
                     mesh_damping_ratio=self.rig.mesh_damping_ratio, iso_limit=self.iso_limit)

    def static_equilibrium(self, arm_torque: float, motor_angle: float = 0.0) -> np.ndarray:
        """Relative displacement u (m, one per coordinate) in static equilibrium under ``arm_torque`` (N·m).

        Newton on ``K·u + G^T f(G·u + e, phase) = F`` with the motor coordinate held; the mesh phases
        and the manufacturing errors ``e`` are those of the rig turned by ``motor_angle`` (rad). The C
        run time's statics (b2b_statics.c), or with the numpy backend :meth:`static_equilibrium_numpy`.
        """
        if self.backend == "numpy":
            return self.static_equilibrium_numpy(arm_torque, motor_angle)
        rt = self.runtime_model
        status, u = rt.static_equilibrium(float(arm_torque), float(motor_angle))
        if status != nm.OK:
            coord = int(rt.info.coordinate)
            raise SolverError(f"static equilibrium at arm_torque = {arm_torque} N.m did not converge", 0.0,
                              self.coordinate_names[coord] if 0 <= coord < len(self.coordinate_names) else "?")
        return u

    def static_equilibrium_numpy(self, arm_torque: float, motor_angle: float = 0.0) -> np.ndarray:
        """:meth:`static_equilibrium` in numpy (LAPACK solves): the independent check of the C statics."""
        m = self.model
        free = np.array(m.free_dofs)
        force = m.force_per_torque * arm_torque
        u = np.zeros(len(m.radii))
        if arm_torque == 0.0 and not (self.rig.errors_reaction.any or self.rig.errors_test.any):
            return u  # unloaded ideal teeth: every mesh just touching
        g = m.projection
        data = self._data()
        # the first guess's stiffness: at 0 N·m (only with errors) a Hertzian contact has none, take the floor's
        k_mean = m.mean_mesh_stiffness(self.mesh_law, arm_torque if arm_torque > 0.0 else DAMPING_REFERENCE_TORQUE)
        kk = m.stiffness_matrix(k_mean)
        u[free] = np.linalg.solve(kk[np.ix_(free, free)], force[free])
        for _ in range(100):
            f, k, _, _ = mesh_state_numpy(u, motor_angle, data)
            r = m.k_struct @ u + g.T @ f - force
            jac = m.k_struct + g.T @ (np.maximum(k, 1e3)[:, None] * g)
            du = np.linalg.solve(jac[np.ix_(free, free)], -r[free])
            u[free] += du
            if np.max(np.abs(du)) <= 1e-13 * (np.max(np.abs(u)) + 1e-15):
                return u
        raise SolverError(f"static equilibrium at arm_torque = {arm_torque} N.m did not converge", 0.0,
                          self.coordinate_names[free[int(np.argmax(np.abs(du)))]])

    def initial_state(self, motor_speed: float, arm_torque: float) -> np.ndarray:
        """State at t = 0: static equilibrium under ``arm_torque``, turning at ``motor_speed``."""
        w, tq = self.check_inputs(motor_speed, arm_torque)
        if self.backend == "c":
            status, state = self.runtime_model.initial_state(w, tq)
            if status != nm.OK:
                self.static_equilibrium(tq)  # raises the SolverError that names the coordinate
            return state
        state = np.zeros(self.layout.size)
        state[nm.I_W] = w
        state[nm.I_TQ] = tq
        state[self.layout.damp] = tq
        self._use_damping_of(state)
        state[self.layout.u] = self.static_equilibrium(tq)
        return state

    def check_state(self, state: np.ndarray) -> np.ndarray:
        """``state`` as a valid state array, or ValueError (size, finiteness, ranges)."""
        return check_state(state, self.layout, self.motor_speed_range, self.arm_torque_range, self.model.motor_dof,
                           self.input_names)

    # -- stepping -------------------------------------------------------------------------
    def advance(self, state: np.ndarray, inputs: tuple[float, float], t0: float, t1: float) -> np.ndarray:
        """New state at ``t1`` from ``state`` at ``t0``; ``inputs`` = (motor_speed rad/s,
        arm_torque N·m) are reached at ``t1`` by a linear ramp from the state's inputs."""
        w, tq = self.check_inputs(*inputs)
        if not (math.isfinite(t0) and math.isfinite(t1) and t1 > t0):
            raise ValueError(f"communication step must be > 0 s: t0 = {t0!r}, t1 = {t1!r}")
        if abs(state[nm.I_T] - t0) > 1e-9 * max(1.0, abs(t0)):
            raise ValueError(f"t0 = {t0!r} s does not match the state's time {state[nm.I_T]!r} s")
        new = np.array(state, dtype=float)
        new[nm.I_T] = t0
        if self.backend == "c":
            rt = self.runtime_model
            rt.advance(new, w, tq, float(t1))
            self._raise_on(rt.info_array())
            return new
        self._use_damping_of(new)
        info = self._info
        advance_numpy(new, w, tq, float(t1), self.dt, self._data(), self.tol, self.max_iter, info, self.rho_inf)
        self._raise_on(info)
        return new

    def step(self, state: np.ndarray, motor_speed: float, arm_torque: float, t1: float, out: np.ndarray) -> None:
        """The fast path of :meth:`advance` + :meth:`output_array`, for a co-simulation step.

        Advances ``state`` (a valid state, e.g. from :meth:`initial_state`; float64, contiguous) to
        ``t1`` in place and writes the outputs into ``out``. On any error the state is left as it was
        (ValueError for bad inputs or step, SolverError when the step fails).
        """
        lo, hi = self.motor_speed_range
        if not lo <= motor_speed <= hi:  # also False for NaN
            self.check_inputs(motor_speed, arm_torque)
        lo, hi = self.arm_torque_range
        if not lo <= arm_torque <= hi:
            self.check_inputs(motor_speed, arm_torque)
        t0 = state[nm.I_T]
        if not t1 > t0 or not math.isfinite(t1):
            raise ValueError(f"communication step must be > 0 s: t0 = {t0!r}, t1 = {t1!r}")
        if self.backend != "c":
            state[:] = self.advance(state, (motor_speed, arm_torque), t0, t1)
            self.output_array(state, out)
            return
        rt = self.runtime_model
        if rt.step(state, float(motor_speed), float(arm_torque), float(t1), out) != nm.OK:
            self._raise_on(rt.info_array())

    def failure(self, info: np.ndarray) -> SolverError | None:
        """The error a solver ``info`` array stands for (None when it says OK)."""
        code = int(info[0])
        if code == nm.OK:
            return None
        names = self.coordinate_names
        coord = names[int(info[2])] if 0 <= int(info[2]) < len(names) else "?"
        if code == nm.NEWTON_FAILED:
            what = "Newton iterations did not converge"
        else:
            what = f"state diverged (non-finite, or a relative displacement beyond {nm.U_LIMIT:g} m)"
        return SolverError(f"{what} at t = {info[1]:.9g} s, coordinate {coord}", float(info[1]), coord)

    def _raise_on(self, info: np.ndarray) -> None:
        if int(info[0]) == B2B_BAD_INPUT:
            raise ValueError(f"the step from t = {info[1]!r} s needs more than {MAX_INTERNAL_STEPS} internal steps "
                             f"of dt = {self.dt!r} s, or its span is not finite and > 0")
        error = self.failure(info)
        if error is not None:
            raise error

    def outputs(self, state: np.ndarray) -> dict[str, float]:
        """Scalar outputs of ``state`` (names: :attr:`output_names`; units: :attr:`output_units`)."""
        self.output_array(state, self._out)
        return dict(zip(self.output_names, self._out.tolist(), strict=True))

    def output_array(self, state: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Outputs of ``state`` into ``out`` (ordered as :attr:`output_names`); the fast path."""
        if self.backend == "c":
            self.runtime_model.outputs(np.ascontiguousarray(state, dtype=float), out)
        else:
            outputs_numpy(state, self._data(), self._sensor, out)
        return out

    def run(self, t_grid: np.ndarray, motor_speed: np.ndarray, arm_torque: np.ndarray) -> dict[str, np.ndarray]:
        """Integrate over ``t_grid`` (s, from 0) with inputs sampled on it (rad/s, N·m)."""
        t_grid = np.ascontiguousarray(t_grid, dtype=float)
        w = np.ascontiguousarray(np.broadcast_to(motor_speed, t_grid.shape), dtype=float)
        tq = np.ascontiguousarray(np.broadcast_to(arm_torque, t_grid.shape), dtype=float)
        check_samples(t_grid, {self.input_names[0]: (w, self.motor_speed_range, "rad/s"),
                               self.input_names[1]: (tq, self.arm_torque_range, "N.m")})
        state = self.initial_state(w[0], tq[0])
        out = np.zeros((t_grid.size, len(self.output_names)))
        info = np.zeros(4)
        if self.backend == "c":
            rt = self.runtime_model
            done = rt.run(state, w, tq, t_grid, out) - 1
            info = rt.info_array()
        else:
            data = self._data()
            outputs_numpy(state, data, self._sensor, out[0])
            done = t_grid.size - 1
            for k in range(t_grid.size - 1):
                advance_numpy(state, w[k], tq[k], t_grid[k + 1], self.dt, data, self.tol, self.max_iter, info,
                              self.rho_inf)
                if info[0] != nm.OK:
                    done = k
                    break
                outputs_numpy(state, data, self._sensor, out[k + 1])
        if done != t_grid.size - 1:
            self._raise_on(info)
        result = {"time": t_grid}
        for i, name in enumerate(self.output_names):
            result[name] = out[:, i]
        result[self.input_names[0]], result[self.input_names[1]] = w, tq
        for key, block in self._output_blocks.items():
            result[key] = out[:, block]
        return result


def solver_for(parameters: dict[str, float], mesh_law, rig: Rig = DEFAULT_RIG) -> Solver:
    """The solver the FMU parameters ``parameters`` (name -> value) stand for, on ``mesh_law``."""
    sensor = SensorParams(angle=parameters["sensor_angle"], window_width=parameters["sensor_window_width"],
                          effective_mass=parameters["sensor_effective_mass"])
    rig = replace(rig, rayleigh_stiffness=parameters["rayleigh_stiffness"], rayleigh_mass=parameters["rayleigh_mass"],
                  sensor=sensor, arm_length=parameters["arm_length"], hung_mass=parameters["hung_mass"] == 1.0)
    filters = {v: k for k, v in interface.OUTPUT_FILTERS.items()}
    return Solver(rig=rig, mesh_law=mesh_law, dt=parameters["internal_step"],
                  rho_inf=parameters.get("rho_inf", 1.0), output_filter=filters[parameters.get("output_filter", 0.0)])


def simulate(t_end: float, motor_speed: float | Callable[[float], float],
             arm_torque: float | Callable[[float], float], output_step: float, **options) -> dict:
    """Simulate the rig from t = 0 to ``t_end`` (s) and return outputs every ``output_step`` (s).

    ``motor_speed`` (rad/s) and ``arm_torque`` (N·m): numbers or callables of time, sampled at the
    start of each output step like a co-simulation master sets FMU inputs (each value is reached
    at the end of its step). Options: ``rig``, ``mesh_law``, ``dt`` (internal step, s),
    ``backend``, or a prepared ``solver``. Returns arrays under ``"time"`` and every name of
    ``solver.output_names``, plus ``"motor_speed"``, ``"arm_torque"`` (the samples) and the (n, 4·N)
    arrays ``"mesh_force"``, ``"mesh_stiffness"``, ``"transmission_error"`` (columns: the model's
    mesh names, MESH_NAMES for the paper's rig).
    """
    t_end = check_number("t_end", t_end, 0.0, 1e6, "s")
    output_step = check_number("output_step", output_step, 1e-7, max(t_end, 1e-7), "s")
    if t_end <= 0.0:
        raise ValueError(f"t_end must be > 0 s, got {t_end!r}")
    solver = options.pop("solver", None)
    if solver is None:
        solver = Solver(**options)
    elif options:
        raise ValueError(f"give either solver or its options, not both: {sorted(options)}")
    n = int(round(t_end / output_step))
    t_grid = np.arange(n + 1) * output_step
    if abs(t_grid[-1] - t_end) > 1e-9 * t_end:  # a last, shorter step ends exactly on t_end
        t_grid = np.append(t_grid[t_grid < t_end], t_end)
    return solver.run(t_grid, sample_input("motor_speed", motor_speed, t_grid),
                      sample_input("arm_torque", arm_torque, t_grid))

