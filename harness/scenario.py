"""Scenario files: what to simulate, read from TOML and checked before anything runs.

A scenario file holds::

    name = "runup"            # result file stem
    description = "..."       # optional, free text
    duration = 2.0            # s
    output_step = 1e-4        # s, the communication step
    settle = 0.3              # s, optional: start-up discarded before spectra (default 0.3,
                              # or half the duration if shorter)
    [speed]                   # motor speed in rpm: value = 1500.0, or table = [[t, rpm], ...]
    value = 1500.0
    [torque]                  # arm torque in N·m: value = 100.0, or table = [[t, N·m], ...]
    value = 100.0
    [parameters]              # optional: FMU parameters by name (start values), e.g. damping
    # rayleigh_stiffness = 5e-5
    gearbox = "my-rig.toml"   # optional (a top-level key, before the tables): a gearbox description
                              # file, relative to the scenario file; the run uses an FMU built for it

Every mistake raises :class:`ScenarioError` with a one-line message naming the file and the field.

Layer: base (what the jobs share). Uses: nothing of the harness; b2b_planetary (gearbox); numpy.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = [
    "ScenarioError",
    "raise_problems",
    "Limits",
    "Profile",
    "Scenario",
    "DEFAULT_LIMITS",
    "load_scenario",
    "parse_scenario",
    "bundled_scenarios",
]

SCENARIO_DIR = Path(__file__).resolve().parent / "scenarios"

_TOP_KEYS = ("name", "description", "duration", "output_step", "settle", "speed", "torque", "parameters", "gearbox")
_REQUIRED_KEYS = ("name", "duration", "output_step", "speed", "torque")
_PROFILE_KEYS = ("value", "table")
_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


class ScenarioError(ValueError):
    """A scenario that cannot run; the message is one line, fit to show to the user as is."""


@dataclass(frozen=True)
class Limits:
    """Allowed input ranges (inclusive): speed in rpm, torque in N·m."""

    speed_min: float = 0.0
    speed_max: float = 5000.0
    torque_min: float = 0.0
    torque_max: float = 2000.0
    source: str = "harness defaults"

    def range_of(self, field_name: str) -> tuple[float, float, str]:
        """(min, max, unit) of ``speed`` or ``torque``."""
        if field_name == "speed":
            return self.speed_min, self.speed_max, "rpm"
        return self.torque_min, self.torque_max, "N·m"


DEFAULT_LIMITS = Limits()


@dataclass(frozen=True)
class Profile:
    """A piecewise-linear input: times (s) and values (rpm or N·m); a constant has one row."""

    times: tuple[float, ...]
    values: tuple[float, ...]

    @property
    def is_constant(self) -> bool:
        return len(set(self.values)) == 1

    def at(self, t: np.ndarray | float) -> np.ndarray:
        """Value at time(s) t, linear between rows, held before the first and after the last."""
        return np.interp(t, self.times, self.values)


@dataclass(frozen=True)
class Scenario:
    """One simulation: inputs as profiles over time, the output grid, and FMU parameters."""

    name: str
    duration: float
    output_step: float
    speed_rpm: Profile
    torque: Profile
    settle: float = 0.3
    description: str = ""
    parameters: dict[str, float] = field(default_factory=dict)
    source: str = "<string>"
    #: The gearbox description file the scenario runs (None: the FMU's own, the paper's rig by default).
    gearbox: Path | None = None

    @property
    def n_steps(self) -> int:
        """Communication steps in the run (the CSV has n_steps + 1 rows)."""
        return int(round(self.duration / self.output_step))

    def time_grid(self) -> np.ndarray:
        """Output times (s): 0, h, 2h, ..., duration."""
        return np.arange(self.n_steps + 1) * self.output_step

    def range_problems(self, limits: Limits) -> list[str]:
        """One line per input value outside the allowed range of ``limits`` (empty: all inside)."""
        return [p for name, profile in (("speed", self.speed_rpm), ("torque", self.torque))
                for p in _range_problems(self.source, name, profile.values, limits)]

    def check_limits(self, limits: Limits) -> None:
        """Raise ScenarioError (one line, every value listed) when an input leaves the range of ``limits``."""
        raise_problems(self.range_problems(limits))


def raise_problems(problems: list[str]) -> None:
    """ScenarioError listing every problem on one line (none: return)."""
    if problems:
        head = f"{len(problems)} problems: " if len(problems) > 1 else ""
        raise ScenarioError(head + "; ".join(problems))


def _fail(source: str, message: str) -> ScenarioError:
    return ScenarioError(f"{source}: {message}")


def _is_number(x: object) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _positive(source: str, data: dict, key: str, *, unit: str = "s") -> float:
    value = data[key]
    if not _is_number(value) or not math.isfinite(value) or value <= 0:
        raise _fail(source, f"'{key}' must be a finite number > 0 ({unit}), got {value!r}")
    return float(value)


def _range_problems(source: str, name: str, values: tuple[float, ...], limits: Limits) -> list[str]:
    lo, hi, unit = limits.range_of(name)
    return [f"{source}: '{name}' value {v!r} {unit} is out of range: allowed {lo:g} to {hi:g} {unit} "
            f"({limits.source})" for v in values if not lo <= v <= hi]


def _parse_profile(source: str, data: object, name: str, limits: Limits, duration: float) -> Profile:
    lo, hi, unit = limits.range_of(name)
    if not isinstance(data, dict):
        raise _fail(source, f"'{name}' must be a table with 'value' or 'table' ({unit}), got {data!r}")
    unknown = sorted(set(data) - set(_PROFILE_KEYS))
    if unknown:
        raise _fail(source, f"unknown key '{name}.{unknown[0]}'; valid keys in [{name}]: value, table")
    if ("value" in data) == ("table" in data):
        raise _fail(source, f"'{name}' needs exactly one of 'value' or 'table' ({unit})")
    if "value" in data:
        v = data["value"]
        if not _is_number(v) or not math.isfinite(v):
            raise _fail(
                source, f"'{name}.value' must be a finite number in {lo:g} to {hi:g} {unit}, got {v!r}"
            )
        values: tuple[float, ...] = (float(v),)
        times: tuple[float, ...] = (0.0,)
    else:
        rows = data["table"]
        if not isinstance(rows, list) or not rows:
            raise _fail(source, f"'{name}.table' must be a non-empty list of [t, {unit}] rows")
        times_l, values_l = [], []
        for i, row in enumerate(rows):
            if (
                not isinstance(row, list)
                or len(row) != 2
                or not all(_is_number(x) and math.isfinite(x) for x in row)
            ):
                raise _fail(
                    source,
                    f"'{name}.table' row {i} must be [t, {unit}] with two finite numbers "
                    f"(t >= 0 s, value in {lo:g} to {hi:g} {unit}), got {row!r}",
                )
            times_l.append(float(row[0]))
            values_l.append(float(row[1]))
        if times_l[0] < 0:
            raise _fail(
                source, f"'{name}.table' time {times_l[0]!r} s is negative: allowed 0 to {duration:g} s"
            )
        for i in range(1, len(times_l)):
            if not times_l[i] > times_l[i - 1]:
                raise _fail(
                    source,
                    f"'{name}.table' is not sorted: row {i} time {times_l[i]!r} s must be greater than "
                    f"row {i - 1} time {times_l[i - 1]!r} s (strictly increasing)",
                )
        times, values = tuple(times_l), tuple(values_l)
    return Profile(times=times, values=values)


def _parse_common(source: str, data: dict, top_keys: tuple[str, ...], required_keys: tuple[str, ...]
                  ) -> tuple[str, str, float, float]:
    """The keys scenario and sweep files share: (name, description, duration s, output_step s)."""
    unknown = sorted(set(data) - set(top_keys))
    if unknown:
        raise _fail(source, f"unknown key '{unknown[0]}'; valid keys: {', '.join(top_keys)}")
    missing = [k for k in required_keys if k not in data]
    if missing:
        raise _fail(source, f"missing key '{missing[0]}'; required keys: {', '.join(required_keys)}")
    name = data["name"]
    if not isinstance(name, str) or not _NAME_RE.match(name):
        raise _fail(source, f"'name' must be a file stem of letters, digits, '_', '-', '.', got {name!r}")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise _fail(source, f"'description' must be a string, got {description!r}")
    duration = _positive(source, data, "duration")
    step = _positive(source, data, "output_step")
    if step > duration:
        raise _fail(source, f"'output_step' {step!r} s must not exceed 'duration' {duration!r} s")
    n = duration / step
    if abs(n - round(n)) > 1e-6 * n:
        raise _fail(source, f"'duration' {duration!r} s must be a whole number of 'output_step' {step!r} s")
    return name, description.strip(), duration, step


def _parse_parameters(source: str, data: object, where: str = "parameters") -> dict[str, float]:
    """A table of FMU parameters (name = finite number); ``where`` names it in the error line."""
    if not isinstance(data, dict):
        raise _fail(source, f"'{where}' must be a table of name = number, got {data!r}")
    for key, value in data.items():
        if not _is_number(value) or not math.isfinite(value):
            raise _fail(source, f"'{where}.{key}' must be a finite number, got {value!r}")
    return {k: float(v) for k, v in data.items()}


def _parse_gearbox(source: str, value: object) -> Path:
    """The gearbox file a scenario names (relative to the scenario file), checked now: a wrong file fails
    before anything is built or run, with the description file's own one-line message."""
    if not isinstance(value, str) or not value.endswith(".toml"):
        raise _fail(source, f"'gearbox' must be the path of a gearbox description file (.toml), got {value!r}")
    path = Path(value)
    if not path.is_absolute() and not source.startswith("<"):
        path = Path(source).parent / path
    from b2b_planetary.gearbox.gearbox_file import GearboxFileError, load_gearbox

    try:
        load_gearbox(path)
    except GearboxFileError as exc:
        raise _fail(source, f"'gearbox': {exc}") from None
    return path.resolve()


