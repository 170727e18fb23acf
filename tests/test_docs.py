"""The documentation site: it builds in strict mode (a broken link, a missing anchor, a page left out of the
nav fail), its generated parts are there (the schema table from FIELDS, the results page from a run), and the
README quotes no result number that the generated results page does not hold.

The results page here comes from the paper's scenarios run through the model library
(``harness.paper.results_page.library_results_data``: the FMU's compiled step, analysed by the harness's own
functions; about 15 s), not from a whole paper job: the numbers are the paper job's (fmpy against the library
is bit for bit, tests/test_fmu_simulation.py), without its FMU build, fmpy runs and figures.
"""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from b2b_planetary.gearbox.gearbox_schema import FIELDS

ROOT = Path(__file__).resolve().parent.parent

NUM = r"[±+\-−]?\d+(?:\.\d+)?"
_B = r"\**"  # bold markers around a number
#: The result numbers a page may quote, by what they are (issue 21's list): each pattern captures the
#: number (or range, or "before → after" pair) as the text states it.
RESULT_PATTERNS = {
    "peak at 100 N·m": re.compile(
        rf"peak\b.{{0,80}}?(?:\bof|\bis|:)\s*(?:about\s+)?{_B}({NUM}(?:\s*/\s*{NUM})?){_B}\s*m/s²", re.I),
    "1×fm line": re.compile(
        rf"(?:1×fm line|line near 1×fm)\b.{{0,60}}?(?:\bis|[(:])\s*{_B}({NUM}){_B}\s*m/s²", re.I),
    "variable-load line": re.compile(
        rf"variable[- ]load.{{0,120}}?dominant line.{{0,120}}?{_B}((?:{NUM}\s*(?:→|->)\s*)?{NUM}){_B}\s*m/s²",
        re.I),
    "job time": re.compile(
        rf"(?:whole (?:`?paper`? )?job|run time\b[^:]{{0,40}}:|job (?:takes|took))\s*:?\s*(?:about\s+)?"
        rf"{_B}({NUM}(?:\s*[–-]\s*{NUM})?){_B}\s*s\b", re.I),
}


def readme_result_numbers(text: str) -> list[tuple[str, str]]:
    """The result numbers a README (or any page) quotes: (what, number without sign) for each number of each
    statement :data:`RESULT_PATTERNS` finds — the peak at 100 N·m, the 1×fm line, the variable-load line,
    the job's wall time. A range ("24–32 s") or a pair ("24.28 → 24.29") gives each of its numbers."""
    flat = re.sub(r"\s+", " ", text)
    found = []
    for what, pattern in RESULT_PATTERNS.items():
        for m in pattern.finditer(flat):
            found += [(what, n.lstrip("±+-−")) for n in re.findall(NUM, m.group(1))]
    return found


def page_numbers(page: str) -> dict[str, set[str]]:
    """What the results page itself states, by quantity (:func:`readme_result_numbers` of the page): a quoted
    number must be the page's number for the same quantity, not any number on it."""
    held: dict[str, set[str]] = {what: set() for what in RESULT_PATTERNS}
    for what, n in readme_result_numbers(page):
        held[what].add(n)
    return held


def _hooks():
    spec = importlib.util.spec_from_file_location("docs_hooks", ROOT / "docs" / "hooks.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def results_dir(tmp_path_factory) -> Path:
    """A results directory as the paper job leaves it (results.md, results.json), from the library."""
    from harness.paper.results_page import library_results_data, write_results_page

    out = tmp_path_factory.mktemp("results")
    write_results_page(out, library_results_data())
    return out


@pytest.fixture(scope="module")
def results_page(results_dir) -> str:
    return (results_dir / "results.md").read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def site(tmp_path_factory, results_dir) -> Path:
    """The site, built once with ``mkdocs build --strict`` (about 15 s) on the results above."""
    out = tmp_path_factory.mktemp("site")
    env = {**os.environ, "B2B_RESULTS_DIR": str(results_dir), "NO_MKDOCS_2_WARNING": "1"}
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out),
                           "--config-file", str(ROOT / "mkdocs.yml")], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, f"mkdocs build --strict failed:\n{proc.stdout}\n{proc.stderr}"
    return out


def _text(html: str) -> str:
    return re.sub(r"\s+", " ", re.sub(r"<[^>]+>", " ", html)).replace("&para;", "")


def test_the_site_builds_in_strict_mode_with_every_page(site):
    for page in ("index", "fmu", "runtime", "native-fmi", "gearbox", "harness", "model", "library", "api",
                 "results"):
        assert (site / f"{page}.html").is_file(), page


def test_the_gearbox_page_holds_the_schema_table_from_fields(site):
    page = (site / "gearbox.html").read_text(encoding="utf-8")
    assert "schema-table" not in page
    missing = [f.key for f in FIELDS if f"<code>{f.key}</code>" not in page]
    assert not missing, f"keys of FIELDS not on the gearbox page: {missing}"


def test_the_api_reference_is_generated_from_the_docstrings(site):
    page = _text((site / "api.html").read_text(encoding="utf-8"))
    for name in ("simulate", "Solver", "load_gearbox", "Rig", "paper_job", "load_scenario", "library_run"):
        assert f"{name} " in page, name
    assert ":func:" not in page and ":class:" not in page  # the Sphinx roles became code (docs/griffe_roles.py)


