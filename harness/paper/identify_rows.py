"""What ``python -m harness identify`` and its report both read of a design row: its yes/no columns
(:func:`flag`, as evaluated or read back from ``designs.csv``) and the intervals its 100 N·m line ratios are
scored against (:func:`calibration_intervals`, Fig. 8's axes).

The search (:mod:`harness.paper.identify`) writes the rows and the report (:mod:`harness.paper.identify_report`)
reads them; both take these from here, so the report does not import the search.

Layer: jobs (the paper job). Uses: nothing of the harness; b2b_planetary (design).
"""

from __future__ import annotations

from b2b_planetary.design import gear_design as gd

__all__ = ["flag", "calibration_intervals"]


def flag(row: dict, key: str) -> bool:
    """A yes/no column of a design row, as evaluated (bool) or read back from a CSV ("True")."""
    return str(row.get(key)) == "True"


def calibration_intervals() -> dict[str, tuple[float, float]]:
    """The line ratios Fig. 8's axes allow: 2×/1× and 3×/1× from the calibration targets' intervals."""
    t = {x.name: x for x in gd.IDENTIFICATION_TARGETS if x.kind == "calibration"}
    one, two, three = t["line_1x_100"], t["line_2x_100"], t["line_3x_100"]
    return {"2x/1x": (two.lo / one.hi, two.hi / one.lo), "3x/1x": (three.lo / one.hi, three.hi / one.lo)}
