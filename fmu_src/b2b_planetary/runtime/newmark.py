"""The integrator's state layout and status codes. The integrator itself, implicit Newmark (average
acceleration, gamma = 1/2, beta = 1/4) with Newton iterations on the non-linear mesh forces, is the C
run time's ``fmu_src/runtime/model/b2b_newmark.c`` (the FMU's and the library's one implementation);
``newmark_reference.py`` is the plain numpy reference that must agree with it.

The solver state is one flat float64 array, for n coordinates (n = 2·(3 + N), 12 on the paper's rig:
the indices below are those)::

    [0] t (s)  [1] motor angle s (rad)  [2] motor speed (rad/s)  [3] arm torque (N·m)
    [4] motor angular acceleration over the last step (rad/s²)
    [5:17] u (m)  [17:29] du/dt (m/s)  [29:41] d²u/dt² (m/s²)   (motion relative to rigid·s)
    [41] arm torque (N·m) at which the damping matrix was taken (so a state is self-contained)

(in general u at [5:5+n], du/dt at [5+n:5+2n], d²u/dt² at [5+2n:5+3n], the damping torque at [5+3n]:
:func:`state_layout`).

Within one call of ``advance`` the inputs ramp linearly from the values in the state to the
targets, reached at ``t1`` (first-order hold); an interval that is a whole number of internal steps is
cut into equal ones, any other is served on the run time's own grid by dense output (docs/runtime.md,
"Communication steps": the state then carries its grid state after the base block, :func:`state_size`).

Layer: runtime (the C run time from Python). Uses: runtime.
"""

from __future__ import annotations

from typing import NamedTuple

from .kernel_data import N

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


#: The acceleration outputs the "mean" output filter keeps at most (b2b_model.h, B2B_MAX_ACCEL_OUTPUTS).
MAX_ACCEL_OUTPUTS = 6


def base_size(n: int) -> int:
    """Length of the base block (the state at the communication time) of a model with ``n`` coordinates."""
    return I_U + 3 * n + 1


def state_size(n: int) -> int:
    """Length of the state of a model with ``n`` coordinates: the base block, the grid flag, the grid
    state (dense output) and the output filter's block (b2b_model.h)."""
    return 2 * base_size(n) + 2 + 2 * MAX_ACCEL_OUTPUTS


def state_layout(n: int) -> StateLayout:
    """The layout of the state of a model with ``n`` coordinates."""
    return StateLayout(slice(I_U, I_U + n), slice(I_U + n, I_U + 2 * n), slice(I_U + 2 * n, I_U + 3 * n),
                       I_U + 3 * n, state_size(n))


#: The blocks of the paper's rig (n = 12): u at I_U, du/dt at I_V, d²u/dt² at I_A, then I_DAMP.
I_V = I_U + N
I_A = I_V + N
I_DAMP = I_A + N
#: The grid flag (1: the communication time is between two grid points) and the grid state's start.
I_GRID_FLAG = I_DAMP + 1
I_GRID = I_GRID_FLAG + 1
STATE_SIZE = state_size(N)
# status codes written to info[0] (b2b_model.h: B2B_OK, ...)
OK, NEWTON_FAILED, NOT_FINITE = 0, 1, 2
#: A relative displacement beyond this (m) is a diverged state: teeth deflect by microns.
U_LIMIT = 1e-2
