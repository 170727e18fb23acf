"""Sweep files: an operating-map grid (speeds × torques × gearbox variants), read from TOML and checked
before anything runs.

A sweep file holds::

    name = "operating-map"      # result directory: OUT/<name>/
    description = "..."         # optional
    duration = 0.6              # s per point
    settle = 0.2                # s discarded before the spectrum (optional, default duration/3)
    output_step = 1e-4          # s, the communication step
    channel = "test_ring_accel" # optional: the FMU output the summaries are taken of (a stage's FMU: ring_accel)
    time_series = false         # optional: keep every point's time series (OUT/<name>/series/)
    [speed]                     # motor speed in rpm: values = [...], or start, stop, count (inclusive)
    start = 1000.0
    stop = 3000.0
    count = 5
    [torque]                    # arm torque in N·m: the same two forms
    values = [100.0, 500.0, 900.0]
    [parameters]                # optional: FMU parameters for every point
    [[gearbox]]                 # optional variants; each: name, fmu (path, relative to this file), parameters
    name = "stiff-damping"
    parameters = { rayleigh_stiffness = 1e-4 }

Every mistake raises :class:`~harness.scenario.ScenarioError` with one line naming the file and the field.

Layer: jobs (the sweep job). Uses: base (scenario), sweep (reduction); b2b_planetary (geometry); numpy.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..scenario import (
    _NAME_RE,
    DEFAULT_LIMITS,
    Limits,
    Profile,
    Scenario,
    _fail,
    _is_number,
    _parse_common,
    _parse_parameters,
    _range_problems,
    _read_toml,
    raise_problems,
)
from .reduction import reduction_id

__all__ = ["Gearbox", "SweepPoint", "Sweep", "parse_sweep", "load_sweep", "bundled_sweeps", "SWEEP_DIR"]

SWEEP_DIR = Path(__file__).resolve().parent.parent / "sweeps"  # harness/sweeps/

_TOP_KEYS = ("name", "description", "duration", "settle", "output_step", "channel", "time_series", "speed", "torque",
             "parameters", "gearbox")
_REQUIRED_KEYS = ("name", "duration", "output_step", "speed", "torque")
_AXIS_KEYS = ("values", "start", "stop", "count")
_GEARBOX_KEYS = ("name", "fmu", "parameters")
#: Grid points per sweep: beyond this a typo (count = 1e6) is more likely than a plan.
MAX_POINTS = 100_000


@dataclass(frozen=True)
class Gearbox:
    """One gearbox variant: an FMU (None = the command line's) and FMU parameters on top of the sweep's."""

    name: str
    fmu: Path | None = None
    parameters: dict[str, float] = field(default_factory=dict)


def _exact(value: float) -> str:
    """``value`` as short as it reads (3000, 12.5), or its shortest exact repr when 10 digits would merge
    it with a neighbour: two distinct grid values never share a part file."""
    short = f"{value:.10g}"
    return short if float(short) == value else repr(value)


@dataclass(frozen=True)
class SweepPoint:
    """One grid point, everything a worker needs to run it (the FMU by content hash)."""

    gearbox: str
    speed_rpm: float
    torque_nm: float
    fmu_sha256: str
    parameters: dict[str, float]
    duration: float
    settle: float
    output_step: float
    channel: str
    time_series: bool

    @property
    def key(self) -> tuple[str, float, float]:
        """What identifies the point in the table: (gearbox, speed rpm, torque N·m)."""
        return (self.gearbox, self.speed_rpm, self.torque_nm)

    @property
    def stem(self) -> str:
        """File stem of the point's part file (unique per key)."""
        return f"{self.gearbox}__{_exact(self.speed_rpm)}rpm__{_exact(self.torque_nm)}Nm"

    @property
    def config(self) -> str:
        """Hash of what decides the point's result besides its key: a finished point whose config differs
        (other FMU, duration, parameters, the summary's reduction ...) is stale and runs again."""
        what = [self.fmu_sha256, sorted(self.parameters.items()), self.duration, self.settle, self.output_step,
                self.channel, self.time_series, reduction_id()]
        return hashlib.sha256(json.dumps(what).encode()).hexdigest()[:16]

    def scenario(self) -> Scenario:
        """The point as a stationary scenario (what :func:`harness.fmu.runner.drive` runs)."""
        return Scenario(name=self.stem, duration=self.duration, output_step=self.output_step,
                        speed_rpm=Profile((0.0,), (self.speed_rpm,)), torque=Profile((0.0,), (self.torque_nm,)),
                        settle=self.settle, parameters=dict(self.parameters), source=self.stem)


@dataclass(frozen=True)
class Sweep:
    """A checked sweep file: the grid axes, the gearbox variants and the per-point settings."""

    name: str
    speeds_rpm: tuple[float, ...]
    torques_nm: tuple[float, ...]
    gearboxes: tuple[Gearbox, ...]
    duration: float
    settle: float
    output_step: float
    channel: str = "test_ring_accel"
    time_series: bool = False
    parameters: dict[str, float] = field(default_factory=dict)
    description: str = ""
    source: str = "<string>"

    @property
    def size(self) -> int:
        return len(self.gearboxes) * len(self.speeds_rpm) * len(self.torques_nm)

    def fmu_of(self, gearbox: Gearbox, default_fmu: Path) -> Path:
        return gearbox.fmu if gearbox.fmu is not None else Path(default_fmu)

    def points(self, fmu_hashes: dict[Path, str], default_fmu: Path) -> list[SweepPoint]:
        """Every grid point (gearbox, then speed, then torque), the FMUs named by their content hash."""
        out = []
        for g in self.gearboxes:
            sha = fmu_hashes[self.fmu_of(g, default_fmu)]
            for rpm, tq in itertools.product(self.speeds_rpm, self.torques_nm):
                out.append(SweepPoint(g.name, rpm, tq, sha, {**self.parameters, **g.parameters}, self.duration,
                                      self.settle, self.output_step, self.channel, self.time_series))
        return out

    def scenarios(self) -> list[tuple[Gearbox, Scenario]]:
        """One scenario per gearbox at the grid's extreme inputs: what the FMU's limit checks take."""
        return [(g, Scenario(name=g.name, duration=self.duration, output_step=self.output_step,
                             speed_rpm=Profile((0.0, 1.0), (min(self.speeds_rpm), max(self.speeds_rpm))),
                             torque=Profile((0.0, 1.0), (min(self.torques_nm), max(self.torques_nm))),
                             settle=self.settle, parameters={**self.parameters, **g.parameters},
                             source=f"{self.source}: gearbox '{g.name}'"))
                for g in self.gearboxes]


def _parse_axis(source: str, data: object, name: str, limits: Limits) -> tuple[float, ...]:
    lo, hi, unit = limits.range_of(name)
    form = f"values = [...] or start, stop, count ({unit})"
    if not isinstance(data, dict):
        raise _fail(source, f"'{name}' must be a table with {form}, got {data!r}")
    unknown = sorted(set(data) - set(_AXIS_KEYS))
    if unknown:
        raise _fail(source, f"unknown key '{name}.{unknown[0]}'; valid keys in [{name}]: {', '.join(_AXIS_KEYS)}")
    if "values" in data:
        if set(data) != {"values"}:
            raise _fail(source, f"'{name}' needs either 'values' or start, stop, count, not both")
        raw = data["values"]
        if not isinstance(raw, list) or not raw:
            raise _fail(source, f"'{name}.values' must be a non-empty list of numbers ({unit}), got {raw!r}")
        for v in raw:
            if not _is_number(v) or not math.isfinite(v):
                raise _fail(source, f"'{name}.values' entry {v!r} must be a finite number in {lo:g} to {hi:g} {unit}")
        values = [float(v) for v in raw]
        if len(set(values)) != len(values):
            dup = next(v for v in values if values.count(v) > 1)
            raise _fail(source, f"'{name}.values' lists {dup!r} {unit} twice: grid points must be distinct")
    else:
        missing = [k for k in ("start", "stop", "count") if k not in data]
        if missing:
            raise _fail(source, f"'{name}' lacks '{name}.{missing[0]}': give {form}")
        start, stop, count = data["start"], data["stop"], data["count"]
        for key, v in (("start", start), ("stop", stop)):
            if not _is_number(v) or not math.isfinite(v):
                raise _fail(source, f"'{name}.{key}' must be a finite number in {lo:g} to {hi:g} {unit}, got {v!r}")
        if not isinstance(count, int) or isinstance(count, bool) or not 1 <= count <= MAX_POINTS:
            raise _fail(source, f"'{name}.count' must be an integer in 1 to {MAX_POINTS}, got {count!r}")
        if count > 1 and not stop > start:
            raise _fail(source, f"'{name}.stop' {stop!r} {unit} must be greater than '{name}.start' {start!r} {unit}")
        values = [float(v) for v in np.linspace(start, stop, count)] if count > 1 else [float(start)]
    raise_problems(_range_problems(source, name, tuple(values), limits))
    return tuple(sorted(values))


def _parse_gearboxes(source: str, data: object, base: Path) -> tuple[Gearbox, ...]:
    if not isinstance(data, list) or not data or not all(isinstance(g, dict) for g in data):
        raise _fail(source, f"'gearbox' must be an array of tables ([[gearbox]] with {', '.join(_GEARBOX_KEYS)})")
    out: list[Gearbox] = []
    for i, g in enumerate(data):
        where = f"gearbox[{i}]"
        unknown = sorted(set(g) - set(_GEARBOX_KEYS))
        if unknown:
            raise _fail(source, f"unknown key '{where}.{unknown[0]}'; valid keys in [[gearbox]]: "
                                f"{', '.join(_GEARBOX_KEYS)}")
        name = g.get("name")
        if not isinstance(name, str) or not _NAME_RE.match(name) or "__" in name:
            raise _fail(source, f"'{where}.name' must be letters, digits, '_', '-', '.' (no '__'), got {name!r}")
        if name in {x.name for x in out}:
            raise _fail(source, f"'{where}.name' {name!r} is used twice: gearbox names key the results")
        fmu = g.get("fmu")
        if fmu is not None:
            if not isinstance(fmu, str) or not fmu:
                raise _fail(source, f"'{where}.fmu' must be a path to an .fmu file, got {fmu!r}")
            fmu = (base / fmu).resolve()
            if not fmu.is_file():
                raise _fail(source, f"'{where}.fmu' {str(fmu)!r} does not exist")
        params = _parse_parameters(source, g.get("parameters", {}), f"{where}.parameters")
        out.append(Gearbox(name=name, fmu=fmu, parameters=params))
    return tuple(out)


def parse_sweep(data: dict, *, source: str = "<string>", limits: Limits = DEFAULT_LIMITS,
                base: Path | None = None, output_names: tuple[str, ...] | None = None) -> Sweep:
    """Check a decoded sweep TOML document and build the Sweep; raises ScenarioError.

    ``base``: directory gearbox FMU paths are relative to; ``output_names``: the FMU's outputs (the allowed
    ``channel`` values; None skips that check)."""
    name, description, duration, step = _parse_common(source, data, _TOP_KEYS, _REQUIRED_KEYS)
    settle = data.get("settle", duration / 3.0)
    if not _is_number(settle) or not math.isfinite(settle) or not 0 <= settle < duration:
        raise _fail(source, f"'settle' must be a number in [0, duration) = [0, {duration:g}) s, got {settle!r}")
    stage = output_names is not None and "test_ring_accel" not in output_names and "ring_accel" in output_names
    channel = data.get("channel", "ring_accel" if stage else "test_ring_accel")  # a single stage's FMU: its ring
    if not isinstance(channel, str) or (output_names is not None and channel not in output_names):
        allowed = ", ".join(output_names[:4]) + ", ..." if output_names else "an FMU output name"
        raise _fail(source, f"'channel' must be an output of the FMU ({allowed}), got {channel!r}")
    time_series = data.get("time_series", False)
    if not isinstance(time_series, bool):
        raise _fail(source, f"'time_series' must be true or false, got {time_series!r}")
    speeds = _parse_axis(source, data["speed"], "speed", limits)
    torques = _parse_axis(source, data["torque"], "torque", limits)
    # The spectrum needs one whole carrier revolution after settle: orders are then integer bins.
    from b2b_planetary.geometry.kinematics import RAD_S_PER_RPM, carrier_frequency

    slowest = speeds[0]
    if slowest <= 0:
        raise _fail(source, f"'speed' value {slowest!r} rpm: the order analysis needs speeds > 0 rpm")
    revolution = 1.0 / carrier_frequency(slowest * RAD_S_PER_RPM)
    if duration - settle < revolution:
        raise _fail(source, f"'duration' {duration:g} s leaves {duration - settle:g} s after 'settle' {settle:g} s, "
                            f"less than one carrier revolution ({revolution:.4g} s) at {slowest:g} rpm: allowed "
                            f"duration >= {settle + revolution:.4g} s")
    params = _parse_parameters(source, data.get("parameters", {}), "parameters")
    base = Path(base) if base is not None else Path.cwd()
    gearboxes = _parse_gearboxes(source, data["gearbox"], base) if "gearbox" in data else (Gearbox("default"),)
    sweep = Sweep(name=name, speeds_rpm=speeds, torques_nm=torques, gearboxes=gearboxes, duration=duration,
                  settle=float(settle), output_step=step, channel=channel, time_series=time_series,
                  parameters=params, description=description, source=source)
    if sweep.size > MAX_POINTS:
        raise _fail(source, f"the grid has {sweep.size} points: allowed at most {MAX_POINTS}")
    return sweep


def load_sweep(path: str | Path, limits: Limits = DEFAULT_LIMITS,
               output_names: tuple[str, ...] | None = None) -> Sweep:
    """Read and check a sweep file; raises ScenarioError naming the file (and line for syntax)."""
    path = Path(path)
    return parse_sweep(_read_toml(path, "sweep file"), source=str(path), limits=limits, base=path.resolve().parent,
                       output_names=output_names)


def bundled_sweeps() -> dict[str, Path]:
    """The sweep files shipped in harness/sweeps, by stem."""
    return {p.stem: p for p in sorted(SWEEP_DIR.glob("*.toml"))}
