"""The resource container ``model.rcn`` of a native FMU: named float64 / int64 / utf-8 arrays.

Layout (little-endian; every payload 8-byte aligned so the C side reads it in place)::

    "RCNF", u32 version = 1, u64 n_arrays, u32 CRC-32 (zlib.crc32) of every byte after the header, u32 0
    per array: u32 dtype (1 float64, 2 int64, 3 utf-8), u32 name_len, u64 count,
               name bytes, zero pad to 8, payload (count * 8 bytes, or count bytes), zero pad to 8
               (a utf-8 payload is always followed by at least one zero byte: C reads it in place)

Read in C by ``fmus/native/c/fmi2_glue.c`` (with bounds checks); :func:`read_rcn` is the Python reader
used by the tests.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Mapping
from pathlib import Path

import numpy as np

MAGIC = b"RCNF"
VERSION = 1
F64, I64, UTF8 = 1, 2, 3
FILE_NAME = "model.rcn"
HEADER = 24


def _pad(n: int) -> bytes:
    return b"\0" * (-n % 8)


def encode(arrays: Mapping[str, object]) -> bytes:
    """Bytes of a container holding ``arrays`` ({name: float array | int array | str}).

    Float arrays are written as float64 (flattened in C order), integer and boolean arrays as int64,
    ``str`` as utf-8 (a string must not contain NUL unless it is a NUL-separated list by design).
    """
    out = []
    for name, value in arrays.items():
        key = name.encode()
        if isinstance(value, str):
            dtype, payload = UTF8, value.encode()
            count = len(payload)
        else:
            a = np.asarray(value)
            if a.dtype.kind in "biu":
                dtype, payload = I64, np.ascontiguousarray(a, dtype="<i8").tobytes()
            elif a.dtype.kind == "f":
                dtype, payload = F64, np.ascontiguousarray(a, dtype="<f8").tobytes()
            else:
                raise TypeError(f"resource array {name!r}: unsupported dtype {a.dtype}")
            count = a.size
        tail = b"\0" + _pad(len(payload) + 1) if dtype == UTF8 else _pad(len(payload))
        out += [struct.pack("<IIQ", dtype, len(key), count), key, _pad(len(key)), payload, tail]
    body = b"".join(out)
    return MAGIC + struct.pack("<IQII", VERSION, len(arrays), zlib.crc32(body), 0) + body


def write_rcn(path, arrays: Mapping[str, object]) -> Path:
    """Write ``arrays`` to ``path`` (see :func:`encode`); return the path."""
    path = Path(path)
    path.write_bytes(encode(arrays))
    return path


def read_rcn(path) -> dict[str, object]:
    """Read a container: ``{name: float64 ndarray | int64 ndarray | str}`` (flat arrays)."""
    data = Path(path).read_bytes()
    if data[:4] != MAGIC:
        raise ValueError(f"{path}: not a rotorcosim resource file (bad magic)")
    version, n, crc, _ = struct.unpack_from("<IQII", data, 4)
    if version != VERSION:
        raise ValueError(f"{path}: resource file version {version}, expected {VERSION}")
    if zlib.crc32(data[HEADER:]) != crc:
        raise ValueError(f"{path}: resource file is corrupt (checksum mismatch)")
    pos, out = HEADER, {}
    for _ in range(n):
        dtype, name_len, count = struct.unpack_from("<IIQ", data, pos)
        pos += 16
        name = data[pos:pos + name_len].decode()
        pos += name_len + (-name_len % 8)
        size = count + 1 if dtype == UTF8 else 8 * count
        if pos + size > len(data):
            raise ValueError(f"{path}: array {name!r} is truncated")
        raw = data[pos:pos + size]
        pos += size + (-size % 8)
        if dtype == UTF8:
            out[name] = raw[:-1].decode()
        else:
            out[name] = np.frombuffer(raw, dtype="<f8" if dtype == F64 else "<i8").copy()
    return out
