"""Safe handling of untrusted archives (``.ssp``, ``.fmu``) and XML files.

SSP and FMU files are zip archives that users download and exchange, so they are treated as untrusted:

* zip members with an absolute path, a drive letter, a ``..`` component, a symbolic-link mode, an
  implausible uncompressed size or an implausible number of members are refused before anything is written;
* XML is parsed with entity expansion, DTD loading and network access off, and a document that declares a
  DOCTYPE with entities (the "billion laughs" family) is refused rather than parsed.
"""

from __future__ import annotations

import stat
import zipfile
from pathlib import Path, PurePosixPath

from lxml import etree

from orchestrator.errors import SspError

__all__ = ["MAX_ARCHIVE_BYTES", "MAX_ARCHIVE_MEMBERS", "check_zip_members", "safe_extract", "parse_xml"]

#: Largest total uncompressed size accepted for one archive [bytes]; guards against zip bombs.
MAX_ARCHIVE_BYTES = 4 * 1024**3
#: Most members accepted in one archive; guards against archives that exhaust inodes (or time).
MAX_ARCHIVE_MEMBERS = 50_000


def check_zip_members(
    archive: zipfile.ZipFile,
    name: str,
    *,
    max_bytes: int = MAX_ARCHIVE_BYTES,
    max_members: int = MAX_ARCHIVE_MEMBERS,
) -> None:
    """Refuse an archive whose members could escape the extraction directory.

    Parameters
    ----------
    archive : zipfile.ZipFile
        The open archive.
    name : str
        The archive's file name, used in error messages.
    max_bytes : int, optional
        Upper bound of the summed uncompressed member sizes [bytes].
    max_members : int, optional
        Upper bound of the number of members.

    Raises
    ------
    SspError
        Naming the archive and the offending member.
    """
    total = 0
    members = archive.infolist()
    if len(members) > max_members:
        raise SspError(
            f"{name}: archive has {len(members)} members, more than the limit of {max_members}; "
            "refusing to extract"
        )
    for info in members:
        member = info.filename
        posix = PurePosixPath(member.replace("\\", "/"))
        if posix.is_absolute() or (posix.parts and posix.parts[0].endswith(":")) or member.startswith("/"):
            raise SspError(f"{name}: archive member {member!r} has an absolute path; refusing to extract")
        if ".." in posix.parts:
            raise SspError(
                f"{name}: archive member {member!r} leaves the extraction directory ('..'); "
                "refusing to extract"
            )
        mode = info.external_attr >> 16
        if stat.S_ISLNK(mode):
            raise SspError(f"{name}: archive member {member!r} is a symbolic link; refusing to extract")
        total += info.file_size
        if total > max_bytes:
            raise SspError(f"{name}: archive expands to more than {max_bytes} bytes; refusing to extract")


def safe_extract(path: str | Path, dest: str | Path) -> Path:
    """Extract the zip archive ``path`` into ``dest`` after :func:`check_zip_members`.

    Parameters
    ----------
    path : path-like
        The archive (``.ssp`` or ``.fmu``).
    dest : path-like
        The directory to extract into (created if missing).

    Returns
    -------
    pathlib.Path
        ``dest``, resolved.
    """
    path = Path(path)
    dest = Path(dest).resolve()
    try:
        archive = zipfile.ZipFile(path)
    except (OSError, zipfile.BadZipFile) as exc:
        raise SspError(f"{path}: not a readable zip archive ({exc})") from None
    with archive:
        check_zip_members(archive, str(path))
        for info in archive.infolist():
            target = (dest / info.filename).resolve()
            # Second line of defence: whatever the name normalisation did, stay below dest.
            if dest != target and dest not in target.parents:
                raise SspError(f"{path}: archive member {info.filename!r} leaves the extraction directory")
        dest.mkdir(parents=True, exist_ok=True)
        archive.extractall(dest)
    return dest


def _parser() -> etree.XMLParser:
    return etree.XMLParser(
        resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False, remove_comments=False
    )


def parse_xml(path: str | Path, *, error=SspError) -> etree._ElementTree:
    """Parse an XML file without expanding entities or touching the network.

    Parameters
    ----------
    path : path-like
        The XML file.
    error : type, optional
        Exception class raised on failure (called with one message string).

    Returns
    -------
    lxml.etree._ElementTree
        The parsed document; elements carry ``sourceline``.

    Raises
    ------
    error
        With ``file:line`` for malformed XML, and for any DOCTYPE that declares entities.
    """
    path = Path(path)
    try:
        tree = etree.parse(str(path), _parser())
    except OSError as exc:
        raise error(f"{path}: cannot read ({exc})") from None
    except etree.XMLSyntaxError as exc:
        line = exc.lineno if exc.lineno is not None else "?"
        raise error(f"{path}:{line}: malformed XML: {exc.msg}") from None
    dtd = tree.docinfo.internalDTD
    if dtd is not None and (list(dtd.iterentities()) or "<!ENTITY" in (tree.docinfo.doctype or "")):
        raise error(
            f"{path}:1: XML declares entities in a DOCTYPE; entity definitions are refused "
            "(possible entity-expansion attack)"
        )
    return tree
