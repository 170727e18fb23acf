"""Run Windows (x86_64) programs under wine for the tests: a shared prefix, quiet, Windows paths.

The prefix lives in ``$B2B_WINEPREFIX`` or ``~/.cache/b2b-planetary/wineprefix`` (made once with
``wineboot -i``, reused by later sessions); WINEDEBUG=-all. Wine maps the Linux file system as drive
Z:, so :func:`windows_path` turns ``/tmp/x`` into ``Z:\\tmp\\x``. A crashing program exits with 5 under
wine (an exception code), not 139. :func:`shutdown` stops the prefix's wineserver (end of session).
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

_READY: set[Path] = set()


def wine_binary() -> str | None:
    """The wine loader on PATH (Debian's ``wine``; ``wine64`` where only that exists), or None."""
    for name in ("wine", "wine64"):
        found = shutil.which(name)
        if found:
            return found
    return None


def prefix_dir() -> Path:
    env = os.environ.get("B2B_WINEPREFIX")
    if env:
        return Path(env)
    cache = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    return cache / "b2b-planetary" / "wineprefix"


def wine_env(prefix: Path | None = None) -> dict[str, str]:
    """The environment for wine: this one plus WINEPREFIX and WINEDEBUG=-all, no Python variables."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "LD_PRELOAD")}
    env["WINEPREFIX"] = str(prefix or prefix_dir())
    env["WINEDEBUG"] = "-all"
    env.setdefault("WINEDLLOVERRIDES", "mscoree,mshtml=")  # no Mono/Gecko installer dialogs
    return env


def ensure_prefix(prefix: Path | None = None, timeout: float = 300) -> Path:
    """The prefix, created with ``wineboot -i`` if it has no system.reg yet; RuntimeError if that fails."""
    prefix = Path(prefix or prefix_dir())
    if prefix in _READY:
        return prefix
    if not (prefix / "system.reg").is_file():
        prefix.mkdir(parents=True, exist_ok=True)
        wineboot = shutil.which("wineboot")
        cmd = [wineboot, "-i"] if wineboot else [wine_binary() or "wine", "wineboot", "-i"]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=wine_env(prefix), check=False)
        if not (prefix / "system.reg").is_file():
            raise RuntimeError(f"wineboot -i failed (exit {proc.returncode}):\n"
                               f"{proc.stdout[-2000:]}{proc.stderr[-2000:]}")
        _wineserver(prefix, "-w")  # wait until the prefix is written
    _READY.add(prefix)
    return prefix


def windows_path(path: Path | str) -> str:
    """``/a/b`` as wine's ``Z:\\a\\b``."""
    return "Z:" + str(Path(path).resolve()).replace("/", "\\")


def run(exe: Path, args: list[str], input: str | None = None, timeout: float = 300,
        prefix: Path | None = None) -> subprocess.CompletedProcess:
    """Run the Windows program ``exe`` with ``args`` under wine; stdout/stderr with ``\\r`` removed."""
    prefix = ensure_prefix(prefix)
    proc = subprocess.run(
        [wine_binary() or "wine", str(exe), *args],
        input=input,
        capture_output=True,
        text=True,
        timeout=timeout,
        env=wine_env(prefix),
        check=False,
    )
    proc.stdout = proc.stdout.replace("\r", "")
    proc.stderr = proc.stderr.replace("\r", "")
    return proc


def _wineserver(prefix: Path, flag: str) -> None:
    server = shutil.which("wineserver") or "/usr/lib/wine/wineserver"
    if Path(server).exists():
        subprocess.run([server, flag], env=wine_env(prefix), capture_output=True, timeout=120, check=False)


def shutdown(prefix: Path | None = None) -> None:
    """``wineserver -k`` for the prefix (no-op if none was started)."""
    prefix = Path(prefix or prefix_dir())
    if prefix in _READY:
        _wineserver(prefix, "-k")
