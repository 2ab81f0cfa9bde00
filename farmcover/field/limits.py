"""Guards on untrusted field files: file size, zip archives (KMZ, zipped Shapefiles, ISOXML), XML.

Each limit can be raised through an environment variable when a trusted file needs more; every refusal
says which limit was hit and how to raise it.
"""

from __future__ import annotations

import os
import shutil
import stat
import zipfile
import zlib
from pathlib import Path, PurePosixPath
from typing import Any

from farmcover.errors import FieldImportError, LimitExceededError

#: environment variable → (default, meaning)
_DEFAULTS = {
    "FARMCOVER_MAX_FIELD_MB": (256, "largest field file read, MB"),
    "FARMCOVER_MAX_UNZIPPED_MB": (512, "largest total unpacked size of a zip/KMZ, MB"),
    "FARMCOVER_MAX_ZIP_RATIO": (100, "largest unpacked/packed size ratio of a zip member"),
    "FARMCOVER_MAX_ZIP_MEMBERS": (10_000, "most members in a zip/KMZ"),
}


def limit(name: str) -> int:
    """Current value of a limit (environment variable, else the default)."""
    default = _DEFAULTS[name][0]
    raw = os.environ.get(name)
    if raw is None:
        return default
    try:
        value = int(raw)
    except ValueError:
        raise FieldImportError(f"{name}={raw!r} is not a whole number") from None
    if value <= 0:
        raise FieldImportError(f"{name}={raw!r} must be positive")
    return value


