# The documentation site: `mkdocs serve` (live preview), `mkdocs build --strict` (CI: tests/test_docs.py).
# Sources are docs/*.md; docs/hooks.py generates the gearbox schema table (from FIELDS) and the results page
# (from the paper job's results/results.md) at build time. Dependencies: the `docs` extra of pyproject.toml.
site_name: Back-to-back planetary gearbox
site_description: Back-to-back planetary gearbox dynamics (Hammami et al.) as an FMI 2.0 Co-Simulation FMU, with an fmpy harness
docs_dir: docs
site_dir: site
strict: true
use_directory_urls: false  # pages as page.html: the built site also reads from the file system

# Not pages: the hook modules.
exclude_docs: |
  hooks.py
  griffe_roles.py
  __pycache__/

validation:
  nav:
    omitted_files: warn          # a page in docs/ that the nav forgets fails the strict build
    not_found: warn
  links:
    not_found: warn
    anchors: warn                # a link to a missing heading fails too
    unrecognized_links: warn

hooks:
  - docs/hooks.py

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.superfences:
      custom_fences:  # ```mermaid blocks: diagrams kept as text (docs/architecture.md), drawn by the theme
        - name: mermaid
          class: mermaid
          format: !!python/name:pymdownx.superfences.fence_code_format

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [fmu_src, .]      # b2b_planetary lives in fmu_src/; harness and build_fmu at the root
          options:
            extensions:
              - docs/griffe_roles.py:SphinxRoles   # :func:`x` in the docstrings -> `x`
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            heading_level: 3

nav:
  - Getting started: index.md
  - Architecture: architecture.md
  - The FMU:
      - Interface, inputs, errors, hosts: fmu.md
      - The run time: runtime.md
      - The self-contained C FMU: native-fmi.md
  - Your own gearbox: gearbox.md
  - The harness: harness.md
  - The model:
      - Equations, choices, checks: model.md
      - The model library: library.md
      - Lateral-torsional model: lateral-torsional.md
  - API reference: api.md
  - Results: results.md
