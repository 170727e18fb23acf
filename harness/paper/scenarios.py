"""The paper's scenarios: the bundled scenario files by name (:func:`paper_scenarios`) and the stationary
loads' scenario names (:data:`STATIONARY`).

The paper job (:mod:`harness.paper.job`, which re-exports both) runs them through the FMU and the results page
(:func:`harness.paper.results_page.library_results_data`) through the model library; both take them from here,
so the page does not import the job that writes it.

Layer: jobs (the paper job). Uses: base (scenario), paper (values).
"""

from __future__ import annotations

from ..scenario import Scenario, bundled_scenarios, load_scenario
from . import values as pv

__all__ = ["STATIONARY", "paper_scenarios"]

#: The stationary scenarios by arm torque (N·m): Fig. 11's loads.
STATIONARY = {load: f"stationary-{load:.0f}" for load in pv.LOADS_NM}


def paper_scenarios() -> dict[str, Scenario]:
    """The bundled scenarios, by name (input ranges are checked against the FMU's, once, when they run)."""
    return {name: load_scenario(p, limits=None) for name, p in bundled_scenarios().items()}
