"""The fmpy harness: drives dist/BackToBackPlanetary.fmu through fmpy like any user's script,
reproduces the studies of Hammami et al. and shows the results beside the paper's numbers.

Laid out by job, with what the jobs share at the top:

- ``harness.fmu``: the FMU plumbing every job uses: ``archive`` (the FMU file: build info, staleness by
  content, build, its mesh table), ``checks`` (ranges from the model description, ``scenario_problems``),
  ``slave`` (one instance driven through fmpy), ``runner`` (run scenarios, write results), ``modes`` (the natural
  frequencies of the gearbox an FMU stands for);
- ``harness.paper``: the main job (``python -m harness paper``, ``report``, ``modes``, ``stiffness``,
  ``identify``): ``job`` (one function per study), ``report`` (the comparison rows), ``figures``,
  ``results_page`` (the documentation's results page), ``library`` (stiffness and modes from
  b2b_planetary), ``values`` (the paper's numbers), ``identify`` (gear designs that fit the paper's rig);
- ``harness.system``: the gearbox in an SSP system (``python -m harness system``): ``job``, ``archive`` (the
  SSP file), ``physics`` (what the coupling should do), ``cosim_masters`` (libcosim and fmpy);
- ``harness.sweep``: operating-map sweeps on Dask (``python -m harness sweep``): ``job``, ``spec`` (sweep
  files), ``point`` (one grid point on a worker), ``reduction`` (what a point's row keeps), ``store`` (the
  Parquet table), ``figures``;
- shared: ``cli`` (the command line), ``scenario`` (TOML scenario files), ``signal`` (spectra, sidebands,
  order tracking), ``analysis`` (what one run shows), ``results`` (CSV/JSON written atomically,
  ``RunResult``), ``plotting`` (saving figures, envelopes of long signals), ``progress`` (progress of long
  commands), ``errors`` (``HarnessError``).

The harness is in four layers that import one way, bottom first (``tests/test_imports.py``, ``HARNESS_LAYERS``):
``base`` (the shared modules at the top of the package), ``fmu`` (``harness.fmu``), ``jobs`` (``harness.paper``,
``harness.sweep``, ``harness.system``; no job imports another) and ``cli`` (``cli``, ``__main__``). A module
imports from its own layer and the layers below only, call-time imports too; below them all are the model library
``b2b_planetary`` and the builders ``build_fmu`` and ``build_system``. Each module's docstring ends with its layer
and what it uses.

Layer: cli (the package, over its layers; this docstring is the harness's map). Uses: nothing of the project.
"""
