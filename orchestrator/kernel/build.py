"""Compile and load the stepping kernel (kernel.c) with the Zig toolchain from PyPI.

The shared library is compiled once per source, flags, target and toolchain version into a user cache
directory (``$ROTORCOSIM_KERNEL_CACHE``, else ``$XDG_CACHE_HOME/rotorcosim/kernel``, ``~/.cache/...``;
``%LOCALAPPDATA%`` on Windows, ``~/Library/Caches`` on macOS), under a name that is the hash of all four,
and loaded with ctypes. Concurrent processes (Dask workers) compile into private temporary files and
rename atomically, so they never load a half-written library.

``-ffp-contract=off`` is what makes the kernel's ``value * factor + offset`` round twice, as numpy and
Python do: a fused multiply-add would differ in the last bit and break the bit-for-bit equality with
the Python path.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import subprocess
import sys
import tempfile
from importlib import metadata
from pathlib import Path

__all__ = ["KernelUnavailable", "load_library", "cache_dir", "SOURCE"]

SOURCE = Path(__file__).with_name("kernel.c")
#: Flags of every build; part of the cache key.
FLAGS = ("-shared", "-fPIC", "-O2", "-std=c99", "-ffp-contract=off", "-fno-fast-math", "-fvisibility=hidden",
         "-Wall", "-Wextra", "-Werror")
#: Seconds a compilation may take (the first zig run on a machine also builds its libc stubs).
COMPILE_TIMEOUT = 600.0

_LOADED: dict[str, ctypes.CDLL] = {}


class KernelUnavailable(RuntimeError):
    """The kernel cannot be compiled or loaded here (the message says why)."""


def _target() -> tuple[str, str]:
    """(zig target triple, shared-library suffix) of this interpreter's platform."""
    machine = platform.machine().lower()
    arch = {"amd64": "x86_64", "x86_64": "x86_64", "arm64": "aarch64", "aarch64": "aarch64"}.get(machine)
    if arch is None or ctypes.sizeof(ctypes.c_void_p) != 8:
        raise KernelUnavailable(f"no kernel build for a {platform.machine()} {8 * ctypes.sizeof(ctypes.c_void_p)}"
                                "-bit interpreter (64-bit x86_64/aarch64 only)")
    if sys.platform.startswith("linux"):
        return f"{arch}-linux-gnu", ".so"
    if sys.platform == "darwin":
        return f"{arch}-macos", ".dylib"
    if sys.platform == "win32":
        return f"{arch}-windows-gnu", ".dll"
    raise KernelUnavailable(f"no kernel build for platform {sys.platform!r}")


def cache_dir() -> Path:
    """Directory of the compiled kernels (created on demand)."""
    env = os.environ.get("ROTORCOSIM_KERNEL_CACHE")
    if env:
        return Path(env)
    if sys.platform == "win32":
        base = Path(os.environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local")
    elif sys.platform == "darwin":
        base = Path.home() / "Library" / "Caches"
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "rotorcosim" / "kernel"


def _zig_version() -> str:
    try:
        return metadata.version("ziglang")
    except metadata.PackageNotFoundError:
        raise KernelUnavailable(
            "the Zig toolchain is not installed (pip install ziglang; it is a dependency of rotorcosim)"
        ) from None


def _compile(source: Path, target: str, out: Path) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=out.stem + ".", suffix=out.suffix + ".tmp", dir=out.parent)
    os.close(fd)
    cmd = [sys.executable, "-m", "ziglang", "cc", "-target", target, *FLAGS, "-o", tmp, str(source)]
    try:
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=COMPILE_TIMEOUT, check=False)
        except subprocess.TimeoutExpired:
            raise KernelUnavailable(f"compiling {source.name} took more than {COMPILE_TIMEOUT:g} s") from None
        if proc.returncode != 0:
            first = next((ln for ln in proc.stderr.splitlines() if ln.strip()), f"exit code {proc.returncode}")
            raise KernelUnavailable(f"compiling {source.name} failed: {first}")
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def load_library(source: Path = SOURCE) -> ctypes.CDLL:
    """The compiled kernel, compiled on first use and cached by the hash of source, flags and toolchain.

    Raises
    ------
    KernelUnavailable
        No Zig toolchain, an unsupported platform, or a failed compilation.
    """
    target, suffix = _target()
    text = source.read_bytes()
    key = hashlib.sha256(b"\0".join([text, " ".join(FLAGS).encode(), target.encode(),
                                     _zig_version().encode()])).hexdigest()[:20]
    if key in _LOADED:
        return _LOADED[key]
    name = f"{source.stem}-{key}{suffix}"
    path = cache_dir() / name
    if not path.is_file():
        try:
            _compile(source, target, path)
        except OSError as exc:  # an unwritable cache (read-only home): compile into the temp folder instead
            user = os.getuid() if hasattr(os, "getuid") else 0
            path = Path(tempfile.gettempdir()) / f"rotorcosim-kernel-{user}" / name
            try:
                if not path.is_file():
                    _compile(source, target, path)
            except OSError:
                raise KernelUnavailable(f"cannot write the compiled kernel to {cache_dir()}: {exc}") from None
    try:
        lib = ctypes.CDLL(str(path))
    except OSError as exc:
        raise KernelUnavailable(f"cannot load the compiled kernel {path}: {exc}") from None
    _LOADED[key] = lib
    return lib
