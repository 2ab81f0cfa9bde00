"""WKT text files: one geometry, or one per line; an EWKT ``SRID=xxxx;`` prefix names the CRS.

WKT carries no CRS of its own: without ``SRID=`` the coordinates are taken as WGS84 lon/lat unless
``assume_crs`` says otherwise.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from farmcover.errors import FieldImportError
from farmcover.field.limits import read_bytes
from farmcover.field.model import RawFeature, RawSource

_SRID = re.compile(r"^\s*SRID\s*=\s*(\d+)\s*;\s*", re.IGNORECASE)


def read_wkt(path: Path) -> RawSource:
    import shapely

    try:
        text = read_bytes(path).decode("utf-8-sig")
    except UnicodeDecodeError:
        raise FieldImportError(f"{path}: WKT file is not UTF-8 text") from None
    lines = [ln.strip() for ln in text.splitlines() if ln.strip() and not ln.strip().startswith("#")]
    # one geometry may span lines: join unless every line starts a geometry by itself
    starts = [
        bool(re.match(r"^(SRID\s*=\s*\d+\s*;\s*)?[A-Za-z]+\s*(Z|M|ZM)?\s*\(", ln, re.I)) for ln in lines
    ]
    chunks = lines if lines and all(starts) else [" ".join(lines)]
    crs: str | None = None
    features: list[RawFeature] = []
    for i, chunk in enumerate(chunks):
        m = _SRID.match(chunk)
        if m:
            crs = f"EPSG:{m.group(1)}"
            chunk = chunk[m.end() :]
        notes: list[str] = []
        try:
            with np.errstate(invalid="ignore"):  # NaN vertices are refused with a message by read_field
                geom = shapely.from_wkt(chunk)
        except shapely.errors.GEOSException as exc:
            if "closed" not in str(exc):
                raise FieldImportError(f"{path}: line {i + 1}: not valid WKT ({exc})") from None
            with np.errstate(invalid="ignore"):
                geom = shapely.from_wkt(chunk, on_invalid="fix")
            notes.append("closed an unclosed ring")
        features.append(RawFeature(index=i, name=f"feature {i}", geometry=geom, notes=notes))
    if not features:
        raise FieldImportError(f"{path}: the WKT file is empty")
    return RawSource(path=path, format="WKT", features=features, crs=crs, default_crs="EPSG:4326")
