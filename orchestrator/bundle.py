"""Folders that travel with Dask tasks: a system's SSD, parameter sets and FMUs, content-addressed.

A sweep on an existing cluster cannot assume that the workers share the client's working directory or file
system: a task that carries ``"examples/hmbtr"`` finds nothing (or another folder of that name) on a worker
started elsewhere. The client therefore packs each folder a task needs into a :class:`FolderBundle` (a zip
held in memory, named by the SHA-256 of its content), :func:`orchestrator.sweep.map_points` scatters the
bundles to the workers once (Dask keeps them in worker memory, so each worker receives each bundle once,
whatever the number of tasks), and the worker unpacks each one once into its user cache folder
(:func:`cache_root`), named by the digest. Paths inside a task stay the client's absolute paths; :func:`resolve` maps a
path under a bundled folder to the worker's copy.

The archive is deterministic (sorted members, fixed timestamps), so the same folder gives the same digest
on every client and an unchanged system is never unpacked twice on a worker. Unpacking goes through
:func:`orchestrator.safety.safe_extract` (member count, size and path checks).
"""

from __future__ import annotations

import hashlib
import io
import os
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

from fmus.errors import RotorcosimError

__all__ = ["FolderBundle", "WorkerPayload", "bundles_for_files", "install", "resolve", "MAX_BUNDLE_BYTES"]

MAX_BUNDLE_BYTES = 2 * 1024**3  # a system folder larger than this is not sent over the network
_SKIP_DIRS = {"__pycache__", ".git", ".ipynb_checkpoints"}
_FIXED_TIME = (2020, 1, 1, 0, 0, 0)

# Worker side: origin folder (client's absolute path) -> unpacked local folder.
_INSTALLED: dict[str, Path] = {}


@dataclass(frozen=True)
class FolderBundle:
    """A folder packed for the workers.

    Attributes
    ----------
    origin : str
        Absolute path of the folder on the client (the key that :func:`resolve` maps).
    digest : str
        SHA-256 of the archive, hex.
    data : bytes
        The zip archive.
    """

    origin: str
    digest: str
    data: bytes

    @classmethod
    def from_folder(cls, folder) -> FolderBundle:
        """Pack ``folder`` (every file below it, hidden folders and ``__pycache__`` left out).

        Raises
        ------
        RotorcosimError
            The folder does not exist or is larger than :data:`MAX_BUNDLE_BYTES`.
        """
        root = Path(folder).resolve()
        if not root.is_dir():
            raise RotorcosimError(f"{folder}: not a folder, cannot send it to the Dask workers")
        files = []
        total = 0
        for dirpath, dirnames, filenames in os.walk(root):
            dirnames[:] = sorted(d for d in dirnames if d not in _SKIP_DIRS and not d.startswith("."))
            for name in sorted(filenames):
                path = Path(dirpath) / name
                if name.startswith(".") or not path.is_file():
                    continue
                total += path.stat().st_size
                if total > MAX_BUNDLE_BYTES:
                    raise RotorcosimError(
                        f"{root}: more than {MAX_BUNDLE_BYTES // 1024**2} MB of files, too large to send to "
                        "the Dask workers; keep only the system's SSD, parameter sets and FMUs in its folder"
                    )
                files.append(path)
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as z:
            for path in files:
                info = zipfile.ZipInfo(path.relative_to(root).as_posix(), date_time=_FIXED_TIME)
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                z.writestr(info, path.read_bytes())
        data = buf.getvalue()
        return cls(str(root), hashlib.sha256(data).hexdigest(), data)

    def __repr__(self) -> str:  # the archive itself is not worth printing
        return f"FolderBundle({self.origin!r}, {self.digest[:12]}, {len(self.data)} bytes)"


@dataclass(frozen=True)
class WorkerPayload:
    """What every task of a sweep needs besides its point: the client's version and the bundles."""

    version: str
    bundles: tuple[FolderBundle, ...] = ()


def bundles_for_files(paths) -> tuple[FolderBundle, ...]:
    """One bundle per distinct folder holding one of ``paths`` (e.g. the ``resources/`` of some FMUs)."""
    folders = sorted({os.path.dirname(os.path.abspath(str(p))) for p in paths})
    return tuple(FolderBundle.from_folder(f) for f in folders)


def cache_root() -> Path:
    """Where workers unpack bundles: ``$ROTORCOSIM_BUNDLE_CACHE``, else the user's cache folder
    (``$XDG_CACHE_HOME/rotorcosim/bundles`` or ``~/.cache/rotorcosim/bundles``), not the temp folder: a
    content-addressed copy is reused by every later sweep of the same system."""
    if os.environ.get("ROTORCOSIM_BUNDLE_CACHE"):
        return Path(os.environ["ROTORCOSIM_BUNDLE_CACHE"])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "rotorcosim" / "bundles"


def _unpack(bundle: FolderBundle) -> Path:
    from orchestrator.safety import safe_extract

    target = cache_root() / bundle.digest
    if (target / ".complete").exists():
        return target
    if hashlib.sha256(bundle.data).hexdigest() != bundle.digest:
        raise RotorcosimError(f"bundle of {bundle.origin}: content does not match its digest (corrupted in transit)")
    target.parent.mkdir(parents=True, exist_ok=True)
    # Unpack beside the target and rename: two worker processes on one machine may unpack the same bundle.
    tmp = Path(tempfile.mkdtemp(prefix=f".{bundle.digest[:12]}-", dir=target.parent))
    archive = tmp.with_suffix(".zip")
    archive.write_bytes(bundle.data)
    try:
        safe_extract(archive, tmp)
    finally:
        archive.unlink()
    (tmp / ".complete").write_text(bundle.origin)
    try:
        os.replace(tmp, target)
    except OSError:  # another process won the race: its copy is identical
        import shutil

        shutil.rmtree(tmp, ignore_errors=True)
    return target


def install(payload: WorkerPayload) -> None:
    """Worker side: refuse another rotorcosim version, unpack the bundles (once) and register them.

    Raises
    ------
    RotorcosimError
        The worker runs another version of rotorcosim than the client.
    """
    from orchestrator import __version__

    if payload.version != __version__:
        raise RotorcosimError(
            f"Dask worker runs rotorcosim {__version__}, the client {payload.version}: install the same "
            "version on the workers"
        )
    for bundle in payload.bundles:
        if bundle.origin not in _INSTALLED or not _INSTALLED[bundle.origin].name == bundle.digest:
            _INSTALLED[bundle.origin] = _unpack(bundle)


def resolve(path) -> str:
    """The local path of ``path``: inside an installed bundle when it lies under a bundled origin folder.

    On the client (nothing installed) the path is returned unchanged.
    """
    if not _INSTALLED:
        return str(path)
    p = os.path.abspath(str(path))
    best = None
    for origin, local in _INSTALLED.items():
        if p == origin or p.startswith(origin.rstrip(os.sep) + os.sep):
            if best is None or len(origin) > len(best[0]):
                best = (origin, local)
    if best is None:
        return str(path)
    rel = os.path.relpath(p, best[0])
    return str(best[1] if rel == "." else best[1] / rel)
