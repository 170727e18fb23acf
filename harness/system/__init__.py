"""The gearbox in a system of FMUs (``python -m harness system``; ``systems/rig.ssp``), run by libcosim and by
fmpy.

Modules: ``job`` (the cases, the step study, the report; its public names are re-exported here, so
``harness.system.system_job`` is the job), ``archive`` (the SSP file: staleness, build), ``physics`` (what the
coupling should do: reflected inertia, closed-loop responses), ``cosim_masters`` (the two masters).

Layer: jobs (the system job). Uses: system (job).
"""

from .job import (
    DEFAULT_SSP,
    RECORD,
    ROTOR_INERTIA,
    TAUS,
    case_overrides,
    ensure_system,
    system_job,
    system_stale_reason,
)

__all__ = ["DEFAULT_SSP", "TAUS", "ROTOR_INERTIA", "RECORD", "system_stale_reason", "ensure_system", "system_job",
           "case_overrides"]
