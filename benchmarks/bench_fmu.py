"""FMU cost per communication step: the library against the FMU in five masters, and the masters' floor.

Layer: benchmark (a client of the FMU, the library and the test tools; nothing imports it). Uses: b2b_planetary
(public API), build_fmu (build), the test helpers in tests/ (fmu_fixtures, native_masters, native_cosim) and
floor_fmu/build_floor; fmpy, libcosimpy, numpy.

One run is 1 s of simulated time at a 1e-4 s communication step (10 000 steps) at 1500 rpm and
100 N·m held constant; every master sets both inputs (motor_speed, arm_torque) before each step
and reads three outputs (test_ring_accel, reaction_ring_accel, carrier_speed) after it. Measured,
as wall time per step (µs), best of ``--repeat`` rounds run round-robin in this one invocation
(the machine is shared and noisy, so every case sees the same conditions):

1. the library: ``b2b_planetary.simulate`` on the mesh table shipped in the FMU (after a warm-up;
   includes its static-equilibrium start), and the per-step API ``Solver.step`` in a Python loop;
2. the FMU in the project's C master (``tests/native/c_master.c``, script ``run``): no Python in
   the process except what the FMU starts itself;
3. the FMU in OSP libcosim's C API (``tests/native/cosim_master.c`` with ``--override``, so that
   libcosim sets both inputs before every step): libcosim's default pool (one worker thread on
   this 2-core machine: a thread hand-off per step) and ``--threads 0`` (FMU on the main thread);
4. the FMU in fmpy: an ``FMU2Slave`` loop of setReal, doStep, getReal; nothing of the
   project is imported before the FMU (the worker imports nothing of it);
5. the FMU in libcosimpy: ``simulate_until`` (libcosim steps n - 1 times in C++; an override
   manipulator re-applies the inputs before each step, and a last-value observer, which reads
   every variable after each step, is read once at the end) and a Python step loop (override
   set, ``step(1)``, three values read from the observer per step); the first step, which also
   initializes the FMU, is not timed (as in cosim_master); libcosim's default thread pool;
6. the same masters on the Floor FMU (``benchmarks/floor_fmu``: 1 input set, 1 output read per
   step): what a master costs per step with an FMU that computes nothing;
7. ``--stock``: the pythonfmu FMU (``--runtime python``: pythonfmu's own export binary, its slave stepping
   the same C run time through ctypes) in fmpy and libcosimpy (C masters cannot load it).

Every master run is its own subprocess: the C programs, and the Python masters too (one process
per run, each holding one FMU's state). The final outputs of each FMU run are compared with the
library's (column "check": largest relative difference of the three outputs at t = 1 s; for
libcosim, with the library run on libcosim's integer-nanosecond grid). Also printed: the spread
of the runs, ratios paired per round (less sensitive to drift), the library's static-equilibrium
start (part of ``simulate``'s time, not of the FMU's timed loop), libcosim's thread hand-off, and
fmpy's cost per call on the FMU and the Floor, each call alone and inside the step loop.

Goals: C master: FMU <= 1.2 x the library and overhead (FMU - library) <= 1 µs per step;
fmpy: FMU / library <= 2.0 and overhead within 2 µs of the Floor FMU's per-step time in fmpy.
The last line is (one line; ratios against ``simulate``'s wall time per step, 3 significant digits)
``c_master_over_library=<r> fmpy_over_library=<r> us_per_step_c=<x> us_per_step_fmpy=<x>
floor_us_per_step_c=<x> floor_us_per_step_fmpy=<x>``.

Usage::

    python benchmarks/bench_fmu.py [--fmu dist/BackToBackPlanetary.fmu] [--tables ltca|analytic]
                                   [--repeat 3] [--stock]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

# Only the standard library at module level: the Python-master workers run this file too, and
# must not have the project loaded before the FMU.

ROOT = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent
T_END, H = 1.0, 1e-4
N_STEPS = round(T_END / H)
MOTOR_SPEED = 1500.0 * math.pi / 30.0  # rad/s
ARM_TORQUE = 100.0  # N·m
B2B_INPUTS = {"motor_speed": MOTOR_SPEED, "arm_torque": ARM_TORQUE}
B2B_OUTPUTS = ("test_ring_accel", "reaction_ring_accel", "carrier_speed")
FLOOR_INPUTS = {"u": 1.0}
FLOOR_OUTPUTS = ("y",)
GOAL_C_RATIO, GOAL_C_OVERHEAD_US = 1.2, 1.0
GOAL_FMPY_RATIO, GOAL_FMPY_OVER_FLOOR_US = 2.0, 2.0
WORKER_TIMEOUT_S = 900.0


@dataclass
class Fmu:
    """An FMU under test, unzipped, with what the masters need to drive it."""

    label: str  # "fmu", "floor" or "stock"
    path: Path
    unzipped: Path
    model_identifier: str
    guid: str
    vrs: dict[str, int]
    inputs: dict[str, float]
    outputs: tuple[str, ...]

    @property
    def in_vrs(self) -> list[int]:
        """Value references of the inputs, in ``inputs`` order."""
        return [self.vrs[n] for n in self.inputs]

    @property
    def out_vrs(self) -> list[int]:
        """Value references of the outputs, in ``outputs`` order."""
        return [self.vrs[n] for n in self.outputs]

    def spec(self) -> dict:
        """What a worker subprocess needs (JSON-serialisable)."""
        return {"fmu": str(self.path), "unzipped": str(self.unzipped), "model_identifier": self.model_identifier,
                "guid": self.guid, "in_vrs": self.in_vrs, "in_values": list(self.inputs.values()),
                "out_vrs": self.out_vrs, "n": N_STEPS, "h": H}


def open_fmu(label: str, path: Path, unzip_to: Path, inputs: dict[str, float], outputs: tuple[str, ...]) -> Fmu:
    """Unzip ``path`` into ``unzip_to`` and read its modelDescription."""
    with zipfile.ZipFile(path) as z:
        z.extractall(unzip_to)
    root = ET.parse(unzip_to / "modelDescription.xml").getroot()
    cs = root.find("CoSimulation")
    if cs is None:
        raise RuntimeError(f"{path}: not a Co-Simulation FMU")
    vrs = {sv.get("name", ""): int(sv.get("valueReference", "-1")) for sv in root.iter("ScalarVariable")}
    return Fmu(label, path, unzip_to, cs.get("modelIdentifier", ""), root.get("guid", ""), vrs, inputs, outputs)


@dataclass
class Result:
    """Best-of-N per-step time of one case, plus what the runs said."""

    us: list[float] = field(default_factory=list)
    final: list[float] | None = None  # outputs at t = T_END, for the check against the library
    setup_s: list[float] = field(default_factory=list)  # instantiate + initialize (where measured)
    notes: set[str] = field(default_factory=set)
    extra: dict = field(default_factory=dict)

    @property
    def best(self) -> float:
        """Smallest per-step time (µs) of the runs; nan when none succeeded."""
        return min(self.us) if self.us else math.nan


# -- Python-master workers (run as ``bench_fmu.py --worker KIND SPEC``) -------------------------------


def _time_calls(fn: Callable[[int], object], n: int) -> float:
    """µs per call of ``fn(k)`` over k = 0..n-1 (loop overhead included, as in a master)."""
    t0 = time.perf_counter()
    for k in range(n):
        fn(k)
    return (time.perf_counter() - t0) / n * 1e6


def worker_fmpy(spec: dict) -> dict:
    """fmpy FMU2Slave: timed loop of setReal, doStep, getReal; optionally per-call costs."""
    from fmpy.fmi2 import FMU2Slave

    n, h = spec["n"], spec["h"]
    in_vrs, in_values, out_vrs = spec["in_vrs"], spec["in_values"], spec["out_vrs"]
    t0 = time.perf_counter()
    slave = FMU2Slave(guid=spec["guid"], unzipDirectory=spec["unzipped"], modelIdentifier=spec["model_identifier"],
                      instanceName="bench")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    setup_s = time.perf_counter() - t0
    values: list[float] = []
    t0 = time.perf_counter()
    for k in range(n):
        t = k * h
        slave.setReal(in_vrs, in_values)
        # Each step is the difference of two communication points, as fmpy's own simulate_fmu does.
        slave.doStep(t, (k + 1) * h - t)
        values = slave.getReal(out_vrs)
    us = (time.perf_counter() - t0) / n * 1e6
    result = {"us": us, "final": values, "setup_s": setup_s}
    if spec.get("calls"):
        result["calls"] = _fmpy_call_costs(slave, spec, n)
    slave.terminate()
    slave.freeInstance()
    return result


def _fmpy_call_costs(slave, spec: dict, n: int) -> dict[str, float]:
    """µs per call, each call type in a loop of its own ("alone") and inside the set/step/get loop
    ("in loop", each call timed on its own): fmpy's API (lists in, list out), and the ctypes
    functions fmpy loaded, called with prebuilt arrays."""
    import ctypes

    h = spec["h"]
    in_vrs, in_values, out_vrs = spec["in_vrs"], spec["in_values"], spec["out_vrs"]
    c_in_vrs = (ctypes.c_uint * len(in_vrs))(*in_vrs)
    c_in = (ctypes.c_double * len(in_vrs))(*in_values)
    c_out_vrs = (ctypes.c_uint * len(out_vrs))(*out_vrs)
    c_out = (ctypes.c_double * len(out_vrs))()
    comp, dll = slave.component, slave.dll
    # fmpy gave these ctypes functions their argtypes/restype when it loaded the library.
    set_real, do_step, get_real = dll.fmi2SetReal, dll.fmi2DoStep, dll.fmi2GetReal
    n_in, n_out = len(in_vrs), len(out_vrs)
    clock = [n * h]  # the FMU is at T_END after the timed loop; every stepping loop goes on from there

    def steps(call: Callable[[float], object]) -> Callable[[int], object]:
        t0 = clock[0]
        clock[0] += n * h
        return lambda k: call(t0 + k * h)

    def in_loop(api: bool) -> dict[str, float]:
        """The set/step/get loop with every call timed by itself (the clock reads cost ~0.1 µs)."""
        if api:
            set_fn = lambda: slave.setReal(in_vrs, in_values)  # noqa: E731
            step_fn = lambda t: slave.doStep(t, h)  # noqa: E731
            get_fn = lambda: slave.getReal(out_vrs)  # noqa: E731
        else:
            set_fn = lambda: set_real(comp, c_in_vrs, n_in, c_in)  # noqa: E731
            step_fn = lambda t: do_step(comp, t, h, 1)  # noqa: E731
            get_fn = lambda: get_real(comp, c_out_vrs, n_out, c_out)  # noqa: E731
        pc, t_set, t_step, t_get = time.perf_counter, 0.0, 0.0, 0.0
        t0 = clock[0]
        clock[0] += n * h
        for k in range(n):
            a = pc()
            set_fn()
            b = pc()
            step_fn(t0 + k * h)
            c = pc()
            get_fn()
            d = pc()
            t_set, t_step, t_get = t_set + b - a, t_step + c - b, t_get + d - c
        kind = "fmpy" if api else "ctypes"
        return {f"{kind} setReal|in loop": t_set / n * 1e6, f"{kind} doStep|in loop": t_step / n * 1e6,
                f"{kind} getReal|in loop": t_get / n * 1e6}

    costs: dict[str, float] = {}
    for _ in range(3):  # short loops on a noisy machine: the fastest of three
        for key, fn in (
            ("fmpy setReal|alone", lambda k: slave.setReal(in_vrs, in_values)),
            ("fmpy getReal|alone", lambda k: slave.getReal(out_vrs)),
            ("fmpy doStep|alone", steps(lambda t: slave.doStep(t, h))),
            ("ctypes setReal|alone", lambda k: set_real(comp, c_in_vrs, n_in, c_in)),
            ("ctypes getReal|alone", lambda k: get_real(comp, c_out_vrs, n_out, c_out)),
            ("ctypes doStep|alone", steps(lambda t: do_step(comp, t, h, 1))),
            ("empty Python loop|alone", lambda k: None),
        ):
            costs[key] = min(_time_calls(fn, n), costs.get(key, math.inf))
        for api in (True, False):
            for key, value in in_loop(api).items():
                costs[key] = min(value, costs.get(key, math.inf))
    return costs


def worker_libcosimpy(spec: dict, loop: bool) -> dict:
    """libcosimpy: one execution; ``loop`` False = simulate_until, True = a Python step loop."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    n, h = spec["n"], spec["h"]
    in_vrs, in_values, out_vrs = spec["in_vrs"], spec["in_values"], spec["out_vrs"]
    log_output_level(CosimLogLevel.ERROR)
    step_ns = round(h * 1e9)
    t0 = time.perf_counter()
    ex = CosimExecution.from_step_size(step_ns)
    idx = ex.add_local_slave(CosimLocalSlave(fmu_path=spec["fmu"], instance_name="bench"))
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    override = CosimManipulator.create_override()
    ex.add_manipulator(override)
    for vr, value in zip(in_vrs, in_values, strict=True):
        ex.real_initial_value(idx, vr, value)
    # The override is re-applied (fmi2SetReal) by libcosim before every step.
    if not override.slave_real_values(idx, in_vrs, in_values):
        raise RuntimeError("libcosimpy: override of the inputs failed")
    if not ex.step(1):  # initialization happens inside the first step: not timed
        raise RuntimeError("libcosimpy: first step failed")
    setup_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    if loop:
        for _ in range(n - 1):
            override.slave_real_values(idx, in_vrs, in_values)
            if not ex.step(1):
                raise RuntimeError("libcosimpy: step failed")
            observer.last_real_values(idx, out_vrs)
    elif not ex.simulate_until(n * step_ns):
        raise RuntimeError("libcosimpy: simulate_until failed")
    us = (time.perf_counter() - t0) / (n - 1) * 1e6
    steps = round(ex.status().current_time / step_ns)
    if steps != n:
        raise RuntimeError(f"libcosimpy: {steps} steps done, expected {n}")
    return {"us": us, "final": list(observer.last_real_values(idx, out_vrs)), "setup_s": setup_s}


