"""The linear algebra of the integrator's Newton step (compiled, numba): the planets eliminated first
(Schur complement), then a dense Cholesky on the remaining core coordinates. Used by ``newmark.py``.
"""

from __future__ import annotations

import math

from ._jit import kernel


@kernel
def schur_solve(jac, b, leaves, core, x, s, bc):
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
    if not cholesky_solve(s, bc):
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
def cholesky_solve(a, b):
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
