"""The FMU state as bytes: what fmi2SerializeFMUstate writes and fmi2DeSerializeFMUstate reads.

Layout: magic, a JSON header, the float64 payload (bit-exact), a sha256 trailer over everything before
it. A state is a dict (keys: digest, phase, error, warned, start_time, real, init_inputs, state); bytes that
are not such a state decode to a :class:`Corrupt` that says why.

Layer: runtime (the C run time from Python). Uses: nothing of the library.
"""

from __future__ import annotations

import hashlib
import json
import struct

_STATE_MAGIC = b"B2BFMUS1"
_STATE_VERSION = 1


class Corrupt:
    """What deserialising bad bytes yields: setting it logs ``reason`` and latches an error."""

    def __init__(self, reason: str) -> None:
        self.reason = reason


def to_bytes(state: dict) -> bytes:
    """Binary FMU state: magic, header JSON, float64 payload (bit-exact), sha256 trailer."""
    real = [float(v) for v in state["real"]]
    arr = state["state"]
    floats = real + list(state["init_inputs"]) + ([] if arr is None else [float(v) for v in arr])
    header = {
        "version": _STATE_VERSION,
        "digest": state["digest"],
        "n_real": len(real),
        "n_state": 0 if arr is None else len(arr),
        "phase": state["phase"],
        "error": state["error"],
        "warned": sorted(state["warned"]),
        "start_time": float(state["start_time"]).hex(),
    }
    hb = json.dumps(header, sort_keys=True).encode()
    body = _STATE_MAGIC + struct.pack("<I", len(hb)) + hb + struct.pack(f"<{len(floats)}d", *floats)
    return body + hashlib.sha256(body).digest()


def from_bytes(data: bytes) -> dict | Corrupt:
    """Inverse of :func:`to_bytes`; any inconsistency gives a :class:`Corrupt`."""
    data = bytes(data)
    if len(data) < len(_STATE_MAGIC) + 4 + 32:
        return Corrupt(f"serialized FMU state too short ({len(data)} bytes)")
    body, check = data[:-32], data[-32:]
    if body[: len(_STATE_MAGIC)] != _STATE_MAGIC:
        return Corrupt("serialized FMU state has a wrong header (not a BackToBackPlanetary state)")
    if hashlib.sha256(body).digest() != check:
        return Corrupt(f"serialized FMU state checksum mismatch ({len(data)} bytes): the data is corrupt")
    try:
        (n_h,) = struct.unpack_from("<I", body, len(_STATE_MAGIC))
        off = len(_STATE_MAGIC) + 4
        header = json.loads(body[off : off + n_h].decode())
        off += n_h
        if header.get("version") != _STATE_VERSION:
            return Corrupt(f"serialized FMU state version {header.get('version')!r} is not {_STATE_VERSION}")
        n_real, n_state = int(header["n_real"]), int(header["n_state"])
        n = n_real + 2 + n_state
        if len(body) - off != 8 * n:
            return Corrupt(f"serialized FMU state payload holds {len(body) - off} bytes, expected {8 * n}")
        floats = struct.unpack_from(f"<{n}d", body, off)
        return {
            "digest": header["digest"],
            "phase": header["phase"],
            "error": header["error"],
            "warned": set(header["warned"]),
            "start_time": float.fromhex(header["start_time"]),
            "real": list(floats[:n_real]),
            "init_inputs": tuple(floats[n_real : n_real + 2]),
            "state": None if n_state == 0 else floats[n_real + 2 :],
        }
    except (ValueError, KeyError, TypeError, struct.error, UnicodeDecodeError) as exc:
        return Corrupt(f"serialized FMU state cannot be decoded: {exc}")