WORKERS: dict[str, Callable[[dict], dict]] = {
    "fmpy": worker_fmpy,
    "libcosimpy-until": lambda spec: worker_libcosimpy(spec, loop=False),
    "libcosimpy-loop": lambda spec: worker_libcosimpy(spec, loop=True),
}


def run_worker(kind: str, spec: dict) -> dict:
    """Run a Python master in a fresh interpreter; its RESULT line (``error`` and ``exit`` filled in)."""
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", kind, json.dumps(spec)]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=WORKER_TIMEOUT_S, cwd=str(HERE))
    except subprocess.TimeoutExpired:
        return {"error": f"timeout after {WORKER_TIMEOUT_S:g} s"}
    for line in proc.stdout.splitlines():
        if line.startswith("RESULT "):
            result = json.loads(line[len("RESULT "):])
            result["exit"] = proc.returncode
            return result
    tail = (proc.stdout + proc.stderr).strip().splitlines()[-3:]
    return {"error": f"exit {proc.returncode}: " + " | ".join(tail)}


# -- the cases -------------------------------------------------------------------------------------


class Library:
    """The library on the FMU's mesh table: ``simulate`` and the per-step ``Solver.step`` loop."""

    def __init__(self, fmu_path: Path) -> None:
        import numpy as np
        from fmu_fixtures import library_solver_with_fmu_table

        import b2b_planetary

        self._b2b = b2b_planetary
        self.solver = library_solver_with_fmu_table(fmu_path)
        self._out = np.zeros(len(b2b_planetary.OUTPUT_NAMES))
        # Warm-up: the run time library's load (ctypes) and first-call costs stay out of the timings.
        b2b_planetary.simulate(10 * H, MOTOR_SPEED, ARM_TORQUE, H, solver=self.solver)
        self.step_loop()

    def simulate(self) -> dict:
        """``simulate`` per step, and (``start_us``) its static-equilibrium start timed on its own."""
        t0 = time.perf_counter()
        self.solver.initial_state(MOTOR_SPEED, ARM_TORQUE)  # what simulate does first, timed alone
        start_us = (time.perf_counter() - t0) * 1e6
        t0 = time.perf_counter()
        res = self._b2b.simulate(T_END, MOTOR_SPEED, ARM_TORQUE, H, solver=self.solver)
        us = (time.perf_counter() - t0) / N_STEPS * 1e6
        return {"us": us, "final": [float(res[name][-1]) for name in B2B_OUTPUTS], "start_us": start_us}

    def final_on_libcosim_grid(self) -> list[float]:
        """Outputs at T_END on libcosim's grid: communication points k * step_ns / 1e9 (integer ns)."""
        import numpy as np

        step_ns = round(H * 1e9)
        grid = np.array([k * step_ns / 1e9 for k in range(N_STEPS + 1)])
        res = self.solver.run(grid, np.full(grid.shape, MOTOR_SPEED), np.full(grid.shape, ARM_TORQUE))
        return [float(res[name][-1]) for name in B2B_OUTPUTS]

    def step_loop(self) -> dict:
        """A Python loop of ``Solver.step`` (the per-step API) from the initial state (not timed)."""
        state = self.solver.initial_state(MOTOR_SPEED, ARM_TORQUE)
        step, out = self.solver.step, self._out
        t0 = time.perf_counter()
        for k in range(N_STEPS):
            step(state, MOTOR_SPEED, ARM_TORQUE, (k + 1) * H, out)
        return {"us": (time.perf_counter() - t0) / N_STEPS * 1e6}