def test_the_results_page_holds_the_run(site):
    page = _text((site / "results.html").read_text(encoding="utf-8"))
    assert "No results in this build" not in page
    assert "Key numbers" in page and "Natural frequencies" in page


def test_without_results_the_page_says_how_to_make_them(tmp_path, monkeypatch):
    hooks = _hooks()
    monkeypatch.setenv("B2B_RESULTS_DIR", str(tmp_path))
    source = (ROOT / "docs" / "results.md").read_text(encoding="utf-8")
    page = hooks.on_page_markdown(source, None, None, None)
    assert "No results in this build" in page and "python -m harness paper" in page
    assert hooks.RESULTS_MARKER not in page


def test_with_results_the_page_is_the_runs(results_dir, monkeypatch):
    hooks = _hooks()
    monkeypatch.setenv("B2B_RESULTS_DIR", str(results_dir))
    source = (ROOT / "docs" / "results.md").read_text(encoding="utf-8")
    page = hooks.on_page_markdown(source, None, None, None)
    assert "No results in this build" not in page and "## Key numbers" in page


# What the README said before the documentation site (issue 21): four numbers that drifted from the job's.
STALE = """At 100 N·m this gives a test-ring peak of about ±10.5 m/s²
against the paper's ±20 m/s² (simulation) and +16.6/−12.1 m/s² (experiment): a factor 1.5–2 low in
the time domain, while the 1×fm line (4.3 m/s² at 325.9 Hz) sits on the paper's Fig. 8 scale.
The variable-load scenario's dominant line stays at 325.9 Hz (order 66), 24.28 → 24.29 m/s².
against the paper's, each with its deviation. **Run time on this machine (2 cores): 24–32 s**
`fmpy.simulate_fmu`), the whole job 24–32 s against 39–41 s before on the same machine; the rest is the
"""


def test_the_extractor_finds_the_numbers_that_drifted(results_page):
    found = readme_result_numbers(STALE)
    assert found == [("peak at 100 N·m", "10.5"), ("1×fm line", "4.3"), ("variable-load line", "24.28"),
                     ("variable-load line", "24.29"), ("job time", "24"), ("job time", "32"), ("job time", "24"),
                     ("job time", "32")]
    on_page = page_numbers(results_page)
    assert not [n for what, n in found if n in on_page[what]], "the stale numbers must not be on the results page"


def test_the_extractor_reads_the_results_pages_own_sentences(results_page):
    held = page_numbers(results_page)
    assert {k for k, v in held.items() if v} == {"peak at 100 N·m", "1×fm line", "variable-load line"}
    assert not held["job time"]  # the library's page has no wall time: the README may quote none


README_PAGES = ["README.md", "docs/index.md", "docs/fmu.md", "docs/gearbox.md",
                "docs/harness.md", "docs/library.md", "docs/model.md", "docs/runtime.md", "docs/native-fmi.md"]


@pytest.mark.parametrize("name", README_PAGES)
def test_quoted_result_numbers_are_on_the_results_page(name, results_page):
    path = ROOT / name
    if not path.exists():
        pytest.skip(f"{name} does not exist")
    on_page = page_numbers(results_page)
    wrong = [(what, n) for what, n in readme_result_numbers(path.read_text(encoding="utf-8"))
             if n not in on_page[what]]
    assert not wrong, (f"{name} quotes result numbers that the generated results page does not hold: {wrong} "
                       "(quote the results page's numbers, or link to it; wall times: link, do not quote)")


def test_no_generated_figure_is_committed():
    """Figures come from a run (results/figures/, the results page): a committed one goes stale (issue 29: a
    Fig. 8 showing 4.3 m/s² beside a README saying 1.74). No image under docs/, and no page links one there."""
    assert not [p.name for p in (ROOT / "docs").rglob("*") if p.suffix.lower() in (".png", ".svg", ".jpg")]
    for name in README_PAGES:
        text = (ROOT / name).read_text(encoding="utf-8")
        linked = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
        assert not linked, f"{name} embeds {linked}: link the results page instead"


def test_the_parquet_snippet_reads_a_sweep_summary(tmp_path, monkeypatch, capsys):
    """docs/harness.md's lines that read summary.parquet run as written on a table of the sweep's schema."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from harness.sweep.store import SCHEMA

    text = (ROOT / "docs" / "harness.md").read_text(encoding="utf-8")
    code = next(block for block in re.findall(r"```python\n(.*?)```", text, re.S) if "summary.parquet" in block)
    rows = [{"gearbox": "default", "speed_rpm": rpm, "torque_nm": 100.0, "status": status, "amp_1x": 2.0,
             "amp_2x": 1.0, "ratio_2x_1x": 0.5} for rpm, status in ((1000.0, "ok"), (2000.0, "failed"))]
    target = tmp_path / "results" / "operating-map" / "summary.parquet"
    target.parent.mkdir(parents=True)
    pq.write_table(pa.Table.from_pylist([{n: r.get(n) for n in SCHEMA.names} for r in rows], schema=SCHEMA), target)
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "docs/harness.md", "exec"), {})
    assert capsys.readouterr().out.split() == ["1000.0", "100.0", "2.0", "1.0", "0.5"]
