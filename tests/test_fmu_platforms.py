"""The self-contained FMU on every platform it ships, in plain C masters (no Python in the process).

* linux64: tests/native/c_master.c under ``env -i`` (no PATH, PYTHONHOME, PYTHONPATH): exit 0, the numbers of
  ``b2b_planetary.simulate`` on the same grid bit for bit, no libpython mapped into the process.
* win64: the FMU built with ``--platforms all``, c_master.c cross-compiled with Zig for x86_64-windows-gnu and
  run under wine on the same scenario: compared with linux64 (the Windows C run time's exp/sin/cos/atan2 may
  differ from glibc's by an ulp or so, hence a bound, not equality).
* sources/: the FMU's C sources alone (modelDescription.xml's <SourceFiles>), compiled here with gcc into the
  binary of an extracted copy: the same numbers as the shipped binary.
* The binaries need system libraries only (readelf -d, objdump -p).
"""

from __future__ import annotations

import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import wine
from fmu_fixtures import describe, unzip
from native_masters import compile_c_master_windows, fmi2_headers, parse_statuses

import b2b_planetary
from b2b_planetary.geometry.kinematics import RAD_S_PER_RPM

ID = "BackToBackPlanetary"
W, TQ = 1500.0 * RAD_S_PER_RPM, 100.0
T_END, H = 0.2, 1e-4
#: Windows vs Linux: relative to each signal's range (max |x| over the run).
WIN_RTOL = 1e-12

_ALL: dict[str, Path] = {}


def _script(description: dict, csv: str) -> str:
    vrs = description["vrs"]
    outs = ",".join(str(vrs[n]) for n in b2b_planetary.OUTPUT_NAMES)
    return f"""instantiate b2b 0
libpython
setup 0 none
enter_init
exit_init
run {T_END} {H} {csv} {outs} SET {vrs['motor_speed']} {W!r} {vrs['arm_torque']} {TQ!r}
libpython
terminate
free
"""


def _read(csv: Path, description: dict) -> dict[str, np.ndarray]:
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    by_vr = {vr: name for name, vr in description["vrs"].items()}
    header = csv.read_text().splitlines()[0].split(",")
    return {("time" if h == "time" else by_vr[int(h)]): data[:, i] for i, h in enumerate(header)}


def _check_clean(proc: subprocess.CompletedProcess, where: str) -> None:
    assert proc.returncode == 0, f"{where}: exit {proc.returncode}\n{proc.stdout[-2000:]}{proc.stderr[-3000:]}"
    statuses = parse_statuses(proc.stdout)
    assert statuses and all(s == "OK" for _, s in statuses), f"{where}: {statuses}\n{proc.stdout[-2000:]}"
    assert re.search(r"^run -> OK steps=2000 ", proc.stdout, re.M), proc.stdout


def _run_linux(master: Path, unzipped: Path, description: dict, csv: Path) -> subprocess.CompletedProcess:
    """The C master with an empty environment (``env -i``): nothing can point it at a Python."""
    return subprocess.run(
        ["env", "-i", str(master), str(unzipped), ID, description["guid"], "-"],
        input=_script(description, str(csv)),
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )


# ---------------------------------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def reference(solver) -> dict:
    return b2b_planetary.simulate(T_END, W, TQ, H, solver=solver)


@pytest.fixture(scope="module")
def linux_result(master, unzipped, description, tmp_path_factory) -> dict:
    csv = tmp_path_factory.mktemp("linux_run") / "linux.csv"
    proc = _run_linux(master, unzipped, description, csv)
    _check_clean(proc, "linux64")
    return {"proc": proc, "data": _read(csv, description)}


@pytest.fixture(scope="module")
def fmu_all(tmp_path_factory) -> Path:
    """The FMU with binaries for linux64, win64 and darwin64 (built once per session)."""
    if "all" not in _ALL:
        from build_fmu import build

        out = tmp_path_factory.mktemp("fmu_all") / f"{ID}.fmu"
        _ALL["all"] = build(out, tables="analytic", platforms="all")
    return _ALL["all"]


@pytest.fixture(scope="module")
def unzipped_all(fmu_all, tmp_path_factory) -> Path:
    return unzip(fmu_all, tmp_path_factory.mktemp("platforms_all_unzipped"))


