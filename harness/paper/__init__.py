"""The paper job (``python -m harness paper``): the studies of Hammami et al. run through the FMU, the
paper's figures redrawn, the report against the paper's numbers and the documentation's results page.

Modules: ``job`` (one function per study; :func:`paper_job` and :func:`make_report` are re-exported here),
``report`` (the comparison rows), ``figures``, ``results_page``, ``library`` (stiffness and modes from
b2b_planetary), ``values`` (the paper's numbers), ``scenarios`` (the paper's scenarios), ``identify``
(``python -m harness identify``), ``identify_report`` (what it writes for a reader) and ``identify_rows`` (what
both read of a design row).

Layer: jobs (the paper job). Uses: paper (job).
"""

from .job import make_report, paper_job, paper_scenarios

__all__ = ["paper_job", "make_report", "paper_scenarios"]
