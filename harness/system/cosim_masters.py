"""Two co-simulation masters for an SSP system: OSP libcosim (via libcosimpy) and a loop of fmpy's FMU2Slave
over the SSD's connections, with the same exchange scheme.

The scheme is libcosim's fixed-step algorithm (``fixed_step_algorithm.cpp``), Jacobi type: every FMU steps
from t_k to t_k + h with the inputs it holds, then every connection copies its start output to its end
input. Initialization: parameter values (the SSD's inline bindings, then the caller's overrides) are set
before fmi2EnterInitializationMode; in initialization mode the connections are transferred as many times as
there are components (propagating initial values); after fmi2ExitInitializationMode once more. Times are
libcosim's: integer nanoseconds, t_k = k·h_ns / 1e9 s and the step t_{k+1} − t_k taken in doubles (as its
``to_double_duration`` does), so both masters call doStep with the same doubles.

fmpy's own ``fmpy.ssp.simulation.simulate_ssp`` falls short here (FMPy 0.3.32): it starts every connected
input at 0.0 (the gearbox would ramp from 1500 rpm to 0 in its first step), transfers no initial values,
accumulates the time by repeated addition and records connectors only. The loop below keeps its SSD reader
(``fmpy.ssp.ssd.read_ssd``, which validates the SSD against the SSP 1.0 schema) and does the rest itself.

Results: ``{"time": (n,), "<component>.<variable>": (n,), ...}`` at the ends of the steps, t_1 ... t_n
(libcosim's observers hold no value before its first step, which also initializes).

Layer: jobs (the system job). Uses: base (errors), fmu (slave); fmpy, libcosimpy, numpy, tqdm.
"""

from __future__ import annotations

import shutil
import tempfile
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..errors import HarnessError
from ..fmu.slave import close_slave, open_slave

__all__ = ["MASTERS", "run_libcosim", "run_fmpy", "grid", "step_ns"]

Overrides = dict[str, dict[str, float]]  # component -> {variable: value}
Record = dict[str, list[str]]  # component -> variables to record
Inputs = dict[str, Callable[[float], float]]  # "component.variable" -> value set before the step from t


def step_ns(h: float) -> int:
    """The communication step in integer nanoseconds (libcosim's time unit)."""
    ns = int(round(h * 1e9))
    if ns <= 0 or abs(ns * 1e-9 - h) > 1e-15 + 1e-12 * h:
        raise HarnessError(f"communication step {h!r} s is not a positive whole number of nanoseconds")
    return ns


def grid(duration: float, h: float) -> tuple[int, int]:
    """(number of steps, step in ns) covering ``duration`` s exactly."""
    ns = step_ns(h)
    n = int(round(duration * 1e9 / ns))
    if n < 1 or abs(n * ns - duration * 1e9) > 1e-3:
        raise HarnessError(f"duration {duration!r} s is not a whole number of steps of {h!r} s")
    return n, ns


def check_overrides(ssp: Path, overrides: Overrides | None, inputs: Inputs | None = None) -> None:
    """Refuse (HarnessError, one line) an override or driven input that names no variable of its component or
    lies outside the variable's declared [min, max]. Checked before any master runs: libcosim (libcosimpy 0.0.6)
    terminates the whole process when an FMU answers fmi2Error to a start value set on its worker thread."""
    import io
    import xml.etree.ElementTree as ET

    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription"}
    wanted = {c: dict(v) for c, v in (overrides or {}).items()}
    for key in inputs or {}:
        comp, _, name = key.partition(".")
        wanted.setdefault(comp, {})[name] = None
    try:
        with zipfile.ZipFile(ssp) as z:
            root = ET.fromstring(z.read("SystemStructure.ssd"))
            sources = {c.get("name"): c.get("source") for c in root.iterfind(".//ssd:Component", ns)}
            for comp, values in wanted.items():
                if comp not in sources:
                    raise HarnessError(f"{comp}: no such component in {Path(ssp).name} ({', '.join(sources)})")
                with zipfile.ZipFile(io.BytesIO(z.read(sources[comp]))) as fmu:
                    md = ET.fromstring(fmu.read("modelDescription.xml"))
                declared = {sv.get("name"): sv for sv in md.iter("ScalarVariable")}
                for name, value in values.items():
                    sv = declared.get(name)
                    if sv is None or sv.get("causality") not in ("parameter", "input"):
                        raise HarnessError(f"{comp}.{name}: not a parameter or input of {sources[comp]}")
                    real = sv.find("Real")
                    lo, hi = (float(real.get(k, "nan")) for k in ("min", "max"))
                    if value is not None and not (lo <= float(value) <= hi):  # NaN fails too
                        raise HarnessError(f"{comp}.{name} = {float(value)!r} {real.get('unit', '')} is outside the "
                                           f"allowed range [{lo:.10g}, {hi:.10g}]")
    except (OSError, KeyError, zipfile.BadZipFile, ET.ParseError) as exc:
        raise HarnessError(f"cannot read the system archive {ssp}: {exc}") from None