@pytest.fixture(scope="module")
def windows_master(tmp_path_factory) -> Path:
    return compile_c_master_windows(tmp_path_factory.mktemp("c_master_win"))


# ---------------------------------------------------------------------------------------- linux64


def test_linux64_c_master_in_an_empty_environment_matches_the_library(linux_result, reference):
    """env -i: exit 0, libpython mapped neither after instantiate nor after the run, library numbers bit for bit."""
    proc, data = linux_result["proc"], linux_result["data"]
    assert re.findall(r"^libpython -> OK mapped=(\w+)", proc.stdout, re.M) == ["no", "no"], proc.stdout
    assert data["time"].size == reference["time"].size == 2001
    assert np.array_equal(data["time"], reference["time"])
    for name in b2b_planetary.OUTPUT_NAMES:
        assert np.array_equal(data[name], reference[name]), (
            f"{name}: largest difference {np.max(np.abs(data[name] - reference[name])):.3g}")


def test_the_libpython_probe_sees_a_python_process(master, unzipped, description):
    """The probe is not blind: with libpython preloaded into the master it says so."""
    import sysconfig

    libdir, name = sysconfig.get_config_var("LIBDIR") or "", sysconfig.get_config_var("LDLIBRARY") or ""
    path = Path(libdir) / name
    if not (name.endswith(".so") or ".so." in name) or not path.is_file():
        pytest.skip(f"this Python has no shared libpython ({name or 'none'})")
    proc = subprocess.run(["env", "-i", f"LD_PRELOAD={path}", str(master), str(unzipped), ID, description["guid"], "-"],
                          input="libpython\n", capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "libpython -> OK mapped=yes" in proc.stdout, proc.stdout + proc.stderr


# ---------------------------------------------------------------------------------------- dependencies


def _needed(so: Path) -> list[str]:
    dyn = subprocess.run(["readelf", "-d", str(so)], capture_output=True, text=True, check=True).stdout
    return re.findall(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]", dyn)


def test_linux64_binary_needs_only_the_c_library(unzipped):
    if shutil.which("readelf") is None:
        pytest.skip("readelf (binutils) is not installed")
    needed = _needed(unzipped / "binaries" / "linux64" / f"{ID}.so")
    allowed = re.compile(r"^(libc|libm|libdl|libpthread)\.so\.\d+$|^ld-linux-x86-64\.so\.2$")
    assert needed and all(allowed.match(n) for n in needed), needed


def _pe_imports(dll: Path) -> list[str]:
    objdump = shutil.which("x86_64-w64-mingw32-objdump") or shutil.which("objdump")
    if objdump is None:
        pytest.skip("objdump (binutils) is not installed")
    out = subprocess.run([objdump, "-p", str(dll)], capture_output=True, text=True, check=True).stdout
    return re.findall(r"DLL Name:\s*(\S+)", out)


def test_win64_binary_imports_only_system_dlls(unzipped_all):
    dll = unzipped_all / "binaries" / "win64" / f"{ID}.dll"
    assert dll.is_file(), sorted(p.name for p in (unzipped_all / "binaries").rglob("*"))
    imports = _pe_imports(dll)
    allowed = re.compile(r"^(kernel32|msvcrt|ucrtbase|api-ms-win-crt-[a-z0-9-]+)\.dll$", re.I)
    assert imports and all(allowed.match(n) for n in imports), imports
    print(f"win64 imports: {', '.join(imports)}")


def test_all_platforms_fmu_ships_the_same_linux64_binary_behaviour(unzipped_all, master, description, linux_result,
                                                                   tmp_path):
    """The --platforms all build's linux64 binary: the same numbers as the host build's."""
    assert describe(unzipped_all)["guid"] == description["guid"]
    csv = tmp_path / "all_linux.csv"
    proc = _run_linux(master, unzipped_all, description, csv)
    _check_clean(proc, "linux64 (--platforms all)")
    data = _read(csv, description)
    for name in ("time", *b2b_planetary.OUTPUT_NAMES):
        assert np.array_equal(data[name], linux_result["data"][name]), name


def test_all_platforms_fmu_has_the_three_binaries(unzipped_all):
    """linux64 ELF x86-64, win64 PE32+ x86-64, darwin64 a universal Mach-O (x86_64 + arm64)."""
    import struct

    b = unzipped_all / "binaries"
    elf = (b / "linux64" / f"{ID}.so").read_bytes()
    assert elf[:4] == b"\x7fELF" and elf[4] == 2 and struct.unpack_from("<H", elf, 18)[0] == 62  # EM_X86_64
    pe = (b / "win64" / f"{ID}.dll").read_bytes()
    off = struct.unpack_from("<I", pe, 0x3C)[0]
    assert pe[:2] == b"MZ" and pe[off:off + 4] == b"PE\0\0" and struct.unpack_from("<H", pe, off + 4)[0] == 0x8664
    macho = (b / "darwin64" / f"{ID}.dylib").read_bytes()
    magic, n = struct.unpack_from(">II", macho, 0)
    assert magic == 0xCAFEBABE, hex(magic)
    cpus = {struct.unpack_from(">I", macho, 8 + 20 * i)[0] for i in range(n)}
    assert cpus == {0x01000007, 0x0100000C}, cpus  # CPU_TYPE_X86_64, CPU_TYPE_ARM64


# ---------------------------------------------------------------------------------------- win64 under wine

#: Outputs that go through the C library's transcendental functions: the ring accelerations (the sensor's
#: window is a cos of the carrier angle, b2b_sensors.c). Everything else (the state, mesh forces, stiffnesses,
#: transmission errors, speeds, torques) is + - * / and table look-ups only (the runout sin of b2b_mesh.c is
#: off without manufacturing errors): bit for bit across C libraries.
TRANSCENDENTAL_OUTPUTS = ("test_ring_accel", "reaction_ring_accel")
EXACT_OUTPUTS = tuple(n for n in b2b_planetary.OUTPUT_NAMES if n not in TRANSCENDENTAL_OUTPUTS)


def test_win64_under_wine_matches_linux64(wine_prefix, windows_master, unzipped_all, description, linux_result,
                                          tmp_path):
    csv = tmp_path / "win.csv"
    proc = wine.run(windows_master, [wine.windows_path(unzipped_all), ID, description["guid"], "-"],
                    input=_script(description, wine.windows_path(csv)), prefix=wine_prefix)
    _check_clean(proc, "win64 under wine")
    assert re.findall(r"^libpython -> OK mapped=(\w+)", proc.stdout, re.M) == ["unknown", "unknown"]
    win, lin = _read(csv, description), linux_result["data"]
    assert np.array_equal(win["time"], lin["time"])
    report, worst = [], 0.0
    n_equal = 0
    for name in b2b_planetary.OUTPUT_NAMES:
        a, b = win[name], lin[name]
        assert np.all(np.isfinite(a)), name
        scale = max(float(np.max(np.abs(b))), 1e-300)
        diff = float(np.max(np.abs(a - b)))
        rel = diff / scale
        worst = max(worst, rel)
        n_equal += bool(np.array_equal(a, b))
        report.append(f"{name}: max |win - linux| = {diff:.3g} ({rel:.3g} of its range)")
        if name in EXACT_OUTPUTS:
            assert np.array_equal(a, b), report[-1]
        else:
            assert rel <= WIN_RTOL, report[-1]
    print(f"win64 vs linux64: largest relative difference {worst:.3g}; {n_equal} of "
          f"{len(b2b_planetary.OUTPUT_NAMES)} outputs bit for bit\n" + "\n".join(report))


# ---------------------------------------------------------------------------------------- sources/


def _source_files(unzipped: Path) -> list[str]:
    root = ET.parse(unzipped / "modelDescription.xml").getroot()
    return [f.get("name") for f in root.iter("File") if f.get("name")]


def test_the_fmu_sources_alone_build_the_same_binary_behaviour(fmu, master, description, linux_result, tmp_path):
    """gcc on sources/ (the <SourceFiles> only, FMI headers from fmpy): same numbers as the shipped binary."""
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        pytest.skip("no gcc/cc")
    copy = unzip(fmu, tmp_path / "from_sources")
    files = _source_files(copy)
    assert files and all(f.endswith(".c") for f in files), files
    so = copy / "binaries" / "linux64" / f"{ID}.so"
    so.unlink()
    # A plain build: the flags any master would use (-ffp-contract=off: the FMU's own contract, no FMA).
    cmd = [cc, "-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-ffp-contract=off",
           "-I", str(fmi2_headers()), "-I", str(copy / "sources"),
           *[str(copy / "sources" / f) for f in files], "-o", str(so), "-lm"]
    built = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert built.returncode == 0, f"{' '.join(cmd)}\n{built.stdout}{built.stderr}"
    csv = tmp_path / "sources.csv"
    proc = _run_linux(master, copy, description, csv)
    _check_clean(proc, "linux64 built from sources/")
    data = _read(csv, description)
    for name in ("time", *b2b_planetary.OUTPUT_NAMES):
        assert np.array_equal(data[name], linux_result["data"][name]), (
            f"{name}: largest difference {np.max(np.abs(data[name] - linux_result['data'][name])):.3g}")


def _state_script(vrs: dict, state_in: str | None, state_out: str, csv: str) -> str:
    """Steps from two fresh threads, then (a) save the state at 0.01 s or (b) restore a saved one; run to 0.02 s."""
    outs = ",".join(str(vrs[n]) for n in b2b_planetary.OUTPUT_NAMES)
    head = f"""instantiate b2b 0
setup 0 none
enter_init
exit_init
thread set {vrs['motor_speed']} {W!r} {vrs['arm_torque']} {TQ!r}
thread step 0.0 {H!r}
run 0.01 {H} - {outs} SET {vrs['motor_speed']} {W!r} {vrs['arm_torque']} {TQ!r}
getstate 0
serialize 0 {state_out}
"""
    if state_in is not None:
        head += f"deserialize {state_in} 1\nsetstate 1\ntime 0.01\n"
    return head + f"""run 0.02 {H} {csv} {outs} SET {vrs['motor_speed']} {W!r} {vrs['arm_torque']} {TQ!r}
freestate 0
freestate 1
terminate
free
"""


def test_win64_threads_and_a_state_saved_on_linux64(wine_prefix, windows_master, master, unzipped_all, description,
                                                    tmp_path):
    """The Windows master's threads and FMU states; a state serialized by linux64 restores in win64 and the run
    goes on as on Linux (the same bound as above for the ring accelerations)."""
    vrs = description["vrs"]
    lin_csv, lin_state = tmp_path / "lin.csv", tmp_path / "lin_state.bin"
    proc = subprocess.run(["env", "-i", str(master), str(unzipped_all), ID, description["guid"], "-"],
                          input=_state_script(vrs, None, str(lin_state), str(lin_csv)),
                          capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0 and all(s == "OK" for _, s in parse_statuses(proc.stdout)), proc.stdout + proc.stderr
    win_csv, win_state = tmp_path / "win.csv", tmp_path / "win_state.bin"
    proc = wine.run(windows_master, [wine.windows_path(unzipped_all), ID, description["guid"], "-"],
                    input=_state_script(vrs, wine.windows_path(lin_state), wine.windows_path(win_state),
                                        wine.windows_path(win_csv)), prefix=wine_prefix)
    assert proc.returncode == 0, f"exit {proc.returncode}\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}"
    statuses = parse_statuses(proc.stdout)
    assert all(s == "OK" for _, s in statuses), statuses
    assert [c for c, _ in statuses].count("step") == 1 and ("deserialize", "OK") in statuses, statuses
    # same layout on both (little-endian, 8-byte fields): the Windows state has the Linux state's size
    assert win_state.stat().st_size == lin_state.stat().st_size
    lin, win = _read(lin_csv, description), _read(win_csv, description)
    assert np.array_equal(lin["time"], win["time"]) and lin["time"][0] == pytest.approx(0.01)
    for name in b2b_planetary.OUTPUT_NAMES:
        if name in EXACT_OUTPUTS:
            assert np.array_equal(lin[name], win[name]), name
        else:
            rel = float(np.max(np.abs(lin[name] - win[name]))) / max(float(np.max(np.abs(lin[name]))), 1e-300)
            assert rel <= WIN_RTOL, f"{name}: {rel:.3g}"
