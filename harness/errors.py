"""The harness's one-line failure (bad input has its own, :class:`harness.scenario.ScenarioError`).

Layer: base (what the jobs share). Uses: nothing of the project.
"""

from __future__ import annotations

__all__ = ["HarnessError"]


class HarnessError(RuntimeError):
    """A failure to report in one line (no traceback): missing builder, failed run, bad FMU."""