def c_master_case(exe: Path, fmu: Fmu) -> dict:
    """The project's C master: ``run`` of N_STEPS with the inputs set before each step."""
    from native_masters import run_c_master

    sets = " ".join(f"{fmu.vrs[name]} {value!r}" for name, value in fmu.inputs.items())
    outs = ",".join(str(vr) for vr in fmu.out_vrs)
    script = "\n".join([
        "instantiate bench 0", "setup 0 none", "enter_init", "exit_init",
        f"run {T_END!r} {H!r} - {outs} SET {sets}",
        "get " + " ".join(str(vr) for vr in fmu.out_vrs), "terminate", "free", "",
    ])
    proc = run_c_master(exe, fmu.unzipped, fmu.model_identifier, fmu.guid, script, timeout=WORKER_TIMEOUT_S)
    us, final = None, None
    for line in proc.stdout.splitlines():
        if line.startswith("run -> OK") and "us_per_step=" in line:
            us = float(line.split("us_per_step=")[1].split()[0])
        elif line.startswith("get -> OK"):
            final = [float(v) for v in line.split()[3:]]
    if proc.returncode != 0 or us is None:
        tail = (proc.stdout + proc.stderr).strip().splitlines()[-3:]
        return {"error": f"exit {proc.returncode}: " + " | ".join(tail)}
    return {"us": us, "final": final}


