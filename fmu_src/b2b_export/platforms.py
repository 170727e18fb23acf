"""The platform builds: ``--platforms`` (the host's, all or a list of FMI 2.0 platform folders), how long a first
build takes, the C run time's libraries for the FMI 2.0 and 3.0 FMUs (Zig targets, compiled and cached by
``b2b_planetary.runtime.runtime_build``) and the FMI 3.0 binaries cut from them (the slices of the Mach-O fat file).

Layer: the exporter (``b2b_export``); uses the model library's run time builds (``b2b_planetary.runtime.runtime_build``:
targets, sources, compiler, cache); never the harness. The C source lists stay as they are (FMI 3.0:
:data:`FMI3_LAYER`, :data:`FMI3_GLUE`, :data:`FMI3_CORE`; FMI 2.0: ``runtime_build.sources``).
"""

from __future__ import annotations

import sys
from pathlib import Path

from .layout import MODEL_IDENTIFIER

#: --platforms: "host" (the machine's own binary), "all" or a comma list of these (FMI 2.0 platform folders).
ALL_PLATFORMS = ("linux64", "win64", "darwin64")
#: What --platforms defaults to: a portable FMU (the harness passes "host" for its own, faster, builds).
DEFAULT_PLATFORMS = "all"
#: About how long (s) Zig's first build for a platform takes (its C library for that target, then cached): 8, 90
#: and 12 s measured with empty caches on a 2-core machine at load 2, rounded up for a busier one. A later build
#: of the run time takes under a second per platform.
FIRST_BUILD_S = {"linux64": 10, "win64": 120, "darwin64": 15}
#: The FMI 3.0 layer's sources (fmu_src/runtime/fmi3), the glue it shares with FMI 2.0 and the core under both.
FMI3_LAYER = ("fmi3", "fmi3_cs.c")
FMI3_GLUE = ("glue", ("b2b_fmu.c",))
FMI3_CORE = ("cosim", ("cosim.c", "cosim_state.c", "fmu_common.c", "cosim.h", "fmu_model.h"))
#: FMI 2.0 platform (what runtime_build compiles) -> the FMI 3.0 platform tuples it gives. darwin64 is a
#: universal binary: its x86_64 and arm64 slices go to the two FMI 3.0 folders (no fat file needed there).
FMI3_PLATFORMS = {"linux64": ("x86_64-linux",), "win64": ("x86_64-windows",),
                  "darwin64": ("x86_64-darwin", "aarch64-darwin")}
#: Mach-O CPU types of the darwin slices.
_MACHO_CPU = {"x86_64-darwin": 0x01000007, "aarch64-darwin": 0x0100000C}


def parse_platforms(platforms: str | None) -> tuple[str, ...]:
    """The FMI platforms of ``--platforms``: "host" (the machine's own), "all" (:data:`ALL_PLATFORMS`; None too,
    :data:`DEFAULT_PLATFORMS`) or a comma list of them; ValueError (one line) for anything else."""
    from b2b_planetary.runtime.runtime_build import RuntimeBuildError, host_platform

    text = DEFAULT_PLATFORMS if platforms is None else str(platforms).strip()
    if text == "all":
        return ALL_PLATFORMS
    out: list[str] = []
    for item in (x.strip() for x in text.split(",")):
        if item == "host":
            try:
                item = host_platform()
            except RuntimeBuildError as exc:
                raise ValueError(str(exc)) from None
        if item not in ALL_PLATFORMS:
            raise ValueError(f"platforms must be 'host', 'all' or a comma list of {', '.join(ALL_PLATFORMS)}; "
                             f"got {platforms!r}")
        if item not in out:
            out.append(item)
    return tuple(out)


def first_build_note(platforms: tuple[str, ...]) -> str | None:
    """One line saying how long the first build for ``platforms`` will take, when Zig has not built for some of
    them on this machine yet (its cache); None when every one is warm (or there is no Zig: a host build)."""
    from b2b_planetary.runtime import runtime_build

    cold = [p for p in platforms if runtime_build.first_build(p)]
    if not cold:
        return None
    seconds = sum(FIRST_BUILD_S.get(p, 60) for p in cold)
    return (f"first build for {', '.join(cold)} on this machine: about {max(1, round(seconds / 60))} min "
            "(Zig builds each platform's C library once; later builds take seconds; --platforms host is faster)")


