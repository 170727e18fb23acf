"""FMU state of the gearbox slave (``backtoback_fmu.BackToBackPlanetary``): fmi2Get/SetFMUstate and their
serialization, as a mixin of the slave (it reads and restores the slave's buffers, phase and latched error).

Part of the gearbox slave, which runs this file by path (``runpy.run_path``), never importing it by name:
FMUs of other builds in the same process never share it.
"""

from __future__ import annotations

from typing import Any

import numpy as np


class FmuStateHooks:
    """pythonfmu's FMU-state hooks for the gearbox slave: a state is a dict of the slave's variables, phase,
    latched error and solver state array, tagged with the model package's digest (a state of another build
    is refused)."""

    def _get_fmu_state(self) -> dict:
        try:
            return {
                "digest": self._digest,
                "phase": self._phase,
                "error": self._error,
                "warned": set(self._warned),
                "start_time": self._start_time,
                "real": self._real.tolist(),
                "init_inputs": tuple(self._init_inputs),
                "state": None if self._state is None else self._state.copy(),
            }
        except Exception as exc:
            self._log_error(f"fmi2GetFMUstate failed: {type(exc).__name__}: {exc}")
            return {"corrupt": True}

    def _set_fmu_state(self, state: Any) -> None:
        try:
            if isinstance(state, self._lib.runtime.fmu_state.Corrupt):
                self._fail(f"fmi2SetFMUstate: {state.reason}")
                return
            if not isinstance(state, dict) or "real" not in state or "corrupt" in state:
                self._fail(f"fmi2SetFMUstate: not a state of this FMU ({type(state).__name__})")
                return
            if state["digest"] != self._digest:
                self._fail(
                    "fmi2SetFMUstate: the state was saved by a different build of the model "
                    f"(package {state['digest'][:12]}, this FMU {self._digest[:12]})"
                )
                return
            real = [float(v) for v in state["real"]]
            if len(real) != len(self._real):
                self._fail(f"fmi2SetFMUstate: the state holds {len(real)} variables, this FMU {len(self._real)}")
                return
            arr = state["state"]
            self._real[:] = real
            solver = self._ensure_solver()
            if arr is not None:
                # (the state array carries the arm torque its damping matrix was taken at)
                arr = solver.check_state(np.array(arr, dtype=float)).copy()
            self._state = arr
            self._init_inputs = tuple(state["init_inputs"])
            self._phase, self._start_time = state["phase"], float(state["start_time"])
            self._error, self._warned = state["error"], set(state["warned"])
        except Exception as exc:
            self._fail(f"fmi2SetFMUstate: the state is not valid for this FMU: {type(exc).__name__}: {exc}")

    def _fmu_state_to_bytes(self, state: Any) -> bytes:
        try:
            return self._lib.runtime.fmu_state.to_bytes(state)
        except Exception:
            return b""  # deserialises to a corrupt state, reported when it is set

    def _fmu_state_from_bytes(self, state: bytes) -> Any:
        try:
            return self._lib.runtime.fmu_state.from_bytes(state)
        except Exception as exc:
            return self._lib.runtime.fmu_state.Corrupt(
                f"serialized FMU state cannot be decoded: {type(exc).__name__}: {exc}")