def cosim_master_case(exe: Path, fmu: Fmu, threads: int | None, csv: Path) -> dict:
    """libcosim's C API: --override (inputs set before every step); ``threads`` None = default pool."""
    from native_cosim import read_csv, run_cosim_master

    extra = ["--override"] + ([] if threads is None else ["--threads", str(threads)])
    proc = run_cosim_master(exe, fmu.path, T_END, H, list(fmu.outputs), fmu.inputs, csv, timeout=WORKER_TIMEOUT_S,
                            extra_args=extra)
    us = None
    for line in proc.stdout.splitlines():
        if line.startswith("cosim_master -> OK") and "us_per_step=" in line:
            us = float(line.split("us_per_step=")[1].split()[0])
    if proc.returncode != 0 or us is None:
        tail = (proc.stdout + proc.stderr).strip().splitlines()[-3:]
        return {"error": f"exit {proc.returncode}: " + " | ".join(tail)}
    data = read_csv(csv)
    return {"us": us, "final": [float(data[name][-1]) for name in fmu.outputs]}


@dataclass
class Case:
    """One row of the table: a master (or the library) on an FMU."""

    name: str
    master: str  # pairs a row with the same master's Floor row ("" = the library)
    fmu: str  # "library", "fmu", "floor" or "stock"
    run: Callable[[], dict]
    result: Result = field(default_factory=Result)


