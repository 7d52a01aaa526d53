"""Content-addressed cache of unpacked FMUs: one copy per distinct archive, reused by every run and instance.

An FMU must be unpacked before its shared library can be loaded. Unpacking into a fresh temporary folder per
run (what FMPy's ``extract`` does by default) leaves one copy per run behind: thousands of runs of a sweep
fill a disk. Here an archive is unpacked once into ``<cache>/<sha256 of the archive>/`` and found there by
every later run, instance and worker process of the machine:

* the key is the archive's content (an edited FMU is a new entry; a copy of the same FMU elsewhere is not);
* unpacking goes to a private folder beside the entry and is renamed into place, so two processes racing
  for the same FMU both end with one complete entry and nobody sees a half-unpacked one;
* the archive is checked first (:func:`orchestrator.safety.check_zip_members`: paths that leave the folder,
  links, more than :data:`MAX_FMU_MEMBERS` members or :data:`MAX_FMU_BYTES` bytes are refused);
* each use refreshes the entry's time; :func:`prune` removes entries unused for ``max_age_days``, entries
  whose archive no longer exists once unused for an hour, and the least recently used ones beyond
  ``max_bytes``; a process that added an entry prunes with the defaults at
  exit, and ``rotorcosim cache --prune`` / ``--clear`` do it by hand.

Location: ``ROTORCOSIM_FMU_CACHE`` if set, else ``$XDG_CACHE_HOME/rotorcosim/fmus`` (``~/.cache/...``),
else (no writable home) ``<temp>/rotorcosim-fmus``.
"""

from __future__ import annotations

import atexit
import hashlib
import json
import os
import shutil
import tempfile
import time
import zipfile
from pathlib import Path

from orchestrator.safety import check_zip_members, safe_extract

__all__ = ["cache_dir", "unpack", "prune", "entries", "MAX_FMU_MEMBERS", "MAX_FMU_BYTES"]

#: Most members an FMU archive may have (a real FMU has tens to a few thousand).
MAX_FMU_MEMBERS = 20_000
#: Largest total uncompressed size of an FMU [bytes].
MAX_FMU_BYTES = 2 * 1024**3
#: Defaults of the automatic prune: entries unused this long go [days] ...
MAX_AGE_DAYS = 30.0
#: ... and the least recently used beyond this total size [bytes].
MAX_CACHE_BYTES = 4 * 1024**3
#: Entries used this recently are never pruned automatically (a run may still be loading them) [s].
GRACE_S = 3600.0
_META = ".rotorcosim-cache.json"
_added = False
_memo: dict[tuple, Path] = {}


def cache_dir() -> Path:
    """The cache folder (created if missing)."""
    env = os.environ.get("ROTORCOSIM_FMU_CACHE")
    if env:
        root = Path(env)
    else:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        root = Path(base) / "rotorcosim" / "fmus"
        try:
            root.mkdir(parents=True, exist_ok=True)
        except OSError:
            root = Path(tempfile.gettempdir()) / "rotorcosim-fmus"
    root.mkdir(parents=True, exist_ok=True)
    return root


def _digest(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def unpack(path: str | Path) -> Path:
    """The unpacked copy of the FMU archive ``path`` (unpacked on first use).

    Raises
    ------
    zipfile.BadZipFile
        Not a zip archive.
    SspError
        A member that would leave the folder, a link, too many members or too many bytes.
    """
    global _added
    path = Path(path).resolve()
    st = path.stat()
    key = (str(path), st.st_mtime_ns, st.st_size)
    entry = _memo.get(key)
    if entry is not None and entry.is_dir():
        return entry
    with zipfile.ZipFile(path) as archive:  # check before hashing: a bomb is refused cheaply
        check_zip_members(archive, str(path), max_bytes=MAX_FMU_BYTES, max_members=MAX_FMU_MEMBERS)
        members = len(archive.infolist())
        size = sum(i.file_size for i in archive.infolist())
    root = cache_dir()
    entry = root / _digest(path)[:32]
    if not entry.is_dir():
        tmp = Path(tempfile.mkdtemp(prefix=f".{entry.name[:12]}-", dir=root))
        try:
            safe_extract(path, tmp)
            (tmp / _META).write_text(
                json.dumps({"source": str(path), "bytes": size, "members": members}), encoding="utf-8"
            )
            try:
                os.replace(tmp, entry)
            except OSError:  # another process unpacked the same archive first: its copy is identical
                pass
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)
        if not _added:
            _added = True
            atexit.register(_prune_quietly)
    os.utime(entry)  # last use, for prune
    _memo[key] = entry
    return entry


def entries() -> list[dict]:
    """The cache entries: ``{"path", "bytes", "last_used_unix_s", "source"}``, oldest use first."""
    out = []
    root = cache_dir()
    for child in root.iterdir():
        if not child.is_dir():
            continue
        if child.name.startswith("."):
            # An unpacking in progress (or abandoned by a killed process): report it only when stale.
            if time.time() - child.stat().st_mtime < GRACE_S:
                continue
            out.append({"path": child, "bytes": _tree_bytes(child), "last_used_unix_s": child.stat().st_mtime,
                        "source": None, "partial": True})
            continue
        try:
            meta = json.loads((child / _META).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            meta = {"bytes": _tree_bytes(child), "source": None}
        out.append({"path": child, "bytes": int(meta.get("bytes", 0)), "last_used_unix_s": child.stat().st_mtime,
                    "source": meta.get("source"), "partial": False})
    return sorted(out, key=lambda e: e["last_used_unix_s"])


def _tree_bytes(folder: Path) -> int:
    return sum(f.stat().st_size for f in folder.rglob("*") if f.is_file())


def prune(*, max_age_days: float = MAX_AGE_DAYS, max_bytes: int = MAX_CACHE_BYTES, everything: bool = False,
          grace_s: float = GRACE_S) -> dict:
    """Remove stale entries; return ``{"removed": n, "removed_bytes": b, "kept": n, "kept_bytes": b}``.

    Parameters
    ----------
    max_age_days : float
        Entries not used for this long are removed [days].
    max_bytes : int
        Then the least recently used entries are removed until the rest fit [bytes].
    everything : bool
        Remove every entry (``rotorcosim cache --clear``), whatever its age.
    grace_s : float
        Entries used within this time are kept (except with ``everything``) [s].
    """
    now = time.time()
    listed = entries()
    keep, drop = [], []
    for e in listed:
        age = now - e["last_used_unix_s"]
        # An entry whose archive is gone (an FMU built into a temporary folder, e.g. by a test session) is
        # kept only while in use: its content can come back only from another copy, which refreshes it.
        orphan = e["source"] is not None and not Path(e["source"]).exists()
        if everything or e["partial"] or (age > grace_s and (orphan or age > max_age_days * 86400.0)):
            drop.append(e)
        else:
            keep.append(e)
    total = sum(e["bytes"] for e in keep)
    for e in list(keep):  # oldest use first
        if total <= max_bytes:
            break
        if now - e["last_used_unix_s"] > grace_s:
            keep.remove(e)
            drop.append(e)
            total -= e["bytes"]
    for e in drop:
        shutil.rmtree(e["path"], ignore_errors=True)
    _memo.clear()
    return {"removed": len(drop), "removed_bytes": sum(e["bytes"] for e in drop), "kept": len(keep),
            "kept_bytes": total, "cache": str(cache_dir())}


def _prune_quietly() -> None:
    try:
        prune()
    except OSError:
        pass
