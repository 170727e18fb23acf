"""Random FMI call sequences against the FMU's C run time (tests/native/fmi2_fuzz.c), and valgrind on the C master.

The fuzzer is compiled together with the FMU's own sources/ (modelDescription.xml's <SourceFiles>) under
AddressSanitizer and UndefinedBehaviorSanitizer, so the sanitizers see the run time's memory; it must never
crash, leak or break the FMI status rules (see the checks in fmi2_fuzz.c). Seeds: ``B2B_FUZZ_SEED`` (an
integer) or the fixed defaults; every run prints its seed, and ``fmi2_fuzz <uri> <guid> <vars> SEED N`` replays it.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from native_masters import NATIVE, compile_c_master, fmi2_headers, parse_statuses

ID = "BackToBackPlanetary"
FUZZ_SOURCE = NATIVE / "fmi2_fuzz.c"
#: Two processes (two cores) of SEQUENCES each; short sequences (at most MAX_CALLS random calls each).
SEQUENCES, MAX_CALLS = 1000, 16
SANITIZE = ["-fsanitize=address,undefined", "-fno-sanitize-recover=undefined", "-fno-omit-frame-pointer"]
SAN_ENV = {
    "ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0:halt_on_error=1",
    "UBSAN_OPTIONS": "halt_on_error=1:print_stacktrace=1",
}


def _seeds() -> list[int]:
    base = int(os.environ.get("B2B_FUZZ_SEED", "20261220"))
    return [base, base + 1]


@pytest.fixture(scope="module")
def vars_file(unzipped, tmp_path_factory) -> Path:
    """valueReference, causality, min, max, start of every variable (nan where none)."""
    root = ET.parse(unzipped / "modelDescription.xml").getroot()
    lines = []
    for sv in root.iter("ScalarVariable"):
        real = sv.find("Real")
        lo, hi, start = (("nan",) * 3 if real is None else
                         (real.get("min", "nan"), real.get("max", "nan"), real.get("start", "nan")))
        lines.append(f"{sv.get('valueReference')} {sv.get('causality', 'local')} {lo} {hi} {start}")
    path = tmp_path_factory.mktemp("fuzz_vars") / "vars.txt"
    path.write_text("\n".join(lines) + "\n")
    return path


def _cc() -> str:
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        pytest.skip("no gcc/cc to build the fuzzer")
    return cc


def _sources(unzipped: Path) -> list[Path]:
    root = ET.parse(unzipped / "modelDescription.xml").getroot()
    files = [unzipped / "sources" / f.get("name") for f in root.iter("File") if f.get("name", "").endswith(".c")]
    assert files and all(f.is_file() for f in files), files
    return files


@pytest.fixture(scope="module")
def fuzzer(unzipped, tmp_path_factory) -> Path:
    """fmi2_fuzz.c + the FMU's sources, all under ASan and UBSan."""
    exe = tmp_path_factory.mktemp("fuzz_build") / "fmi2_fuzz"
    cmd = [_cc(), "-std=c99", "-O1", "-g", *SANITIZE, "-Wall", "-Wextra", "-I", str(fmi2_headers()),
           "-I", str(unzipped / "sources"), str(FUZZ_SOURCE), *map(str, _sources(unzipped)), "-o", str(exe), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False, timeout=300)
    if proc.returncode != 0 and "sanitize" in proc.stderr and "cannot find" in proc.stderr:
        pytest.skip(f"the sanitizer run times are not installed: {proc.stderr.strip()[-300:]}")
    assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stdout}{proc.stderr}"
    return exe


def _uri(unzipped: Path) -> str:
    return (Path(unzipped).resolve() / "resources").as_uri()


def _summary(stdout: str) -> dict[str, int]:
    m = re.search(r"^fuzz -> (\w+) (.*)$", stdout, re.M)
    assert m, stdout[-2000:]
    return {k: int(v) for k, v in re.findall(r"(\w+)=(\d+)", m.group(2))}