def sig3(x: float) -> str:
    """``x`` with 3 significant digits, never in exponent notation."""
    if not math.isfinite(x) or x == 0.0:
        return f"{x:g}"
    digits = 2 - math.floor(math.log10(abs(x)))
    value = round(x, digits)
    if value != 0.0 and math.floor(math.log10(abs(value))) != 2 - digits:  # 9.996 -> 10.0: one digit fewer
        digits -= 1
        value = round(x, digits)
    return f"{value:.{max(digits, 0)}f}"


def _fmt(x: float, signed: bool = False) -> str:
    if not math.isfinite(x):
        return "-"
    return ("+" if signed and x >= 0 else "") + sig3(x)


@dataclass
class Setup:
    """Everything the rounds run on."""

    cases: list[Case]
    table: str
    library: Library


def build_cases(args: argparse.Namespace, tmp: Path) -> Setup:
    """Build / copy the FMUs, compile the masters, and list every case in round order."""
    for folder in (ROOT, ROOT / "tests", HERE / "floor_fmu"):  # build_fmu, the test tools, the Floor builder
        if str(folder) not in sys.path:
            sys.path.insert(0, str(folder))
    from build_floor import build_floor_fmu
    from native_cosim import compile_cosim_master
    from native_masters import compile_c_master

    from build_fmu import build

    if args.fmu is not None:  # a copy: library_solver_with_fmu_table writes the table beside the FMU
        fmu_path = Path(shutil.copyfile(args.fmu, tmp / "BackToBackPlanetary.fmu"))
    else:
        print(f"building the FMU (tables {args.tables}) ...", file=sys.stderr, flush=True)
        fmu_path = build(tmp / "BackToBackPlanetary.fmu", tables=args.tables)
    fmu = open_fmu("fmu", fmu_path, tmp / "fmu", B2B_INPUTS, B2B_OUTPUTS)
    floor = open_fmu("floor", build_floor_fmu(tmp / "Floor.fmu"), tmp / "floor", FLOOR_INPUTS, FLOOR_OUTPUTS)
    c_master = compile_c_master(tmp / "bin")
    cosim_master = compile_cosim_master(tmp / "bin")
    library = Library(fmu_path)
    with zipfile.ZipFile(fmu_path) as z:
        info = json.loads(z.read("resources/build_info.json")) if "resources/build_info.json" in z.namelist() else {}
    table = f"{library.solver.mesh_law.name} (binary: {info.get('binary', {}).get('linux64', '?')})"

    cases = [
        Case("library simulate", "", "library", library.simulate),
        Case("library Solver.step loop", "", "library", library.step_loop),
    ]

    def native_rows(target: Fmu, suffix: str) -> list[Case]:
        csv = tmp / f"cosim_{target.label}.csv"
        return [
            Case(f"C master run{suffix}", "c", target.label, lambda: c_master_case(c_master, target)),
            Case(f"cosim_master, 1 worker thread{suffix}", "cosim1", target.label,
                 lambda: cosim_master_case(cosim_master, target, None, csv)),
            Case(f"cosim_master --threads 0{suffix}", "cosim0", target.label,
                 lambda: cosim_master_case(cosim_master, target, 0, csv)),
        ]

    def python_rows(target: Fmu, suffix: str) -> list[Case]:
        spec = target.spec()
        fmpy_spec = {**spec, "calls": target.label in ("fmu", "floor")}  # where fmpy's time goes
        return [
            Case(f"fmpy FMU2Slave loop{suffix}", "fmpy", target.label, lambda: run_worker("fmpy", fmpy_spec)),
            Case(f"libcosimpy simulate_until{suffix}", "lcp-until", target.label,
                 lambda: run_worker("libcosimpy-until", spec)),
            Case(f"libcosimpy step loop{suffix}", "lcp-loop", target.label,
                 lambda: run_worker("libcosimpy-loop", spec)),
        ]

    cases += native_rows(fmu, "") + python_rows(fmu, "")
    if args.stock:
        if args.fmu is not None:
            print("note: --stock builds its FMU from this checkout (--tables), not from --fmu", file=sys.stderr)
        print(f"building the stock-binary FMU (tables {args.tables}) ...", file=sys.stderr, flush=True)
        stock_path = build(tmp / "stock" / "BackToBackPlanetary.fmu", tables=args.tables, runtime="python")
        stock = open_fmu("stock", stock_path, tmp / "stock_unzipped", B2B_INPUTS, B2B_OUTPUTS)
        cases += python_rows(stock, " [stock]")
    cases += native_rows(floor, " [Floor]") + python_rows(floor, " [Floor]")
    return Setup(cases, table, library)


