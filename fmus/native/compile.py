"""Compile a native model kind (``c/<kind>.c`` + the shared glue) for the FMI platforms, with Zig.

The Zig toolchain comes from PyPI (``ziglang``), so no system compiler is needed: ``python -m ziglang cc``
cross-compiles to every platform from any platform. Binaries are cached by the hash of the sources, the
target and the flags (in the user's cache folder, see :func:`cache_dir`), so building many FMUs of one kind
compiles each platform once, and a fresh checkout reuses what an earlier one compiled.

FMI 2.0 platforms: ``linux64`` (x86_64, glibc >= 2.17), ``win64`` (x86_64, MinGW ABI, no runtime DLL
beyond the system's), ``darwin64``: a universal (fat) Mach-O holding the x86_64 and arm64 builds
(:func:`fat_macho`).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import struct
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

C_DIR = Path(__file__).resolve().parent / "c"
#: Shared sources compiled into every kind, besides ``c/<kind>.c``.
GLUE_SOURCES = ("fmi2_glue.c",)
HEADERS = ("model.h", "fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
CFLAGS = ("-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-Wall", "-Wextra", "-Werror",
          "-fno-sanitize=undefined")
#: FMI platform folder -> (zig targets, shared-library suffix).
PLATFORMS = {
    "linux64": (("x86_64-linux-gnu.2.17",), ".so"),
    "win64": (("x86_64-windows-gnu",), ".dll"),
    "darwin64": (("x86_64-macos", "aarch64-macos"), ".dylib"),
}


class CompileError(RuntimeError):
    """The C compiler failed (message: the compiler's first error lines)."""


def cache_dir() -> Path:
    """Where compiled binaries are kept: ``$ROTORCOSIM_NATIVE_CACHE``, else the user's cache folder
    (``$XDG_CACHE_HOME/rotorcosim/native`` or ``~/.cache/rotorcosim/native``), which outlives a checkout."""
    if os.environ.get("ROTORCOSIM_NATIVE_CACHE"):
        return Path(os.environ["ROTORCOSIM_NATIVE_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "rotorcosim" / "native"


def sources(kind: str) -> list[Path]:
    """C sources of ``kind``: the glue and ``c/<kind>.c`` (and ``c/<kind>_*.c`` helpers if any)."""
    main = C_DIR / f"{kind}.c"
    if not main.is_file():
        raise CompileError(f"no native model source {main}")
    return [C_DIR / s for s in GLUE_SOURCES] + [main] + sorted(C_DIR.glob(f"{kind}_*.c"))


def source_files(kind: str) -> list[Path]:
    """Every file an FMU of ``kind`` ships in ``sources/`` (C files and headers)."""
    return sources(kind) + [C_DIR / h for h in HEADERS]


def _zig(*args: str) -> list[str]:
    return [sys.executable, "-m", "ziglang", *args]


def _key(kind: str, target: str) -> str:
    h = hashlib.sha256()
    for p in source_files(kind):
        h.update(p.name.encode() + b"\0" + p.read_bytes() + b"\0")
    h.update(target.encode() + b"\0" + " ".join(CFLAGS).encode())
    return h.hexdigest()[:20]


def compile_target(kind: str, target: str) -> Path:
    """Shared library of ``kind`` for one zig ``target`` (cached); returns its path in the cache."""
    suffix = ".dll" if "windows" in target else ".dylib" if "macos" in target else ".so"
    out = cache_dir() / f"{kind}-{target}-{_key(kind, target)}{suffix}"
    if out.is_file():
        return out
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="rotorcosim_cc_") as tmp:
        lib = Path(tmp) / f"{kind}{suffix}"
        cmd = _zig("cc", "-target", target, *CFLAGS, f"-I{C_DIR}", "-o", str(lib),
                   *map(str, sources(kind)), "-lm")
        env = dict(os.environ)
        env.setdefault("ZIG_GLOBAL_CACHE_DIR", str(cache_dir() / "zig"))
        env.setdefault("ZIG_LOCAL_CACHE_DIR", str(cache_dir() / "zig-local"))
        run = subprocess.run(cmd, cwd=tmp, capture_output=True, text=True, env=env)
        if run.returncode != 0 or not lib.is_file():
            lines = (run.stderr or run.stdout).strip().splitlines()[:12]
            raise CompileError(f"compiling native kind {kind!r} for {target} failed:\n" + "\n".join(lines))
        partial = out.with_suffix(out.suffix + f".{os.getpid()}.tmp")
        shutil.copyfile(lib, partial)
        os.replace(partial, out)  # atomic: concurrent builds of the same key are harmless
    for stale in out.parent.glob(f"{kind}-{target}-*{suffix}"):  # builds of older sources
        if stale != out:
            stale.unlink(missing_ok=True)
    return out


def fat_macho(slices: list[bytes]) -> bytes:
    """A universal Mach-O (``FAT_MAGIC``) holding the thin Mach-O images ``slices`` (x86_64, arm64)."""
    align = 14  # 16 KiB, what lipo uses for both architectures
    header = struct.pack(">II", 0xCAFEBABE, len(slices))
    entries, body, offset = [], [], 1 << align
    for data in slices:
        magic, cputype, cpusubtype = struct.unpack_from("<III", data, 0)
        if magic != 0xFEEDFACF:
            raise CompileError("fat_macho: a slice is not a 64-bit little-endian Mach-O image")
        entries.append(struct.pack(">iiIII", cputype, cpusubtype & 0x00FFFFFF, offset, len(data), align))
        pad = -len(data) % (1 << align)
        body.append(data + b"\0" * pad)
        offset += len(data) + pad
    head = header + b"".join(entries)
    return head + b"\0" * ((1 << align) - len(head)) + b"".join(body)


def platform_binary(kind: str, platform: str) -> bytes:
    """The bytes of ``kind``'s shared library for FMI ``platform`` (``linux64``, ``win64``, ``darwin64``)."""
    targets, _ = PLATFORMS[platform]
    images = [compile_target(kind, t).read_bytes() for t in targets]
    return images[0] if len(images) == 1 else fat_macho(images)


def compile_kind(kind: str, platforms=tuple(PLATFORMS)) -> dict[str, bytes]:
    """``{platform: library bytes}`` of ``kind`` for every FMI platform (targets compiled in parallel)."""
    targets = [t for p in platforms for t in PLATFORMS[p][0]]
    with ThreadPoolExecutor(max_workers=2) as pool:
        list(pool.map(lambda t: compile_target(kind, t), targets))
    return {p: platform_binary(kind, p) for p in platforms}
