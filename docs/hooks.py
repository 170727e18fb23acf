"""MkDocs hooks (``hooks:`` in mkdocs.yml): the pages whose content is generated at build time, so it
cannot go stale.

- ``<!-- schema-table -->`` (docs/gearbox.md) becomes ``b2b_planetary.gearbox.gearbox_schema.schema_table()``,
  the table of every key of the gearbox file, rendered from ``FIELDS``.
- ``<!-- results-page -->`` (docs/results.md) becomes the ``results.md`` that the last
  ``python -m harness paper`` wrote (``harness/paper/results_page.py``), read from ``$B2B_RESULTS_DIR`` or else
  ``results/`` at the repository root; its figures are added to the site under ``results-figures/``.
  Without one, the page keeps the text between ``<!-- no-results -->`` and ``<!-- /no-results -->``
  (how to produce the results). The page is never written into docs/: a run does not touch the sources.
"""

from __future__ import annotations

import importlib.util
import os
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCHEMA_MARKER = "<!-- schema-table -->"
RESULTS_MARKER = "<!-- results-page -->"
NO_RESULTS = re.compile(r"<!-- no-results -->.*?<!-- /no-results -->\n?", re.S)
FIGURES = "results-figures"


def _schema_table() -> str:
    """``schema_table()`` of the checkout's b2b_planetary (fmu_src/), imported without the compiled run
    time: the schema modules are plain Python."""
    src = str(ROOT / "fmu_src")
    if importlib.util.find_spec("b2b_planetary") is None and src not in sys.path:
        sys.path.insert(0, src)
    from b2b_planetary.gearbox.gearbox_schema import schema_table

    return schema_table()


def results_dir() -> Path:
    """Where the paper job's ``results.md`` is looked for: ``$B2B_RESULTS_DIR``, else ``results/``."""
    env = os.environ.get("B2B_RESULTS_DIR")
    return Path(env) if env else ROOT / "results"


def results_page() -> str | None:
    """The generated results page (its figures relinked under ``results-figures/``), or None."""
    page = results_dir() / "results.md"
    if not page.is_file():
        return None
    text = page.read_text(encoding="utf-8")
    text = re.sub(r"^# Results\n+", "", text, count=1)  # docs/results.md has the title
    return re.sub(r"\]\(figures/", f"]({FIGURES}/", text)


def on_files(files, config):
    """Add the run's figures (``<results>/figures/*.png``) to the site, next to the results page."""
    from mkdocs.structure.files import File

    figdir = results_dir() / "figures"
    if (results_dir() / "results.md").is_file() and figdir.is_dir():
        for png in sorted(figdir.glob("*.png")):
            files.append(File.generated(config, f"{FIGURES}/{png.name}", abs_src_path=str(png)))
    return files


def on_page_markdown(markdown: str, page, config, files) -> str:
    if SCHEMA_MARKER in markdown:
        markdown = markdown.replace(SCHEMA_MARKER, _schema_table())
    if RESULTS_MARKER in markdown:
        generated = results_page()
        if generated is not None:
            markdown = NO_RESULTS.sub("", markdown).replace(RESULTS_MARKER, generated)
        else:
            markdown = markdown.replace(RESULTS_MARKER, "")
    return markdown