def run_rounds(cases: list[Case], repeat: int) -> None:
    """``repeat`` rounds, each running every case once, in order (round-robin: drift hits all alike)."""
    for r in range(repeat):
        print(f"round {r + 1}/{repeat}: {len(cases)} cases ...", file=sys.stderr, flush=True)
        for case in cases:
            out = case.run()
            res = case.result
            if "error" in out:
                res.notes.add(out["error"])
                continue
            res.us.append(float(out["us"]))
            if out.get("final") is not None:
                res.final = [float(v) for v in out["final"]]
            if "setup_s" in out:
                res.setup_s.append(float(out["setup_s"]))
            if out.get("exit"):
                res.notes.add(f"the worker process exited with status {out['exit']} after reporting")
            if "start_us" in out:  # the library: its start and its stepping, per round
                res.extra.setdefault("start_us", []).append(float(out["start_us"]))
                res.extra.setdefault("stepping_us", []).append(float(out["us"]) - out["start_us"] / N_STEPS)
            for key, value in out.get("calls", {}).items():  # the fastest of each call
                res.extra.setdefault("calls", {})[key] = min(value, res.extra.get("calls", {}).get(key, math.inf))


def _check(final: list[float] | None, reference: list[float] | None) -> str:
    """Largest relative difference of the final outputs against the library's."""
    if final is None or reference is None or len(final) != len(reference):
        return "-"
    err = max(abs(a - b) / max(abs(b), 1e-300) for a, b in zip(final, reference, strict=True))
    return "0" if err == 0.0 else f"{err:.1e}"


def _median(values: list[float]) -> float:
    if not values:
        return math.nan
    v, mid = sorted(values), len(values) // 2
    return v[mid] if len(v) % 2 else (v[mid - 1] + v[mid]) / 2


def _per_round(lib: Result, *results: Result) -> list[tuple[float, ...]]:
    """The runs of ``lib`` and ``results`` round by round (empty when a run failed: rounds would not line up)."""
    if any(len(r.us) != len(lib.us) for r in results):
        return []
    return list(zip(lib.us, *(r.us for r in results), strict=True))


def _verdict(ok: bool) -> str:
    return "met" if ok else "MISSED"


def _print_table(setup: Setup, repeat: int, floors: dict[str, float]) -> None:
    """The table of every case: time per step, against the library and the Floor, the output check."""
    cases = setup.cases
    lib = {c.name: c.result for c in cases}["library simulate"]
    lib_us = lib.best
    lib_ns_final = setup.library.final_on_libcosim_grid()
    print(f"\nBackToBackPlanetary FMU, tables {setup.table}")
    print(f"{N_STEPS} communication steps of {H:g} s at 1500 rpm and {ARM_TORQUE:g} N.m; 2 inputs set before and "
          f"3 outputs read after\nevery step (Floor: 1 and 1); wall time per step in us, best of {repeat} rounds")
    head = (f"{'case':<40}{'us/step':>9}{'spread':>8}{'FMU/lib':>9}{'FMU-lib':>9}{'Floor':>8}{'-Floor':>8}"
            f"{'check':>9}{'setup s':>9}")
    print(head)
    print("-" * len(head))
    for c in cases:
        us = c.result.best
        model = c.fmu != "floor"
        ratio, overhead = (us / lib_us, us - lib_us) if model else (math.nan, math.nan)
        floor = floors.get(c.master, math.nan) if c.fmu in ("fmu", "stock") else math.nan
        setup_s = f"{min(c.result.setup_s):.2f}" if c.result.setup_s else "-"
        reference = lib_ns_final if c.master.startswith(("cosim", "lcp")) else lib.final
        check = "ref" if c.name == "library simulate" else _check(c.result.final, reference) if model else "-"
        spread = f"{(max(c.result.us) / us - 1) * 100:.0f}%" if len(c.result.us) > 1 else "-"
        print(f"{c.name:<40}{_fmt(us):>9}{spread:>8}{_fmt(ratio):>9}{_fmt(overhead, True):>9}{_fmt(floor):>8}"
              f"{_fmt(overhead - floor, True):>8}{check:>9}{setup_s:>9}")
        for note in sorted(c.result.notes):
            print(f"    note: {note}")
    print("\n".join([
        "spread: slowest run over the best (the machine's noise). FMU/lib, FMU-lib: against library simulate",
        "(FMU-lib is the overhead per step). Floor: the same master on the Floor FMU; -Floor: overhead minus Floor.",
        "check: largest relative difference of the 3 outputs at t = 1 s from the library's (libcosim rows: from the",
        "library on libcosim's grid k * 100000 ns / 1e9, which differs from k * 1e-4 in the last bits).",
        "setup s: instantiate + initialize (libcosimpy: + the first step) in the Python masters.",
    ]))


