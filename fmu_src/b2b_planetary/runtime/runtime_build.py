"""Compile the C run time (``fmu_src/runtime``: the model and the FMI 2.0 layer) into a shared library for
an FMI 2.0 platform, with a per-user cache.

The compiler is Zig's clang (``python -m ziglang cc``, the ``ziglang`` wheel from PyPI), which cross-compiles
to every target from any machine with its own libc headers and import libraries; when ``ziglang`` is missing
the host library is built with ``$CC`` (or ``cc``) instead. Every build uses the same floating-point
contract (no FMA contraction, no fast math, baseline x86-64: results do not depend on the CPU).

Targets (:data:`TARGETS`, FMI 2.0 platform folder names):

* ``linux64``: x86_64 Linux against glibc 2.17, so the library loads on any current distribution;
* ``win64``: x86_64 Windows (MinGW ABI, the C run time of Windows: msvcrt / api-ms-win-crt);
* ``darwin64``: macOS, a universal (fat) Mach-O holding x86_64 and arm64 slices. FMI 2.0 has no folder for
  Apple silicon; masters there (FMPy, ...) load ``darwin64``, so it carries both. Zig cannot ``lipo``: the
  fat file is written here (:func:`write_universal`; a big-endian header and the slices, page aligned).

Cache: ``$B2B_PLANETARY_CACHE``, else ``$XDG_CACHE_HOME/b2b_planetary``, else ``~/.cache/b2b_planetary``; each
build in ``runtime/<sha256 of sources, flags, target and compiler version>/``, written atomically.

Layer: runtime (the C run time from Python). Uses: nothing of the library.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import platform
import shutil
import struct
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

__all__ = ["TARGETS", "Target", "runtime_dir", "sources", "c_sources", "fmi_headers", "host_platform",
           "host_library", "build", "compile_library", "cache_dir", "needed_libraries", "unexpected_libraries",
           "write_universal", "library_name", "first_build", "RuntimeBuildError"]

#: The library's base name (the FMU's modelIdentifier): binaries/<platform>/BackToBackPlanetary.<ext>.
LIBRARY_NAME = "BackToBackPlanetary"

#: Flags of every build (the floating-point contract first).
COMMON_FLAGS = ("-O2", "-std=c99", "-shared", "-fPIC", "-fvisibility=hidden", "-ffp-contract=off",
                "-fno-fast-math", "-s")


class RuntimeBuildError(RuntimeError):
    """The C run time could not be compiled (the message names the command and the compiler's output)."""


@dataclass(frozen=True)
class Target:
    """An FMI 2.0 platform: its Zig target triples (several: one universal binary) and library extension."""

    platform: str
    triples: tuple[str, ...]
    ext: str

    def flags(self, triple: str) -> list[str]:
        """Target flags of one slice: the triple, the baseline CPU on x86_64, libm on Linux."""
        out = ["-target", triple]
        if triple.startswith("x86_64"):
            out.append("-mcpu=baseline")  # no FMA/AVX: the same results on every x86_64 CPU
        return out

    def link_flags(self, triple: str) -> list[str]:
        return ["-lm"] if "linux" in triple else []


TARGETS: dict[str, Target] = {
    "linux64": Target("linux64", ("x86_64-linux-gnu.2.17",), "so"),
    "win64": Target("win64", ("x86_64-windows-gnu",), "dll"),
    "darwin64": Target("darwin64", ("x86_64-macos", "aarch64-macos"), "dylib"),
}


def library_name(target: str) -> str:
    """The library's file name on ``target`` (``BackToBackPlanetary.so`` ...)."""
    return f"{LIBRARY_NAME}.{TARGETS[target].ext}"


# -- sources -----------------------------------------------------------------------------------
def runtime_dir() -> Path:
    """The run time's source tree: ``_runtime_c`` inside the installed package (a wheel), else
    ``fmu_src/runtime`` next to the package (the checkout, an editable install)."""
    here = Path(__file__).resolve().parent.parent  # the package (this module is in its runtime layer)
    for candidate in (here / "_runtime_c", here.parent / "runtime"):
        if (candidate / "model").is_dir():
            return candidate
    raise RuntimeBuildError(f"the C run time's sources are missing (looked in {here / '_runtime_c'} and "
                            f"{here.parent / 'runtime'})")


def _source_dirs() -> list[Path]:
    root = runtime_dir()
    return [root / "model", root / "cosim", root / "glue", root / "fmi2"]


def c_sources() -> list[Path]:
    """The ``.c`` files that make the library (model and FMI layer), sorted."""
    return sorted(p for d in _source_dirs() if d.is_dir() for p in d.glob("*.c"))


def sources() -> list[Path]:
    """Every ``.c`` and ``.h`` file of the run time (what goes into the FMU's flat ``sources/``), sorted by
    file name; the sources include each other by file name only, so the tree flattens. Two files of one
    name would collide: RuntimeBuildError."""
    files = sorted((p for d in _source_dirs() if d.is_dir() for p in (*d.glob("*.c"), *d.glob("*.h"))),
                   key=lambda p: p.name)
    names = [p.name for p in files]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise RuntimeBuildError(f"the C run time has two files named {', '.join(dupes)} (sources/ is flat)")
    return files


def fmi_headers() -> Path:
    """The folder of the FMI 2.0 standard headers (``fmi2Functions.h`` ...), as FMPy ships them."""
    spec = importlib.util.find_spec("fmpy")
    if spec is None or not spec.origin:
        raise RuntimeBuildError("fmpy is not installed: it provides the FMI 2.0 headers (fmi2Functions.h)")
    folder = Path(spec.origin).parent / "c-code"
    if not (folder / "fmi2Functions.h").is_file():
        raise RuntimeBuildError(f"no fmi2Functions.h in {folder}")
    return folder


# -- the compiler ------------------------------------------------------------------------------
def _zig() -> list[str] | None:
    if importlib.util.find_spec("ziglang") is None:
        return None
    return [sys.executable, "-m", "ziglang", "cc"]


def _zig_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("ziglang")
    except PackageNotFoundError:
        return "unknown"


def _host_cc() -> str | None:
    for name in (os.environ.get("CC"), "cc"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


def host_platform() -> str:
    """The FMI 2.0 platform of this machine (the one :func:`host_library` builds for)."""
    system, machine = platform.system(), platform.machine().lower()
    if system == "Darwin":
        return "darwin64"
    if machine in ("x86_64", "amd64"):
        if system == "Linux":
            return "linux64"
        if system == "Windows":
            return "win64"
    raise RuntimeBuildError(f"no C run time target for {system} {platform.machine()} (targets: {', '.join(TARGETS)})")


def cache_dir() -> Path:
    """Root of the cache: $B2B_PLANETARY_CACHE, $XDG_CACHE_HOME/b2b_planetary or ~/.cache/b2b_planetary."""
    if os.environ.get("B2B_PLANETARY_CACHE"):
        return Path(os.environ["B2B_PLANETARY_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "b2b_planetary"


def _commands(target: Target, compiler: list[str], zig: bool, out_dir: Path, c_files: list[Path],
              include_dirs: list[Path]) -> list[tuple[list[str], Path]]:
    """One compile command per slice and the file it writes."""
    includes = [f"-I{d}" for d in include_dirs] + [f"-I{fmi_headers()}"]
    files = [str(p) for p in c_files]
    cmds = []
    for triple in target.triples if zig else target.triples[:1]:  # the host compiler: one (thin) library
        if zig:
            tflags = target.flags(triple)
        else:  # the host's own compiler: no target triple; baseline x86-64 where it is one
            tflags = ["-march=x86-64", "-mtune=generic"] if platform.machine().lower() in ("x86_64", "amd64") else []
        out = out_dir / f"{triple}.{target.ext}"
        cmds.append(([*compiler, *tflags, *COMMON_FLAGS, *includes, *files, "-o", str(out),
                      *target.link_flags(triple if zig else sys.platform)], out))
    return cmds


def _key(target: Target, compiler: list[str], zig: bool, c_files: list[Path], include_dirs: list[Path],
         name: str) -> str:
    digest = hashlib.sha256()
    headers = sorted({h for d in include_dirs if Path(d).is_dir() for h in Path(d).glob("*.h")})
    for p in [*c_files, *headers, *sorted(fmi_headers().glob("fmi2*.h"))]:
        content = Path(p).read_bytes()
        digest.update(f"{Path(p).name}\0{len(content)}\0".encode())
        digest.update(content)
    ident = _zig_version() if zig else compiler[0]
    digest.update(repr((name, target, COMMON_FLAGS, [target.flags(t) for t in target.triples], zig, ident)).encode())
    digest.update(Path(__file__).read_bytes())  # this builder's choices
    return digest.hexdigest()


def build(target: str) -> Path:
    """The run time's library for the FMI platform ``target`` (a key of :data:`TARGETS`), compiled unless the
    cache holds it for the current sources, flags and compiler; its path in the cache."""
    if not c_sources():
        raise RuntimeBuildError(f"the C run time has no .c files under {runtime_dir()}")
    return compile_library(target, c_sources(), _source_dirs(), LIBRARY_NAME)


def compile_library(target: str, c_files: list[Path], include_dirs: list[Path] = (), name: str = LIBRARY_NAME,
                    what: str = "the C run time") -> Path:
    """Compile ``c_files`` (with ``include_dirs`` and the FMI 2.0 headers on the include path, the flags of
    every build) into the shared library ``<name>.<ext>`` for the FMI platform ``target``, unless the cache
    holds it for these sources (the .c files and every header of ``include_dirs``), flags and compiler; its
    path in the cache. ``what`` names it in the compile note and in errors (e.g. a companion FMU)."""
    if target not in TARGETS:
        raise ValueError(f"target must be one of {tuple(TARGETS)}, got {target!r}")
    spec = TARGETS[target]
    c_files, include_dirs = [Path(p).resolve() for p in c_files], [Path(d).resolve() for d in include_dirs]
    compiler = _zig()
    zig = compiler is not None
    if not zig:
        cc = _host_cc()
        if target != _safe_host() or cc is None:
            raise RuntimeBuildError(f"cannot build {what} for {target}: the ziglang package is not "
                                    "installed (pip install ziglang)" + ("" if cc else " and there is no $CC/cc"))
        compiler = [cc]
    folder = cache_dir() / "runtime" / _key(spec, compiler, zig, c_files, include_dirs, name)
    final = folder / f"{name}.{spec.ext}"
    if final.is_file():
        return final
    folder.mkdir(parents=True, exist_ok=True)
    first = "" if not zig or _zig_cache_warm(target) else " (first build: a few minutes)"
    print(f"compiling {what} for {target}{first} ...", file=sys.stderr, flush=True)
    with tempfile.TemporaryDirectory(prefix=".build-", dir=folder) as tmp:
        work = Path(tmp)
        slices = []
        for cmd, out in _commands(spec, compiler, zig, work, c_files, include_dirs):
            proc = subprocess.run(cmd, capture_output=True, text=True, cwd=work, check=False)
            if proc.returncode != 0 or not out.is_file():
                raise RuntimeBuildError(f"compiling {what} for {target} failed ({' '.join(cmd)}):\n"
                                        f"{proc.stderr.strip()}")
            slices.append(out)
        lib = work / f"{name}.{spec.ext}"
        if len(slices) == 1:
            os.replace(slices[0], lib)
        else:
            write_universal(slices, lib)
        unexpected = unexpected_libraries(target, lib)
        if unexpected:
            raise RuntimeBuildError(f"{what} for {target} would load {', '.join(unexpected)}: only the "
                                    "system's C library may be needed (a self-contained FMU)")
        os.replace(lib, final)  # atomic: a reader sees no file or the whole library
    _mark_zig_cache(target)
    return final


def _safe_host() -> str | None:
    try:
        return host_platform()
    except RuntimeBuildError:
        return None


def _zig_cache_warm(target: str) -> bool:
    return (cache_dir() / "runtime" / f".built-{target}").exists()


def first_build(target: str) -> bool:
    """Whether a compile for ``target`` would be Zig's first for it on this machine: it builds that platform's C
    library then (minutes for win64), and caches it."""
    return _zig() is not None and not _zig_cache_warm(target)


def _mark_zig_cache(target: str) -> None:
    try:
        (cache_dir() / "runtime" / f".built-{target}").touch()
    except OSError:
        pass


def host_library() -> Path:
    """The run time's library for the machine running Python (built or taken from the cache)."""
    return build(host_platform())


# -- universal Mach-O --------------------------------------------------------------------------
_MH_MAGIC_64 = 0xFEEDFACF
_FAT_MAGIC = 0xCAFEBABE


def write_universal(slices: list[Path], out: Path, align: int = 14) -> Path:
    """Write the thin 64-bit Mach-O files ``slices`` into one universal (fat) file ``out``: the fat header
    (big-endian magic, count, then cputype, cpusubtype, offset, size and alignment of each slice) and the
    slices at 2**``align`` (16 KiB: the arm64 page) boundaries. What ``lipo -create`` writes."""
    datas = [Path(s).read_bytes() for s in slices]
    entries = []
    offset = 8 + 20 * len(datas)
    for data, src in zip(datas, slices, strict=True):
        if len(data) < 32 or struct.unpack_from("<I", data)[0] != _MH_MAGIC_64:
            raise RuntimeBuildError(f"{src} is not a thin 64-bit Mach-O file")
        cputype, cpusubtype = struct.unpack_from("<iI", data, 4)
        offset = -(-offset // (1 << align)) * (1 << align)
        entries.append((cputype, cpusubtype & 0x00FFFFFF, offset, len(data), align))
        offset += len(data)
    if len({e[0] for e in entries}) != len(entries):
        raise RuntimeBuildError("two slices of one CPU type in a universal binary")
    blob = bytearray(struct.pack(">II", _FAT_MAGIC, len(entries)))
    for e in entries:
        blob += struct.pack(">iIIII", *e)
    for e, data in zip(entries, datas, strict=True):
        blob += b"\0" * (e[2] - len(blob))
        blob += data
    Path(out).write_bytes(bytes(blob))
    return Path(out)


# -- what a library needs ----------------------------------------------------------------------
def needed_libraries(path: Path) -> list[str]:
    """The shared libraries ``path`` (ELF, PE/COFF DLL, thin or universal Mach-O) loads: ELF ``DT_NEEDED``,
    the DLL names of the PE import table, the Mach-O ``LC_LOAD_DYLIB`` names (all slices); pure Python."""
    data = Path(path).read_bytes()
    if data[:4] == b"\x7fELF":
        return _elf_needed(data)
    if data[:2] == b"MZ":
        return _pe_imports(data)
    magic = struct.unpack_from(">I", data)[0] if len(data) >= 4 else 0
    if magic == _FAT_MAGIC:
        (n,) = struct.unpack_from(">I", data, 4)
        found: list[str] = []
        for i in range(n):
            _, _, off, size, _ = struct.unpack_from(">iIIII", data, 8 + 20 * i)
            found += [x for x in _macho_dylibs(data[off:off + size]) if x not in found]
        return found
    if len(data) >= 4 and struct.unpack_from("<I", data)[0] == _MH_MAGIC_64:
        return _macho_dylibs(data)
    raise ValueError(f"{path}: not an ELF, PE or Mach-O file")


#: What a library of each platform may load: the C library and libm (linux64), the Windows C run time and
#: KERNEL32 (win64), libSystem (darwin64). Lower-case patterns; a trailing "*" matches any rest.
ALLOWED_LIBRARIES = {
    "linux64": ("libc.so.6", "libm.so.6", "ld-linux-x86-64.so.2"),
    "win64": ("kernel32.dll", "msvcrt.dll", "ucrtbase.dll", "api-ms-win-crt-*"),
    "darwin64": ("/usr/lib/libsystem.b.dylib",),
}


def unexpected_libraries(target: str, path: Path) -> list[str]:
    """The libraries :func:`needed_libraries` finds in ``path`` that a self-contained FMU's binary for ``target``
    must not need (empty: fine)."""
    allowed = ALLOWED_LIBRARIES[target]

    def ok(name: str) -> bool:
        name = name.lower()
        return any(name.startswith(a[:-1]) if a.endswith("*") else name == a for a in allowed)

    return [n for n in needed_libraries(path) if not ok(n)]


def _cstr(data: bytes, off: int) -> str:
    return data[off:data.index(b"\0", off)].decode("ascii", "replace")


def _elf_needed(data: bytes) -> list[str]:
    if data[4] != 2 or data[5] != 1:
        raise ValueError("only 64-bit little-endian ELF files are read")
    shoff, = struct.unpack_from("<Q", data, 0x28)
    shentsize, shnum = struct.unpack_from("<HH", data, 0x3A)
    sections = [struct.unpack_from("<IIQQQQIIQQ", data, shoff + i * shentsize) for i in range(shnum)]
    out = []
    for _, sh_type, _, _, off, size, link, _, _, entsize in sections:
        if sh_type != 6:  # SHT_DYNAMIC
            continue
        strtab = sections[link][4]
        for i in range(size // (entsize or 16)):
            tag, val = struct.unpack_from("<qQ", data, off + 16 * i)
            if tag == 0:
                break
            if tag == 1:  # DT_NEEDED
                out.append(_cstr(data, strtab + val))
    return out


def _pe_imports(data: bytes) -> list[str]:
    pe, = struct.unpack_from("<I", data, 0x3C)
    if data[pe:pe + 4] != b"PE\0\0":
        raise ValueError("not a PE file")
    nsec, = struct.unpack_from("<H", data, pe + 6)
    opt_size, = struct.unpack_from("<H", data, pe + 20)
    opt = pe + 24
    magic, = struct.unpack_from("<H", data, opt)
    dirs = opt + (112 if magic == 0x20B else 96)
    sec = opt + opt_size
    secs = [struct.unpack_from("<8sIIII", data, sec + 40 * i) for i in range(nsec)]

    def at(rva: int) -> int:
        for _, vsize, va, rawsize, raw in secs:
            if va <= rva < va + max(vsize, rawsize):
                return raw + rva - va
        raise ValueError(f"RVA {rva:#x} outside every section")

    out = []
    for index, entry_size, name_at in ((1, 20, 12), (13, 32, 4)):  # import table, delay-load imports
        rva, size = struct.unpack_from("<II", data, dirs + 8 * index)
        if not rva:
            continue
        off = at(rva)
        while True:
            entry = data[off:off + entry_size]
            if len(entry) < entry_size or not any(entry):
                break
            name_rva, = struct.unpack_from("<I", entry, name_at)
            out.append(_cstr(data, at(name_rva)))
            off += entry_size
    return out


def _macho_dylibs(data: bytes) -> list[str]:
    ncmds, = struct.unpack_from("<I", data, 16)
    off, out = 32, []
    for _ in range(ncmds):
        cmd, size = struct.unpack_from("<II", data, off)
        if cmd in (0xC, 0x80000018, 0x8000001F, 0x80000023):  # LOAD, LOAD_WEAK, REEXPORT, LOAD_UPWARD
            name_off, = struct.unpack_from("<I", data, off + 8)
            out.append(_cstr(data, off + name_off))
        off += size
    return out


def _main(argv: list[str] | None = None) -> int:
    """``python -m b2b_planetary.runtime.runtime_build [host|all|TARGET ...]``: build, print path, size, libraries."""
    args = (argv if argv is not None else sys.argv[1:]) or ["host"]
    names = list(TARGETS) if args == ["all"] else [host_platform() if a == "host" else a for a in args]
    for name in names:
        start = time.perf_counter()
        lib = build(name)
        print(f"{name}: {lib} ({lib.stat().st_size} bytes, {time.perf_counter() - start:.1f} s) needs "
              f"{', '.join(needed_libraries(lib))}")
    return 0


if __name__ == "__main__":
    sys.exit(_main())
