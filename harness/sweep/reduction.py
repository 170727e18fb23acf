"""How a sweep point's run is reduced to its summary row: the mesh harmonics kept, the carrier orders around
them, the version of the reduction, and the identity of all that which goes into a point's config hash
(:attr:`harness.sweep.spec.SweepPoint.config`), so that a row reduced differently is stale.

:func:`harness.sweep.point.summarize_point` reduces with these; the sweep file's points
(:mod:`harness.sweep.spec`) only hash them, so both read them here and neither imports the other for them.

Layer: jobs (the sweep job). Uses: base (signal); b2b_planetary (public API).
"""

from __future__ import annotations

from .. import signal as sig

__all__ = ["HARMONICS", "ORDER_HALF_WIDTH", "SUMMARY_VERSION", "teeth", "order_range", "reduction_id"]

#: Mesh harmonics the summary keeps (k·fm), and the carrier orders kept around them (±, as the sideband finder).
HARMONICS = (1, 2, 3)
ORDER_HALF_WIDTH = sig.NEAR_HALF_WIDTH_ORDERS
#: Bump when :func:`harness.sweep.point.summarize_point` computes a column differently: stored rows then become
#: stale.
SUMMARY_VERSION = 2


def teeth() -> tuple[int, int]:
    """(Z_r, N) of the gearbox, from b2b_planetary (the one source of the summary's orders)."""
    from b2b_planetary import DEFAULT_RIG

    return DEFAULT_RIG.teeth_ring, DEFAULT_RIG.n_planets


def order_range() -> tuple[int, int]:
    """(first, last) carrier order of a row's ``order_amp``: 1·Z_r − 12 to 3·Z_r + 12."""
    z_r, _ = teeth()
    return HARMONICS[0] * z_r - ORDER_HALF_WIDTH, HARMONICS[-1] * z_r + ORDER_HALF_WIDTH


def reduction_id() -> list:
    """What decides how a run is reduced to its row (goes into the point's config hash)."""
    return [SUMMARY_VERSION, list(order_range()), list(HARMONICS), ORDER_HALF_WIDTH, list(teeth())]