def special_file_kind(path: Path) -> str | None:
    """What ``path`` is when it exists and is neither a regular file nor a folder (``"a FIFO"``), else None.

    Opening a FIFO blocks until something writes to it, and a device can be read forever, so such paths
    are refused before they are opened. Symbolic links are followed.
    """
    try:
        mode = path.stat().st_mode
    except OSError:
        return None
    if stat.S_ISREG(mode) or stat.S_ISDIR(mode):
        return None
    for test, kind in (
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return kind
    return "a special file"


def check_regular_file(path: Path, what: str = "field file") -> None:
    """Refuse a FIFO, device or socket before anything opens it.

    Raises:
        FieldImportError: naming the path and what it is.
    """
    kind = special_file_kind(path)
    if kind is not None:
        raise FieldImportError(f"{path}: the {what} is {kind}, not a regular file; refused before opening it")


def check_file_size(path: Path) -> int:
    """Size of ``path`` in bytes; refuses special files and files over ``FARMCOVER_MAX_FIELD_MB``."""
    check_regular_file(path)
    size = path.stat().st_size
    max_mb = limit("FARMCOVER_MAX_FIELD_MB")
    if size > max_mb * 1_000_000:
        raise LimitExceededError(
            f"{path}: {size:,} bytes is more than the {max_mb} MB limit for field files; "
            f"if the file is trusted, raise it with FARMCOVER_MAX_FIELD_MB={size // 1_000_000 + 1}"
        )
    return size


def read_bytes(path: Path) -> bytes:
    """The file's bytes, size-checked."""
    check_file_size(path)
    return path.read_bytes()


def safe_zip_members(path: Path) -> list[zipfile.ZipInfo]:
    """The members of a zip archive, refused before anything is unpacked when sizes or ratios are too large.

    The check uses the sizes the archive declares; :func:`extract_zip` also stops if a member unpacks to
    more than it declared.
    """
    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as exc:
        raise FieldImportError(f"{path}: not a readable zip archive ({exc})") from None
    with zf:
        infos = zf.infolist()
    max_members = limit("FARMCOVER_MAX_ZIP_MEMBERS")
    if len(infos) > max_members:
        raise LimitExceededError(
            f"{path}: the archive has {len(infos):,} members, more than the limit of {max_members:,}; "
            f"if it is trusted, raise it with FARMCOVER_MAX_ZIP_MEMBERS={len(infos)}"
        )
    max_ratio = limit("FARMCOVER_MAX_ZIP_RATIO")
    total = 0
    for info in infos:
        if info.is_dir():
            continue
        total += info.file_size
        packed = max(info.compress_size, 1)
        ratio = info.file_size / packed
        if info.file_size > 1_000_000 and ratio > max_ratio:
            raise LimitExceededError(
                f"{path}: member {info.filename!r} declares {info.file_size:,} bytes unpacked from "
                f"{info.compress_size:,} packed (ratio {ratio:,.0f}, limit {max_ratio}); a zip bomb? "
                f"If the archive is trusted, raise the limit with FARMCOVER_MAX_ZIP_RATIO={int(ratio) + 1}"
            )
    max_mb = limit("FARMCOVER_MAX_UNZIPPED_MB")
    if total > max_mb * 1_000_000:
        raise LimitExceededError(
            f"{path}: the archive declares {total:,} bytes unpacked, more than the {max_mb} MB limit; "
            f"if it is trusted, raise it with FARMCOVER_MAX_UNZIPPED_MB={total // 1_000_000 + 1}"
        )
    return infos


def _safe_member_path(name: str) -> PurePosixPath | None:
    p = PurePosixPath(name.replace("\\", "/"))
    if p.is_absolute() or ".." in p.parts or not p.parts:
        return None
    return p


def read_zip_member(path: Path, info: zipfile.ZipInfo) -> bytes:
    """One member's bytes, stopping if it unpacks to more than it declared."""
    try:
        with zipfile.ZipFile(path) as zf, zf.open(info) as fh:
            data = fh.read(info.file_size + 1)
    except (zipfile.BadZipFile, OSError, EOFError, zlib.error) as exc:
        raise FieldImportError(f"{path}: member {info.filename!r} is damaged ({exc})") from None
    if len(data) > info.file_size:
        raise FieldImportError(f"{path}: member {info.filename!r} unpacks to more than it declares")
    return data


def extract_zip(path: Path, dest: Path) -> list[Path]:
    """Unpack a checked archive into ``dest`` (member paths that escape ``dest`` are refused)."""
    infos = safe_zip_members(path)
    out: list[Path] = []
    with zipfile.ZipFile(path) as zf:
        for info in infos:
            rel = _safe_member_path(info.filename)
            if rel is None:
                raise FieldImportError(f"{path}: member {info.filename!r} has an unsafe path")
            target = dest.joinpath(*rel.parts)
            if info.is_dir():
                target.mkdir(parents=True, exist_ok=True)
                continue
            target.parent.mkdir(parents=True, exist_ok=True)
            written = 0
            try:
                with zf.open(info) as src, open(target, "wb") as dst:
                    while chunk := src.read(1 << 20):
                        written += len(chunk)
                        if written > info.file_size:
                            raise FieldImportError(
                                f"{path}: member {info.filename!r} unpacks to more than it declares"
                            )
                        dst.write(chunk)
            except (zipfile.BadZipFile, OSError, EOFError, zlib.error) as exc:
                raise FieldImportError(f"{path}: member {info.filename!r} is damaged ({exc})") from None
            out.append(target)
    return out


def parse_xml(data: bytes, where: str) -> Any:
    """Parse untrusted XML with defusedxml: DTDs, entities and external references are refused.

    Raises:
        FieldImportError: not XML, junk before the XML declaration, a DOCTYPE/entity, or not well-formed.
    """
    import defusedxml
    import defusedxml.ElementTree as DET

    body = data[3:] if data.startswith(b"\xef\xbb\xbf") else data
    stripped = body.lstrip()
    if not stripped.startswith(b"<"):
        decl = body.find(b"<?xml")
        if decl > 0:
            raise FieldImportError(
                f"{where}: {decl} bytes of junk before the XML declaration "
                f"(starts with {body[:16]!r}); the file is damaged or not XML"
            )
        raise FieldImportError(f"{where}: not an XML file (starts with {body[:16]!r})")
    try:
        return DET.fromstring(stripped, forbid_dtd=True, forbid_entities=True, forbid_external=True)
    except defusedxml.DTDForbidden:
        raise FieldImportError(
            f"{where}: XML with a DOCTYPE declaration is refused (protection against XXE and entity bombs)"
        ) from None
    except (defusedxml.EntitiesForbidden, defusedxml.ExternalReferenceForbidden):
        raise FieldImportError(
            f"{where}: XML entity declarations are refused (protection against XXE and billion-laughs bombs)"
        ) from None
    except DET.ParseError as exc:
        raise FieldImportError(f"{where}: not well-formed XML ({exc})") from None


def local_name(tag: Any) -> str:
    """Tag without its ``{namespace}``."""
    t = str(tag)
    return t.rsplit("}", 1)[-1]


def rmtree_quiet(path: Path) -> None:
    shutil.rmtree(path, ignore_errors=True)
