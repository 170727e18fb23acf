"""Any communication step h > 0, exactly as the master cuts time (issue 27; docs/runtime.md, "Communication
steps"), in four masters: the plain C FMI 2.0 master (tests/native/c_master.c), the plain C FMI 3.0 master
(tests/native/c_master3.c, steps from a file, t += h), fmpy's FMU2Slave and FMU3Slave.

- splitting: one step of 1e-4 s cut into (h1, eps, h2) for eps in 1e-17 .. 1e-6 s gives, at every later
  communication point, the uncut run's outputs within 1e-9 of each output's range;
- ragged grids: log-uniform steps from 1e-15 to 1e-2 s (fixed up onto checkpoints), and masters that add up
  their time (t += h) with a last fix-up step, give the uncut run's outputs at the common points, same bound;
- t + h == t is an OK no-op; a 1e-16 s step followed by a normal one is the normal one (the issue's case);
- inputs: a torque step set at an internal grid point, and one set between two grid points, follow the
  documented first-order hold (a doStep's target reached at t + h, linear from the value at t): the same
  piecewise-linear input cut differently gives the same outputs.
Inputs constant unless said; 5 ms of simulated time at most, analytic tables.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fmu_fixtures import build_once, describe, unzip
from native_masters import compile_c_master, fmi2_headers, run_c_master

H = 1e-4  # the reference communication step (5 internal steps of the default 2e-5 s)
N_REF = 50  # 5 ms
W, TQ = 157.0, 300.0
TOL = 1e-9  # of each output's range
MASTERS = ("c2", "c3", "fmpy2", "fmpy3")


@pytest.fixture(scope="module")
def fmu2(tmp_path_factory) -> Path:
    return build_once(tmp_path_factory, "analytic")


@pytest.fixture(scope="module")
def fmu3(tmp_path_factory) -> Path:
    return build_once(tmp_path_factory, "analytic", fmi_version=3)


@pytest.fixture(scope="module")
def dirs(fmu2, fmu3, tmp_path_factory) -> dict[str, Path]:
    return {"2": unzip(fmu2, tmp_path_factory.mktemp("grid2")), "3": unzip(fmu3, tmp_path_factory.mktemp("grid3"))}


@pytest.fixture(scope="module")
def c2(tmp_path_factory) -> Path:
    return compile_c_master(tmp_path_factory.mktemp("grid_c2"))


@pytest.fixture(scope="module")
def c3(tmp_path_factory) -> Path:
    import subprocess

    exe = tmp_path_factory.mktemp("grid_c3") / "c_master3"
    src = Path(__file__).parent / "native" / "c_master3.c"
    proc = subprocess.run(["gcc", "-std=c99", "-D_POSIX_C_SOURCE=200809L", "-O2", "-Wall", "-Wextra", "-Werror",
                           "-I", str(fmi2_headers()), str(src), "-o", str(exe), "-ldl"],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    return exe


class Runner:
    """Runs a list of communication steps (t += h from 0, inputs W, TQ held; ``inputs``: per step (w, tq)
    instead) in one master; returns the outputs after each step (rows) in the FMI 2.0 FMU's output order."""

    def __init__(self, dirs, c2, c3, tmp: Path) -> None:
        self.dirs, self.c2, self.c3, self.tmp = dirs, c2, c3, tmp
        self.d2, self.d3 = describe(dirs["2"]), describe(dirs["3"])
        from fmpy import read_model_description

        md2 = read_model_description(str(dirs["2"]))
        md3 = read_model_description(str(dirs["3"]))
        self.out2 = [v.valueReference for v in md2.modelVariables if v.causality == "output"]
        self.out3 = [(v.valueReference, int(v.dimensions[0].start) if v.dimensions else 1)
                     for v in md3.modelVariables if v.causality == "output"]
        self.v2 = {v.name: v.valueReference for v in md2.modelVariables}
        self.v3 = {v.name: v.valueReference for v in md3.modelVariables}
        self.guid2, self.guid3 = md2.guid, md3.guid
        self.n = 0

    def run(self, master: str, hs: list[float], inputs: list[tuple[float, float]] | None = None) -> np.ndarray:
        inputs = inputs or [(W, TQ)] * len(hs)
        return getattr(self, "_" + master)(hs, inputs)

    def _c2(self, hs, inputs):
        w, tq = self.v2["motor_speed"], self.v2["arm_torque"]
        lines = ["instantiate g 0", "setup 0 none", f"set {w} {W!r} {tq} {TQ!r}", "enter_init", "exit_init"]
        t = 0.0
        for h, (wi, tqi) in zip(hs, inputs, strict=True):
            lines += [f"set {w} {wi!r} {tq} {tqi!r}", f"step {t!r} {h!r}", "get " + " ".join(map(str, self.out2))]
            t = t + h
        lines += ["terminate", "free"]
        proc = run_c_master(self.c2, self.dirs["2"], "BackToBackPlanetary", self.guid2, "\n".join(lines))
        rows = [line.split(" -> ")[1].split()[1:] for line in proc.stdout.splitlines() if line.startswith("get ->")]
        bad = [line for line in proc.stdout.splitlines() if line.startswith("step ->") and "OK" not in line]
        assert not bad and len(rows) == len(hs), proc.stdout[-2000:]
        return np.array(rows, dtype=float)

    def _c3(self, hs, inputs):
        assert all(i == (W, TQ) for i in inputs), "c_master3 holds its inputs"
        self.n += 1
        path = self.tmp / f"steps{self.n}.txt"
        path.write_text("\n".join(repr(h) for h in hs) + "\n")
        ins = f"{self.v3['motor_speed']}={W!r},{self.v3['arm_torque']}={TQ!r}"
        outs = ",".join(f"{vr}:{k}" for vr, k in self.out3)
        import subprocess

        proc = subprocess.run([str(self.c3), str(self.dirs["3"]), "BackToBackPlanetary", self.guid3, "0",
                               f"@{path}", ins, outs], capture_output=True, text=True, check=False, timeout=300)
        assert proc.returncode == 0 and "FAIL" not in proc.stderr, proc.stderr[-2000:]
        rows = np.array([[float(x) for x in line.split()] for line in proc.stdout.splitlines() if line.strip()])
        t = 0.0
        for k, h in enumerate(hs):  # the master's own running sum
            t = t + h
            assert rows[k + 1, 0] == t
        return rows[1:, 1:]

    def _fmpy2(self, hs, inputs):
        from fmpy.fmi2 import FMU2Slave

        s = FMU2Slave(guid=self.guid2, unzipDirectory=str(self.dirs["2"]), modelIdentifier="BackToBackPlanetary",
                      instanceName="g2")
        s.instantiate()
        w, tq = self.v2["motor_speed"], self.v2["arm_torque"]

        def init() -> None:
            s.setupExperiment(startTime=0.0)
            s.setReal([w, tq], [W, TQ])
            s.enterInitializationMode()

        return self._fmpy_run(s, hs, inputs, init, lambda v: s.setReal([w, tq], v), lambda: s.getReal(self.out2))

    def _fmpy3(self, hs, inputs):
        from fmpy.fmi3 import FMU3Slave

        s = FMU3Slave(guid=self.guid3, unzipDirectory=str(self.dirs["3"]), modelIdentifier="BackToBackPlanetary",
                      instanceName="g3")
        s.instantiate()
        w, tq = self.v3["motor_speed"], self.v3["arm_torque"]
        vrs, n_values = [vr for vr, _ in self.out3], sum(k for _, k in self.out3)

        def init() -> None:
            s.enterInitializationMode(startTime=0.0)
            s.setFloat64([w, tq], [W, TQ])

        return self._fmpy_run(s, hs, inputs, init, lambda v: s.setFloat64([w, tq], v),
                              lambda: s.getFloat64(vrs, n_values))

    @staticmethod
    def _fmpy_run(s, hs, inputs, init, set_inputs, get_outputs) -> np.ndarray:
        """fmpy's own loop, either FMI version: ``init`` (the version's way into initialization mode with W, TQ
        set), then per step set, step (t += h) and read."""
        try:
            init()
            s.exitInitializationMode()
            rows, t = [], 0.0
            for h, (wi, tqi) in zip(hs, inputs, strict=True):
                set_inputs([wi, tqi])
                s.doStep(t, h)
                t = t + h
                rows.append(get_outputs())
        finally:
            s.terminate()
            s.freeInstance()
        return np.array(rows)


