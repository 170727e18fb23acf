"""The ranges the documentation gives are the FMU's own (issue 27): every input and parameter range in
docs/fmu.md (interface table, parameter list, error-table messages) and the arm-torque range in docs/harness.md
equal those the FMU declares, i.e. ``interface.variables`` of the default solver (LTCA tables: what
``python build_fmu.py`` ships; tests/test_fmu_description.py checks that the model description holds them)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from b2b_planetary import Solver
from b2b_planetary.geometry.kinematics import RAD_S_PER_RPM
from b2b_planetary.solvers.interface import variables

DOCS = Path(__file__).resolve().parents[1] / "docs"


@pytest.fixture(scope="module")
def declared() -> dict[str, tuple[float, float]]:
    return {v.name: (v.lo, v.hi) for v in variables(Solver()) if v.causality != "output"}


def _number(text: str) -> float:
    text = text.strip().replace("−", "-")
    if text.endswith("2π"):
        return (-1.0 if text.startswith("-") else 1.0) * 2.0 * math.pi
    return float(text)


def _same(doc: float, want: float) -> bool:
    return math.isclose(doc, want, rel_tol=5e-4, abs_tol=1e-12)  # the docs give 4 digits


def test_every_parameter_range_in_the_fmu_page_is_declared(declared):
    text = re.sub(r"\s+", " ", (DOCS / "fmu.md").read_text(encoding="utf-8"))
    params = text[text.index("Parameters (variability fixed"):text.index("Defaults come from")]
    found = {}
    for name, lo, hi in re.findall(r"`(\w+)` \([^()\[]*?\[([^,\]]+), ([^\]]+)\]", params):
        found[name] = (_number(lo), _number(hi))
    wanted = {n for n, (lo, hi) in declared.items() if n not in ("motor_speed", "arm_torque")}
    assert set(found) == wanted, "every parameter, with its range"
    for name, (lo, hi) in found.items():
        assert _same(lo, declared[name][0]) and _same(hi, declared[name][1]), (name, (lo, hi), declared[name])


def test_the_input_ranges_and_error_messages_are_the_declared_ones(declared):
    text = (DOCS / "fmu.md").read_text(encoding="utf-8")
    w_hi = float(re.search(r"\| `motor_speed` \| input \|[^|]*\|[^|]*\[0, (\d+) rpm\]", text).group(1))
    assert _same(w_hi * RAD_S_PER_RPM, declared["motor_speed"][1])
    tq_hi = float(re.search(r"\((\d+) N\.m with the LTCA tables\)", text).group(1))
    assert tq_hi == declared["arm_torque"][1]
    quoted = re.findall(r"(\w+) = [^`]*?allowed range \[([^,\]]+), ([^\]]+)\]", text)
    assert len(quoted) >= 3
    for name, lo, hi in quoted:
        assert _same(_number(lo), declared[name][0]) and _same(_number(hi), declared[name][1]), (name, lo, hi)
    harness = re.sub(r"\s+", " ", (DOCS / "harness.md").read_text(encoding="utf-8"))
    assert re.search(r"0–(\d+) N·m: what the LTCA tables", harness).group(1) == f"{declared['arm_torque'][1]:.0f}"
