"""The gearbox FMU: :func:`build`, the one entry (it checks the arguments and picks the path), and the
self-contained FMUs of the C run time, FMI 2.0 (:func:`build_c`) and FMI 3.0 (:func:`build_c_fmi3`).

Layer: the exporter (``b2b_export``); uses the model library ``b2b_planetary`` (the run time's sources) and the
exporter's own modules; never the harness.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from .archive import (
    Model,
    build_info,
    check_output,
    load_rig,
    resources,
    sources_fmi3,
    stage_resources,
    write_fmu,
)
from .description import describe, fmi3_variable_table, fmi3_variables, model_description, model_description_fmi3
from .documentation import fmi3_documentation, write_documentation
from .layout import DEFAULT_OUTPUT, DEFAULT_RUNTIME, DEFAULT_TABLES, FMI_VERSIONS, RUNTIME_CHOICES
from .platforms import fmi2_binaries, fmi2_binary_notes, fmi3_binaries, parse_platforms, say_first_build


def build(output: Path = DEFAULT_OUTPUT, tables: str = DEFAULT_TABLES, gearbox: Path | None = None,
          runtime: str = DEFAULT_RUNTIME, platforms: str | None = None, fmi_version: int | str = 2) -> Path:
    """Build the FMU at ``output`` with the ``tables`` mesh law ("ltca" or "analytic") for the rig of the
    ``gearbox`` description file (default :data:`~b2b_export.layout.DEFAULT_GEARBOX`) and the ``runtime`` ("c":
    self-contained, binaries for ``platforms``, see :func:`~b2b_export.platforms.parse_platforms`, default all
    three; "python": pythonfmu's slave on the host's C run time library); return its path. Wrong arguments raise
    ValueError and a wrong gearbox file ``b2b_planetary.GearboxFileError`` (one line) before anything is
    written; the FMU appears at ``output`` only when complete. ``fmi_version`` 3 builds the FMI 3.0
    Co-Simulation FMU of the C run time (:func:`build_c_fmi3`)."""
    if runtime not in RUNTIME_CHOICES:
        raise ValueError(f"runtime must be one of {RUNTIME_CHOICES}, got {runtime!r}")
    if str(fmi_version) not in FMI_VERSIONS:
        raise ValueError(f"fmi_version must be one of {', '.join(FMI_VERSIONS)}, got {fmi_version!r}")
    if str(fmi_version) == "3":
        if runtime != "c":
            raise ValueError("FMI 3.0 is built from the C run time only (--runtime c)")
        return build_c_fmi3(output, tables, gearbox, parse_platforms(platforms))
    if runtime == "python":
        if platforms not in (None, "host"):
            raise ValueError("--platforms is for --runtime c (the python run time's FMU ships linux64 and win64 "
                             "as pythonfmu builds it)")
        from .pythonfmu_fmu import build_python

        return build_python(output, tables, gearbox)
    return build_c(output, tables, gearbox, parse_platforms(platforms))


def build_c(output: Path, tables: str, gearbox: Path | None, platforms: tuple[str, ...]) -> Path:
    """The self-contained FMU (C run time) for ``platforms``; see :func:`build`."""
    from b2b_planetary.runtime import runtime_build

    output = check_output(output)
    gearbox, rig = load_rig(tables, gearbox)
    say_first_build(platforms)
    binaries = fmi2_binaries(platforms)  # compiled first: the longest step, cached
    model = Model.of(tables, gearbox, rig)
    sources = runtime_build.sources()
    md = model_description(model.variables(), model.guid, describe(rig), [p.name for p in sources if p.suffix == ".c"])
    with tempfile.TemporaryDirectory(prefix="b2b_fmu_build_") as tmp:
        stage = Path(tmp)
        table, gearbox_copy = stage_resources(model, stage)
        info = build_info(model, gearbox_copy, fmi2_binary_notes(platforms), "c")
        doc = write_documentation(stage, model, "c", platforms)
        return write_fmu(output, [("modelDescription.xml", md), *binaries,
                                  *((f"sources/{src.name}", src) for src in sources),
                                  *resources(model, table, gearbox_copy, info),
                                  ("documentation/index.html", doc)])


def build_c_fmi3(output: Path, tables: str, gearbox: Path | None, platforms: tuple[str, ...]) -> Path:
    """The self-contained FMI 3.0 Co-Simulation FMU (C run time) for ``platforms`` (FMI 2.0 names, see
    :data:`~b2b_export.platforms.FMI3_PLATFORMS`); the same model, data image, GUID (the instantiation token) and
    resources as :func:`build_c`, plus resources/fmi3_variables.txt and sources/buildDescription.xml."""
    output = check_output(output)
    gearbox, rig = load_rig(tables, gearbox)
    say_first_build(platforms)
    binaries = fmi3_binaries(platforms)
    model = Model.of(tables, gearbox, rig)
    variables = model.variables()
    md = model_description_fmi3(variables, model.guid, describe(rig))
    sources = sources_fmi3()
    with tempfile.TemporaryDirectory(prefix="b2b_fmu_build_") as tmp:
        stage = Path(tmp)
        table, gearbox_copy = stage_resources(model, stage)
        shipped = {name.split("/")[1]: f"C run time, FMI 3.0 ({name.split('/')[-1]})" for name, _ in binaries}
        info = build_info(model, gearbox_copy, shipped, "c", fmiVersion="3.0")
        doc = fmi3_documentation(write_documentation(stage, model, "c", platforms).read_text(encoding="utf-8"),
                                 platforms)
        return write_fmu(output, [("modelDescription.xml", md), *binaries, *sources,
                                  *resources(model, table, gearbox_copy, info,
                                             fmi3_variable_table(fmi3_variables(variables))),
                                  ("documentation/index.html", doc)])