def _progress(n: int, desc: str, show: bool):
    if not show:
        return None
    from tqdm import tqdm

    return tqdm(total=n, desc=desc.strip(), unit="step", leave=False, mininterval=1.0, ncols=100)


def run_libcosim(ssp: Path, duration: float, h: float, record: Record, overrides: Overrides | None = None,
                 inputs: Inputs | None = None, *, progress: bool = False, label: str = "") -> dict[str, np.ndarray]:
    """Run the SSP archive ``ssp`` in libcosim (``CosimExecution.from_ssp_file``) on the step ``h`` (s).

    ``overrides``: start values set on top of the SSD's parameter bindings; ``inputs``: values of unconnected
    inputs as functions of time, set (override manipulator) before each step from t_k to f(t_k)."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    n, ns = grid(duration, h)
    check_overrides(ssp, overrides, inputs)
    try:
        ex = CosimExecution.from_ssp_file(str(ssp), step_size=ns)
    except AssertionError as exc:
        raise HarnessError(f"libcosim cannot load {ssp}: {exc}") from None
    index = {s.name.decode(): s.index for s in ex.slave_infos()}
    vrs = {c: {v.name.decode(): v.reference for v in ex.slave_variables(i)} for c, i in index.items()}
    for comp, values in (overrides or {}).items():
        for name, value in values.items():
            ex.real_initial_value(index[comp], vrs[comp][name], float(value))
    driven = [(index[key.split(".")[0]], vrs[key.split(".")[0]][key.split(".", 1)[1]], f)
              for key, f in (inputs or {}).items()]
    for idx, ref, f in driven:
        ex.real_initial_value(idx, ref, float(f(0.0)))
    override = CosimManipulator.create_override()
    ex.add_manipulator(override)
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    cols = {f"{c}.{v}": np.empty(n) for c, names in record.items() for v in names}
    refs = {comp: [vrs[comp][v] for v in names] for comp, names in record.items()}
    bar = _progress(n, f"{label} (libcosim)", progress)
    try:
        for k in range(n):
            for idx, ref, f in driven:
                override.slave_real_values(idx, [ref], [float(f(k * ns / 1e9))])
            if not ex.step(1):  # the first call also initializes
                raise HarnessError(f"libcosim: the step from t = {k * ns * 1e-9:.10g} s failed")
            for comp, names in record.items():
                for v, x in zip(names, observer.last_real_values(index[comp], refs[comp]), strict=True):
                    cols[f"{comp}.{v}"][k] = x
            if bar is not None and (k + 1) % 200 == 0:
                bar.update(200)
    finally:
        if bar is not None:
            bar.close()
    return {"time": np.arange(1, n + 1) * ns / 1e9, **cols}


def _parameter_values(component) -> dict[str, float]:
    values: dict[str, float] = {}
    for binding in component.parameterBindings:
        for pset in binding.parameterValues:
            for p in pset.parameters:
                values[p.name] = float(p.value)
    return values


def _open_components(unpacked: Path, components: list, duration: float, overrides: Overrides | None, logger,
                     slaves: dict, dirs: dict) -> dict[str, dict[str, int]]:
    """Instantiate every SSD component of the archive unpacked in ``unpacked`` (into ``slaves`` and their
    unzip directories ``dirs``, so the caller frees what was opened), set up the experiment and the parameter
    values (SSD bindings, then ``overrides``); returns the value references by component and name."""
    from fmpy import read_model_description

    vr: dict[str, dict[str, int]] = {}
    for comp in components:
        fmu = unpacked / comp.source
        md = read_model_description(str(fmu))
        vr[comp.name] = {v.name: v.valueReference for v in md.modelVariables}
        slaves[comp.name], dirs[comp.name] = open_slave(fmu, md, comp.name, logger)
        s = slaves[comp.name]
        s.setupExperiment(startTime=0.0, stopTime=duration)
        values = {**_parameter_values(comp), **(overrides or {}).get(comp.name, {})}
        if values:
            s.setReal([vr[comp.name][k] for k in values], [float(v) for v in values.values()])
    return vr


def _co_simulate(slaves: dict, links: list, driven: list, rec: list, n: int, ns: int, said: list[str],
                 bar) -> dict[str, np.ndarray]:
    """Initialize (connections transferred once per component) and take the ``n`` steps of ``ns`` ns:
    driven inputs set, every FMU stepped, connections transferred, ``rec`` recorded."""
    def transfer() -> None:
        for src, out_vr, dst, in_vr in links:
            dst.setReal([in_vr], src.getReal([out_vr]))

    for s, ref, f in driven:
        s.setReal([ref], [float(f(0.0))])
    for s in slaves.values():
        s.enterInitializationMode()
    for _ in slaves:
        transfer()
    for s in slaves.values():
        s.exitInitializationMode()
    transfer()
    cols = {key: np.empty(n) for key, _, _ in rec}
    for k in range(n):
        t, h_k = k * ns / 1e9, (k + 1) * ns / 1e9 - k * ns / 1e9  # libcosim's to_double_duration
        for s, ref, f in driven:
            s.setReal([ref], [float(f(t))])
        for name, s in slaves.items():
            status = s.dll.fmi2DoStep(s.component, t, h_k, 1)  # raw: the status, not fmpy's exception
            if status > 1:
                last = f" ({said[-1]})" if said else ""
                raise HarnessError(f"fmpy: {name} answered status {status} in the step from t = {t:.10g} s{last}")
        transfer()
        for key, s, ref in rec:
            cols[key][k] = s.getReal(ref)[0]
        if bar is not None and (k + 1) % 200 == 0:
            bar.update(200)
    for s in slaves.values():
        s.terminate()
    return cols


def run_fmpy(ssp: Path, duration: float, h: float, record: Record, overrides: Overrides | None = None,
             inputs: Inputs | None = None, *, progress: bool = False, label: str = "") -> dict[str, np.ndarray]:
    """Run the SSP archive ``ssp`` with fmpy's FMU2Slave, libcosim's exchange scheme (module docstring).

    ``overrides`` and ``inputs`` as for :func:`run_libcosim`; an input given in ``inputs`` replaces the
    connection that ends on it (how the harness drives the gearbox with the ideal speed)."""
    from fmpy.ssp.ssd import read_ssd

    n, ns = grid(duration, h)
    check_overrides(ssp, overrides, inputs)
    try:
        ssd = read_ssd(str(ssp), validate=True)
    except Exception as exc:
        raise HarnessError(f"fmpy cannot read {ssp}: {exc}") from None
    components = [e for e in ssd.system.elements if hasattr(e, "source")]
    tmp = Path(tempfile.mkdtemp(prefix="b2b_ssp_"))
    slaves: dict = {}
    dirs: dict[str, str] = {}
    said: list[str] = []

    def logger(env, instance, status, category, message) -> None:
        if status >= 1:  # what an FMU says when it warns or fails, for the error line
            text = message.decode(errors="replace") if isinstance(message, bytes) else str(message)
            said.append(f"{instance.decode() if isinstance(instance, bytes) else instance}: {text}")

    try:
        with zipfile.ZipFile(ssp) as z:
            z.extractall(tmp)
        vr = _open_components(tmp, components, duration, overrides, logger, slaves, dirs)
        inputs = inputs or {}
        links = [(slaves[c.startElement], vr[c.startElement][c.startConnector],
                  slaves[c.endElement], vr[c.endElement][c.endConnector]) for c in ssd.system.connections
                 if f"{c.endElement}.{c.endConnector}" not in inputs]
        driven = [(slaves[key.split(".")[0]], vr[key.split(".")[0]][key.split(".", 1)[1]], f)
                  for key, f in inputs.items()]
        rec = [(f"{c}.{v}", slaves[c], [vr[c][v]]) for c, names in record.items() for v in names]
        bar = _progress(n, f"{label} (fmpy)", progress)
        try:
            cols = _co_simulate(slaves, links, driven, rec, n, ns, said, bar)
        finally:
            if bar is not None:
                bar.close()
    except HarnessError:
        raise
    except Exception as exc:  # fmpy raises on an FMU's error status: one line, with what the FMU said
        last = f" ({said[-1]})" if said else ""
        raise HarnessError(f"fmpy: {type(exc).__name__}: {exc}{last}") from None
    finally:
        for name, s in slaves.items():
            close_slave(s, dirs.get(name, ""))
        shutil.rmtree(tmp, ignore_errors=True)
    return {"time": np.arange(1, n + 1) * ns / 1e9, **cols}


MASTERS = {"libcosim": run_libcosim, "fmpy": run_fmpy}
