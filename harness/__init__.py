"""The fmpy harness: drives dist/BackToBackPlanetary.fmu through fmpy like any user's script,
reproduces the studies of Hammami et al. and shows the results beside the paper's numbers.

Modules: ``scenario`` (TOML scenario files), ``runner`` (run scenarios, write results) with its pieces
``fmu_archive`` (the FMU file: build info, staleness by content, build, its mesh table), ``fmu_checks``
(ranges from the model description, ``scenario_problems``), ``fmu_slave`` (one instance driven through
fmpy), ``results`` (CSV/JSON written atomically, ``RunResult``); ``signal`` (spectra, sidebands, order
tracking), ``analysis`` (what one run shows), ``figures``, ``report`` (the comparison rows, one function
per study), ``paper_job`` (the main job, one function per study),
``results_page`` (the documentation's results page), ``library`` (stiffness and modes from
b2b_planetary), ``paper_values`` (the paper's numbers), ``cli`` (the command line).
"""