@pytest.fixture(scope="module")
def runner(dirs, c2, c3, tmp_path_factory) -> Runner:
    return Runner(dirs, c2, c3, tmp_path_factory.mktemp("grid_steps"))


@pytest.fixture(scope="module")
def reference(runner) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per master: (outputs every H, each output's range over the run)."""
    out = {}
    for m in MASTERS:
        ref = runner.run(m, [H] * N_REF)
        span = ref.max(axis=0) - ref.min(axis=0)
        out[m] = (ref, np.where(span > 0.0, span, 1.0))
    return out


def _deviation(got: np.ndarray, ref: np.ndarray, span: np.ndarray) -> float:
    return float(np.max(np.abs(got - ref) / span))


def _split(eps: float) -> tuple[list[float], list[int]]:
    """The reference grid with step 20 cut into (h1, eps, h2); the rows that are the reference's points."""
    h1 = 0.37e-4
    hs = [H] * 20 + [h1, eps, H - h1 - eps] + [H] * (N_REF - 21)
    rows = list(range(20)) + [22 + k for k in range(N_REF - 20)]
    return hs, rows


@pytest.mark.parametrize("master", MASTERS)
def test_a_step_cut_into_three_gives_the_uncut_outputs(runner, reference, master):
    ref, span = reference[master]
    worst = 0.0
    for eps in (1e-17, 1e-16, 1e-15, 1e-14, 1e-12, 1e-9, 1e-6):
        hs, rows = _split(eps)
        got = runner.run(master, hs)[rows]
        worst = max(worst, _deviation(got, ref, span))
    print(f"{master}: worst split deviation {worst:.3g} of the range")
    assert worst < TOL


def _ragged(seed: int) -> tuple[list[float], list[int], list[int]]:
    """Log-uniform steps in [1e-15, 1e-2] s fixed up onto the checkpoints 1, 2, ... ms: (steps, rows of the
    checkpoints, the reference's rows there)."""
    rng = np.random.default_rng(seed)
    hs, rows, refs, t = [], [], [], 0.0
    for j in range(1, 6):
        c = j * 1e-3
        while True:
            h = float(10.0 ** rng.uniform(-15.0, -2.0))
            last = t + h >= c - 1e-15
            if last:
                h = c - t  # the fix-up onto the checkpoint
            hs.append(h)
            t = t + h
            if last:
                break
        rows.append(len(hs) - 1)
        refs.append(round(c / H) - 1)
    return hs, rows, refs


def _adding_up(h: float) -> tuple[list[float], list[int], list[int]]:
    """A master that adds up its time (OMSimulator's loop: while t < t_end, h' = min(h, t_end - t), t += h'):
    steps of h and a last fix-up step, 3.6e-17 s for h = 1e-5 s over 5 ms."""
    t_end, hs, t = N_REF * H, [], 0.0
    while t < t_end:
        hs.append(min(h, t_end - t))
        t = t + hs[-1]
    return hs, [len(hs) - 1], [N_REF - 1]


@pytest.mark.parametrize("master", MASTERS)
def test_ragged_grids_give_the_same_outputs_at_the_common_points(runner, reference, master):
    ref, span = reference[master]
    worst, n_tiny = 0.0, 0
    grids = [_ragged(seed) for seed in (1, 2)] + [_adding_up(h) for h in (1e-5, 3e-5, 1.7e-5)]
    for hs, rows, refs in grids:
        n_tiny += sum(h < 1e-12 for h in hs)
        got = runner.run(master, hs)
        worst = max(worst, _deviation(got[rows], ref[refs], span))
    print(f"{master}: worst ragged deviation {worst:.3g} of the range ({n_tiny} steps below 1e-12 s)")
    assert n_tiny >= 5  # the grids do take tiny steps
    assert worst < TOL


def test_adding_up_leaves_a_tiny_fix_up_step():
    """The t += h master of 1e-5 s leaves a fix-up step of the size OMSimulator takes (1e-14 s or below)."""
    hs, _, _ = _adding_up(1e-5)
    assert 0.0 < hs[-1] < 1e-14


@pytest.mark.parametrize("master", MASTERS)
def test_tiny_steps_of_the_issue(runner, master):
    """3000 steps of 1e-4 s, then 1e-16 s, then 1e-4 s: OK, and the last outputs are those of 3001 steps;
    a step with t + h == t (2e-17 s at 0.3 s) is an OK no-op."""
    assert 0.3 + 2e-17 == 0.3 and 0.3 + 1e-16 != 0.3
    plain = runner.run(master, [H] * 3001)
    span = np.where(np.ptp(plain, axis=0) > 0, np.ptp(plain, axis=0), 1.0)
    cut = runner.run(master, [H] * 3000 + [1e-16, H])
    assert _deviation(cut[-2], plain[-2], span) < 1e-9  # the tiny step barely moves the outputs
    assert _deviation(cut[-1], plain[-1], span) < TOL
    noop = runner.run(master, [H] * 3000 + [2e-17, H])
    assert np.array_equal(noop[-2], plain[-2])
    assert _deviation(noop[-1], plain[-1], span) < TOL


@pytest.mark.parametrize("master", ("c2", "fmpy2", "fmpy3"))
@pytest.mark.parametrize("offset", (0.0, 0.3e-4))
def test_a_torque_step_follows_the_first_order_hold(runner, master, offset):
    """A torque (and motor speed) step set before doStep(t, H) at t = 2 ms + offset (0: an internal grid point;
    0.3e-4 s: between two) ramps from the value at t to the target at t + H. The same piecewise-linear input cut
    at t + H/2 (the ramp's midpoint value set there) gives the same outputs; a held (zero-order) reading
    would not."""
    hs = [H] * 20 + ([offset] if offset else []) + [H, H] + [H] * 10
    k = 20 + (1 if offset else 0)
    ins = [(W, TQ)] * k + [(W + 20.0, TQ + 200.0)] * (len(hs) - k)
    one = runner.run(master, hs, ins)
    hs2 = hs[:k] + [H / 2, H / 2] + hs[k + 1:]
    ins2 = ins[:k] + [(W + 10.0, TQ + 100.0), (W + 20.0, TQ + 200.0)] + ins[k + 1:]
    two = runner.run(master, hs2, ins2)
    span = np.where(np.ptp(one, axis=0) > 0, np.ptp(one, axis=0), 1.0)
    assert _deviation(np.delete(two, k, axis=0), one, span) < TOL
    held = ins[:k] + [(W + 20.0, TQ + 200.0)] * 2 + ins[k + 1:]  # the step reached at once
    assert _deviation(np.delete(runner.run(master, hs2, held), k, axis=0), one, span) > 1e-6