def say_first_build(platforms: tuple[str, ...]) -> None:
    """Print :func:`first_build_note` (stderr) when there is one."""
    note = first_build_note(platforms)
    if note is not None:
        print(note, file=sys.stderr, flush=True)


def fmi3_sources() -> list[Path]:
    """The FMI 3.0 FMU's C sources and headers: the model, the glue (fmu_src/runtime/glue/b2b_fmu.c and its
    headers), the Co-Simulation core (fmu_src/runtime/cosim) and the FMI 3.0 layer; sorted by name (sources/
    is flat)."""
    from b2b_planetary.runtime import runtime_build

    root = runtime_build.runtime_dir()
    model = sorted((*(root / "model").glob("*.c"), *(root / "model").glob("*.h")))
    glue = [root / folder / n for folder, names in (FMI3_GLUE, FMI3_CORE) for n in names]
    layer = [root / FMI3_LAYER[0] / FMI3_LAYER[1]]
    return sorted([*model, *glue, *layer], key=lambda p: p.name)


def fmi3_library(platform: str) -> Path:
    """The FMI 3.0 run time's library for the FMI 2.0 platform name ``platform`` (runtime_build's target;
    darwin64: the universal file), compiled or from the cache."""
    from b2b_planetary.runtime import runtime_build

    root = runtime_build.runtime_dir()
    c_files = [p for p in fmi3_sources() if p.suffix == ".c"]
    folders = [root / "model", root / "cosim", root / "glue", root / "fmi3"]
    return runtime_build.compile_library(platform, c_files, folders, what="the FMI 3.0 run time")


def macho_slice(universal: Path, cputype: int) -> bytes:
    """The thin Mach-O slice of ``cputype`` in the universal file ``universal`` (runtime_build.write_universal)."""
    import struct

    data = Path(universal).read_bytes()
    magic, n = struct.unpack_from(">II", data)
    if magic != 0xCAFEBABE:
        raise ValueError(f"{universal} is not a universal Mach-O file")
    for i in range(n):
        cpu, _, off, size, _ = struct.unpack_from(">iIIII", data, 8 + 20 * i)
        if cpu == cputype:
            return data[off:off + size]
    raise ValueError(f"{universal} has no slice of CPU type {cputype:#x}")


def fmi2_binaries(platforms: tuple[str, ...]) -> list[tuple[str, Path]]:
    """binaries/ of the FMI 2.0 FMU: the C run time's library per platform (compiled unless cached)."""
    from b2b_planetary.runtime import runtime_build

    libraries = {p: runtime_build.build(p) for p in platforms}
    return [(f"binaries/{p}/{runtime_build.library_name(p)}", lib) for p, lib in libraries.items()]


def fmi2_binary_notes(platforms: tuple[str, ...]) -> dict[str, str]:
    """build_info.json's ``binary`` of the FMI 2.0 FMU: per platform, the library and its target triples."""
    from b2b_planetary.runtime import runtime_build

    return {p: f"C run time ({runtime_build.library_name(p)}: {', '.join(runtime_build.TARGETS[p].triples)})"
            for p in platforms}


def fmi3_binaries(platforms: tuple[str, ...]) -> list[tuple[str, bytes]]:
    """binaries/ of the FMI 3.0 FMU: per FMI 3.0 platform tuple (:data:`FMI3_PLATFORMS`) the FMI 3.0 run time's
    library; darwin64's universal file gives each of its two folders its own thin slice."""
    from b2b_planetary.runtime import runtime_build

    libraries = {p: fmi3_library(p) for p in platforms}
    binaries: list[tuple[str, bytes]] = []
    for p, lib in libraries.items():
        ext = runtime_build.TARGETS[p].ext
        for tup in FMI3_PLATFORMS[p]:
            data = macho_slice(lib, _MACHO_CPU[tup]) if tup in _MACHO_CPU else lib.read_bytes()
            binaries.append((f"binaries/{tup}/{MODEL_IDENTIFIER}.{ext}", data))
    return binaries