def parse_scenario(data: dict, *, source: str = "<string>", limits: Limits | None = DEFAULT_LIMITS) -> Scenario:
    """Check a decoded TOML document and build the Scenario; raises ScenarioError. ``limits``: the input
    ranges to check too (None: none here, the caller checks the FMU's, harness.fmu.checks)."""
    name, description, duration, step = _parse_common(source, data, _TOP_KEYS, _REQUIRED_KEYS)
    # Default settle: 0.3 s, or half a short run (so a 0.05 s smoke test still parses).
    settle = data.get("settle", min(0.3, 0.5 * duration))
    if not _is_number(settle) or not math.isfinite(settle) or not 0 <= settle < duration:
        raise _fail(source, f"'settle' must be a number in [0, duration) s, got {settle!r}")
    params = _parse_parameters(source, data.get("parameters", {}))
    gearbox = _parse_gearbox(source, data["gearbox"]) if "gearbox" in data else None
    shown = limits if limits is not None else DEFAULT_LIMITS  # the ranges the messages quote
    scenario = Scenario(
        name=name,
        description=description,
        duration=duration,
        output_step=step,
        settle=float(settle),
        speed_rpm=_parse_profile(source, data["speed"], "speed", shown, duration),
        torque=_parse_profile(source, data["torque"], "torque", shown, duration),
        parameters=params,
        source=source,
        gearbox=gearbox,
    )
    if limits is not None:
        scenario.check_limits(limits)
    return scenario


def _read_toml(path: Path, what: str) -> dict:
    """The decoded TOML file ``path``; ScenarioError naming the file (and line for syntax)."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read {what}: {exc.strerror or exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        if "line" not in msg:  # e.g. "(at end of document)": say which line that is
            msg += f" (line {max(1, text.count(chr(10)) + (0 if text.endswith(chr(10)) else 1))})"
        raise ScenarioError(f"{path}: malformed TOML: {msg}") from None
    return data


def load_scenario(path: str | Path, limits: Limits | None = DEFAULT_LIMITS) -> Scenario:
    """Read and check a scenario file (input ranges against ``limits``, None: not here); raises ScenarioError
    naming the file (and line for syntax)."""
    path = Path(path)
    return parse_scenario(_read_toml(path, "scenario file"), source=str(path), limits=limits)


def bundled_scenarios() -> dict[str, Path]:
    """The scenario files shipped in harness/scenarios, by stem."""
    return {p.stem: p for p in sorted(SCENARIO_DIR.glob("*.toml"))}