def _print_goals(cases: list[Case], floors: dict[str, float], stepping_us: float) -> None:
    """The goals against library simulate: best of each, paired per round, and against its stepping alone."""
    by_name = {c.name: c.result for c in cases}
    lib = by_name["library simulate"]
    lib_us = lib.best
    c_us, fmpy_us = by_name["C master run"].best, by_name["fmpy FMU2Slave loop"].best
    floor_fmpy = floors.get("fmpy", math.nan)
    c_ratio, fmpy_ratio = c_us / lib_us, fmpy_us / lib_us
    print("\nGoals (against library simulate):")
    print(f"  C master: FMU/library {sig3(c_ratio)} <= {GOAL_C_RATIO:g}: {_verdict(c_ratio <= GOAL_C_RATIO)}; "
          f"overhead {_fmt(c_us - lib_us, True)} us <= {GOAL_C_OVERHEAD_US:g} us: "
          f"{_verdict(c_us - lib_us <= GOAL_C_OVERHEAD_US)}")
    excess = fmpy_us - lib_us - floor_fmpy
    print(f"  fmpy: FMU/library {sig3(fmpy_ratio)} <= {GOAL_FMPY_RATIO:g}: {_verdict(fmpy_ratio <= GOAL_FMPY_RATIO)}; "
          f"overhead {_fmt(fmpy_us - lib_us, True)} us - Floor {_fmt(floor_fmpy)} us = {_fmt(excess, True)} us "
          f"<= {GOAL_FMPY_OVER_FLOOR_US:g} us: {_verdict(excess <= GOAL_FMPY_OVER_FLOOR_US)}")
    fmpy_floor = next((c.result for c in cases if c.master == "fmpy" and c.fmu == "floor"), Result())
    paired_c = _median([c / v for v, c in _per_round(lib, by_name["C master run"])])
    paired_fmpy = _median([f / v for v, f in _per_round(lib, by_name["fmpy FMU2Slave loop"])])
    paired_excess = _median([f - v - fl for v, f, fl in _per_round(lib, by_name["fmpy FMU2Slave loop"], fmpy_floor)])
    print(f"  paired per round (median over rounds of values within one round, less exposed to drift): C master "
          f"{_fmt(paired_c)}x; fmpy {_fmt(paired_fmpy)}x, overhead - Floor {_fmt(paired_excess, True)} us")
    print(f"  stricter, against the library's stepping alone ({_fmt(stepping_us)} us/step): C master "
          f"{_fmt(c_us / stepping_us)}x, {_fmt(c_us - stepping_us, True)} us; fmpy {_fmt(fmpy_us / stepping_us)}x, "
          f"{_fmt(fmpy_us - stepping_us - floor_fmpy, True)} us beyond its Floor")


def _print_time_split(cases: list[Case], floors: dict[str, float], stepping_us: float, start_ms: float) -> None:
    """Where the time goes: the library's start and stepping, the FMU's compute, dispatch, libcosim's cost."""
    by_name = {c.name: c.result for c in cases}
    print("\nWhere the time goes (best of each):")
    print(f"  library simulate = static-equilibrium start {_fmt(start_ms)} ms ({_fmt(start_ms * 1e3 / N_STEPS)} us "
          f"per step of this run) + stepping {_fmt(stepping_us)} us/step")
    compute = by_name["C master run"].best - floors.get("c", math.nan)
    print(f"  FMU compute in the C master (C master FMU - Floor) {_fmt(compute)} us/step: the C run time's FMI layer "
          f"and step, vs the library's stepping {_fmt(stepping_us)} ({_fmt(compute - stepping_us, True)})")
    step_loop = by_name["library Solver.step loop"].best
    print(f"  library Solver.step loop {_fmt(step_loop)} us/step: {_fmt(step_loop - stepping_us, True)} us of Python "
          f"and ctypes dispatch per step over the library's stepping")
    hand_off = floors.get("cosim1", math.nan) - floors.get("cosim0", math.nan)
    print(f"  libcosim: its own cost per step (Floor, --threads 0) {_fmt(floors.get('cosim0', math.nan))} us; the "
          f"worker-thread hand-off adds {_fmt(hand_off)} us (Floor, 1 worker - 0)")