def test_random_call_sequences_never_crash_or_break_the_status_rules(fuzzer, unzipped, description, vars_file):
    """2 x 1000 seeded sequences in parallel under ASan + UBSan: exit 0, no violation, no leak."""
    env = {**{k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONPATH")}, **SAN_ENV}
    t0 = time.perf_counter()
    procs = [
        (seed, subprocess.Popen([str(fuzzer), _uri(unzipped), description["guid"], str(vars_file), str(seed),
                                 str(SEQUENCES), str(MAX_CALLS)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env))
        for seed in _seeds()
    ]
    totals: dict[str, int] = {}
    failures = []
    for seed, p in procs:
        try:
            out, err = p.communicate(timeout=600)
        except subprocess.TimeoutExpired:
            p.kill()
            out, err = p.communicate()
            failures.append(f"seed {seed}: timed out\n{err[-3000:]}")
            continue
        print(f"seed {seed}: {out.strip().splitlines()[-1] if out.strip() else '(no output)'}")
        if p.returncode != 0 or "ERROR: AddressSanitizer" in err or "runtime error:" in err:
            failures.append(f"seed {seed}: exit {p.returncode} (replay: fmi2_fuzz URI GUID VARS {seed} {SEQUENCES} "
                            f"{MAX_CALLS})\n{out[-1500:]}\n{err[-6000:]}")
            continue
        for k, v in _summary(out).items():
            totals[k] = totals.get(k, 0) + v
    elapsed = time.perf_counter() - t0
    assert not failures, "\n\n".join(failures)
    print(f"fuzz totals in {elapsed:.1f} s: {totals}")
    assert totals["sequences"] >= 2000 and totals["violations"] == 0
    # the sequences got somewhere: steps ran, errors latched and were recovered, replays compared
    assert totals["OK"] > 1000 and totals["latched"] > 100 and totals["must_latch"] > 100, totals
    assert totals["replays"] > 50 and totals["instantiate_null"] > 50, totals


def test_the_shipped_binary_survives_the_same_sequences(unzipped, description, vars_file, tmp_path):
    """The fuzzer with the built binary dlopen()ed (no sanitizers: the binary as shipped)."""
    so = unzipped / "binaries" / "linux64" / f"{ID}.so"
    exe = tmp_path / "fmi2_fuzz_dlopen"
    cmd = [_cc(), "-std=c99", "-O1", "-g", "-Wall", "-Wextra", f"-DFUZZ_DLOPEN={so}", "-I", str(fmi2_headers()),
           str(FUZZ_SOURCE), "-o", str(exe), "-ldl", "-lm"]
    built = subprocess.run(cmd, capture_output=True, text=True, check=False, timeout=300)
    assert built.returncode == 0, built.stderr
    seed = _seeds()[0] + 100
    proc = subprocess.run([str(exe), _uri(unzipped), description["guid"], str(vars_file), str(seed), "500",
                           str(MAX_CALLS)], capture_output=True, text=True, timeout=600, check=False)
    print(f"seed {seed}: {proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else ''}")
    assert proc.returncode == 0, proc.stdout[-1500:] + proc.stderr[-4000:]
    assert _summary(proc.stdout)["violations"] == 0


def test_c_master_is_clean_under_valgrind(unzipped, description, tmp_path_factory, tmp_path):
    """A short run with states, serialization and two instances: no memory error, no leak (memcheck)."""
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind is not installed (apt-get install valgrind)")
    master = compile_c_master(tmp_path_factory.mktemp("c_master"))
    vrs = description["vrs"]
    outs = f"{vrs['carrier_speed']},{vrs['test_ring_accel']}"
    state = tmp_path / "state.bin"
    script = f"""instantiate a 1
setup 0 none
enter_init
set {vrs['arm_torque']} 150
exit_init
run 0.002 1e-4 - {outs}
getstate 0
serialize 0 {state}
run 0.004 1e-4 - {outs}
setstate 0
corrupt {state} {tmp_path / 'bad.bin'} 40
deserialize {tmp_path / 'bad.bin'} 1
reset
setup 0 none
enter_init
exit_init
instantiate b 0
deserialize {state} 2
setstate 2
time 0.002
run 0.003 1e-4 - {outs}
freestate 2
use 0
freestate 0
freestate 1
terminate
free
use 1
free
"""
    proc = subprocess.run(
        ["valgrind", "--error-exitcode=9", "--leak-check=full", "--errors-for-leak-kinds=definite,possible",
         "--quiet", str(master), str(unzipped), ID, description["guid"], "-"],
        input=script, capture_output=True, text=True, timeout=600, check=False,
        env={k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONPATH", "PYTHONHOME")},
    )
    assert proc.returncode == 0, f"exit {proc.returncode}\n{proc.stdout[-2000:]}\n{proc.stderr[-6000:]}"
    statuses = parse_statuses(proc.stdout)
    assert ("deserialize", "Error") in statuses, statuses  # the corrupt copy is refused
    assert sum(1 for c, s in statuses if c == "run" and s == "OK") == 3, statuses
