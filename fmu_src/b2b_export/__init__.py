"""The exporter: the gearbox file and the model library ``b2b_planetary`` in, FMUs and the SSP system out.

Layer: the exporter (``b2b_export``), above the model library (it uses ``b2b_planetary``: the gearbox file, the
solver, the one variable table ``b2b_planetary.solvers.interface``, the data image, the C run time's builds), below
the command lines ``build_fmu.py`` and ``build_system.py`` (thin CLIs over it); it never imports the harness, which
is its client. One module per concern:

* :mod:`b2b_export.layout`: the names of the FMU's files and the build choices;
* :mod:`b2b_export.description`: the model description of both FMI versions from the one variable table;
* :mod:`b2b_export.archive`: what the FMU is made of (GUID, digests, build_info.json, the data image) and the
  archive of the C run time's FMUs (resources, sources, buildDescription);
* :mod:`b2b_export.platforms`: the platform builds (``--platforms``, the FMI 3.0 binaries, the Mach-O slices);
* :mod:`b2b_export.documentation`: the FMU's documentation (HTML);
* :mod:`b2b_export.pythonfmu_fmu`: the pythonfmu path (``--runtime python``) and its slave,
  :mod:`b2b_export.backtoback_fmu` (shipped in the FMU, standard library and pythonfmu only);
* :mod:`b2b_export.fmu`: :func:`~b2b_export.fmu.build`, the one entry that checks the arguments and picks a path;
* :mod:`b2b_export.companions`: the SSP system's C companion FMUs (the speed-controlled motor, the arm-load
  profile);
* :mod:`b2b_export.system`: the SSP archive of the rig around the gearbox FMU and the companions.

Nothing is imported here: ``import b2b_export.fmu`` loads what it needs.
"""