def _print_fmpy_calls(cases: list[Case], repeat: int) -> None:
    """fmpy's cost per call on the FMU and on the Floor, alone and inside the loop (when the runs measured it)."""
    calls = {c.fmu: c.result.extra.get("calls", {}) for c in cases if c.master == "fmpy" and c.fmu in ("fmu", "floor")}
    if not (calls.get("fmu") or calls.get("floor")):
        return
    fmu_calls, floor_calls = calls.get("fmu", {}), calls.get("floor", {})
    print(f"  fmpy, us per call (fastest of 3 loops per run, {repeat} runs); fmpy = its API (lists), ctypes = the "
          f"fmi2 functions\n  it loaded, called with prebuilt arrays; alone = a loop of that call only, in loop = "
          f"inside the\n  set/step/get loop, each call timed by itself:")
    print(f"    {'call':<22}{'FMU alone':>11}{'in loop':>9}{'Floor alone':>13}{'in loop':>9}")
    for call in ("fmpy setReal", "fmpy doStep", "fmpy getReal", "ctypes setReal", "ctypes doStep",
                 "ctypes getReal", "empty Python loop"):
        row = [d.get(f"{call}|{ctx}", math.nan) for d in (fmu_calls, floor_calls) for ctx in ("alone", "in loop")]
        print(f"    {call:<22}{_fmt(row[0]):>11}{_fmt(row[1]):>9}{_fmt(row[2]):>13}{_fmt(row[3]):>9}")

    def total(d: dict[str, float], kind: str, ctx: str) -> float:
        return sum(d.get(f"{kind} {c}|{ctx}", math.nan) for c in ("setReal", "doStep", "getReal"))

    wrappers = total(floor_calls, "fmpy", "alone") - total(floor_calls, "ctypes", "alone")
    print(f"  fmpy on Floor: 3 API calls {_fmt(total(floor_calls, 'fmpy', 'alone'))} us/step, ctypes alone "
          f"{_fmt(total(floor_calls, 'ctypes', 'alone'))}: fmpy's Python wrappers (list -> array, _call, "
          f"status check) {_fmt(wrappers)}")
    for kind in ("fmpy", "ctypes"):
        sr_gr = [d.get(f"{kind} {c}|in loop", math.nan) for d in (fmu_calls, floor_calls) for c in
                 ("setReal", "getReal")]
        fmu_sg, floor_sg = sr_gr[0] + sr_gr[1], sr_gr[2] + sr_gr[3]
        print(f"  {kind} setReal + getReal in the loop: FMU {_fmt(fmu_sg)} vs Floor {_fmt(floor_sg)} us/step "
              f"({_fmt(fmu_sg - floor_sg, True)}: the same calls with the model's step between them)")


def report(setup: Setup, repeat: int) -> str:
    """Print the table, the goals and where the time goes; return the last line."""
    cases = setup.cases
    by_name = {c.name: c.result for c in cases}
    lib = by_name["library simulate"]
    stepping_us = min(lib.extra.get("stepping_us", [math.nan]))
    start_ms = min(lib.extra.get("start_us", [math.nan])) / 1e3
    floors = {c.master: c.result.best for c in cases if c.fmu == "floor"}
    _print_table(setup, repeat, floors)
    _print_goals(cases, floors, stepping_us)
    _print_time_split(cases, floors, stepping_us, start_ms)
    _print_fmpy_calls(cases, repeat)
    c_us, fmpy_us = by_name["C master run"].best, by_name["fmpy FMU2Slave loop"].best
    return (f"c_master_over_library={sig3(c_us / lib.best)} fmpy_over_library={sig3(fmpy_us / lib.best)} "
            f"us_per_step_c={sig3(c_us)} us_per_step_fmpy={sig3(fmpy_us)} "
            f"floor_us_per_step_c={sig3(floors.get('c', math.nan))} "
            f"floor_us_per_step_fmpy={sig3(floors.get('fmpy', math.nan))}")


def main(argv: list[str] | None = None) -> int:
    """Command line: see the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmu", type=Path, default=None, help="FMU to time (default: build one into a temp dir)")
    parser.add_argument("--tables", choices=("ltca", "analytic"), default="ltca", help="tables when building")
    parser.add_argument("--repeat", type=int, default=3, help="rounds (the best of each case is kept)")
    parser.add_argument("--stock", action="store_true", help="also time the stock pythonfmu binary (Python masters)")
    parser.add_argument("--worker", nargs=2, metavar=("KIND", "SPEC"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        kind, spec = args.worker
        print("RESULT " + json.dumps(WORKERS[kind](json.loads(spec))), flush=True)
        return 0
    if args.repeat < 1:
        parser.error("--repeat must be >= 1")
    load_start = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="bench_fmu_") as tmp:
        setup = build_cases(args, Path(tmp))
        run_rounds(setup.cases, args.repeat)
        last = report(setup, args.repeat)
    print(f"(1-minute load average {load_start[0]:.2f} at the start, {os.getloadavg()[0]:.2f} at the end, on "
          f"{os.cpu_count()} CPUs)")
    print(last)
    return 0


if __name__ == "__main__":
    sys.exit(main())
