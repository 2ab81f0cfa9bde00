"""Export a set of drone paths as mission files: the formats, the file names, one all-or-nothing write.

Files written into ``out`` for a plan named ``NAME`` (sanitised) with drones ``0..k-1``:

===========  ======================================  ================================================
format       per drone                               combined
===========  ======================================  ================================================
``plan``     ``NAME_drone<i>.plan``                  –
``wpl``      ``NAME_drone<i>.waypoints``             –
``kml``      ``NAME_drone<i>.kml``                   ``NAME.kml`` (field + every drone)
``geojson``  ``NAME_drone<i>.geojson``               ``NAME.geojson``
``csv``      ``NAME_drone<i>.csv``                   ``NAME.csv``
``png``      –                                       ``NAME.png`` (field, regions, paths)
===========  ======================================  ================================================
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from farmcover.errors import ExportError
from farmcover.export.csv_table import render_csv
from farmcover.export.files import prepare_out_dir, safe_stem, write_all
from farmcover.export.geojson import render_geojson
from farmcover.export.geometry import fence_lonlat, field_lonlat, field_outline_m
from farmcover.export.kml import render_kml
from farmcover.export.mission import Mission, mission_from_path
from farmcover.export.qgc import FIRMWARE, render_plan, render_wpl
from farmcover.field.grid import FieldGrid

#: every format, in the order files are listed
FORMATS = ("plan", "wpl", "kml", "geojson", "csv", "png")
EXTENSIONS = {
    "plan": "plan",
    "wpl": "waypoints",
    "kml": "kml",
    "geojson": "geojson",
    "csv": "csv",
    "png": "png",
}


def parse_formats(spec: str | Iterable[str] | None) -> tuple[str, ...]:
    """Formats from ``"plan,wpl"`` (or a list); every format when ``None`` or ``"all"``.

    Raises:
        ExportError: an unknown or empty format name.
    """
    if spec is None:
        return FORMATS
    items = spec.split(",") if isinstance(spec, str) else list(spec)
    names = [x.strip().lower() for x in items if x.strip()]
    if names == ["all"]:
        return FORMATS
    if not names:
        raise ExportError(f"--format: no format given (choose from {','.join(FORMATS)})")
    for n in names:
        if n not in FORMATS:
            raise ExportError(f"--format: unknown format {n!r} (choose from {','.join(FORMATS)})")
    return tuple(f for f in FORMATS if f in names)


@dataclass(frozen=True, eq=False)
class MissionSet:
    """The missions of every drone of one plan, with what is needed to draw and export them."""

    name: str
    grid: FieldGrid
    paths: list[NDArray[np.int64]]
    missions: list[Mission]
    planner: str = ""
    regions: NDArray[np.int32] | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def stem(self) -> str:
        """The sanitised file-name stem."""
        return safe_stem(self.name, fallback="mission")


def build_missions(
    grid: FieldGrid,
    paths: Sequence[object],
    *,
    altitude_m: float,
    speed_mps: float,
    name: str,
    planner: str = "",
    regions: NDArray[np.int32] | None = None,
    altitude_step_m: float = 0.0,
) -> MissionSet:
    """Turn one cell path per drone into missions (see :func:`farmcover.export.mission.mission_from_path`).

    Drone ``i`` flies at ``altitude_m + i · altitude_step_m`` (vertical separation between drones whose paths
    cross).
    """
    if not paths:
        raise ExportError(f"{name}: no drone paths to export")
    if altitude_step_m < 0:
        raise ExportError(f"--altitude-step: must be 0 or more metres (got {altitude_step_m:g})")
    checked = [np.asarray(p, dtype=np.int64).reshape(-1, 2) for p in paths]
    missions = [
        mission_from_path(grid, p, altitude_m=altitude_m + i * altitude_step_m, speed_mps=speed_mps, drone=i)
        for i, p in enumerate(checked)
    ]
    return MissionSet(
        name=name, grid=grid, paths=checked, missions=missions, planner=planner, regions=regions
    )


def render_files(
    plan: MissionSet, formats: Sequence[str] = FORMATS, *, firmware: str = "px4"
) -> dict[str, bytes]:
    """Every file of the export as ``{file name: content}``, rendered in memory (nothing written yet)."""
    if firmware not in FIRMWARE:
        raise ExportError(f"--firmware: unknown firmware {firmware!r} (choose from {','.join(FIRMWARE)})")
    stem = plan.stem
    grid = plan.grid
    outline = field_outline_m(grid)
    field_polys = field_lonlat(grid, outline) if {"kml", "geojson"} & set(formats) else []
    fence = fence_lonlat(grid, outline_m=outline) if "plan" in formats else []
    renderers: dict[str, Callable[[Sequence[Mission]], bytes]] = {
        "kml": lambda ms: render_kml(field_polys, ms, plan.name),
        "geojson": lambda ms: render_geojson(field_polys, ms, plan.name),
        "csv": render_csv,
    }
    files: dict[str, bytes] = {}
    for fmt in formats:
        ext = EXTENSIONS[fmt]
        if fmt != "png":
            for m in plan.missions:
                name = f"{stem}_drone{m.drone}.{ext}"
                if fmt == "plan":
                    files[name] = render_plan(m, fence, firmware=firmware)
                elif fmt == "wpl":
                    files[name] = render_wpl(m)
                else:
                    files[name] = renderers[fmt]([m])
        if fmt in renderers:
            files[f"{stem}.{ext}"] = renderers[fmt](plan.missions)
        elif fmt == "png":
            from farmcover.export.picture import render_png

            title = f"{plan.name}: {len(plan.missions)} drone(s)" + (
                f", {plan.planner}" if plan.planner else ""
            )
            files[f"{stem}.png"] = render_png(grid, plan.paths, plan.missions, title, plan.regions, outline)
    return files


def export_missions(
    plan: MissionSet, out: str | Path, formats: str | Iterable[str] | None = None, *, firmware: str = "px4"
) -> list[Path]:
    """Render and write every file of ``plan`` into ``out`` (created if missing), all or nothing.

    Returns:
        the paths written.

    Raises:
        ExportError: unknown format, ``out`` is a file, or the disk refused a write; the folder then holds
            no new or partial file.
    """
    fmts = parse_formats(formats)
    out_path = Path(out).expanduser()
    if out_path.exists() and not out_path.is_dir():
        raise ExportError(f"{out_path}: --out must be a folder, but it is a file")
    files = render_files(plan, fmts, firmware=firmware)  # everything in memory before the folder is touched
    return write_all(prepare_out_dir(out_path), files)
