"""Mission export: drone cell paths to QGroundControl ``.plan``, ``QGC WPL 110``, KML, GeoJSON, CSV and PNG.

See docs/missions.md for the formats, coordinate orders and altitude frames::

    from farmcover.export import build_missions, export_missions

    plan = build_missions(grid, paths, altitude_m=60, speed_mps=8, name="field7")
    export_missions(plan, "missions/", "plan,kml")
"""

from __future__ import annotations

from farmcover.export.mission import Mission, collapse_path, mission_from_path
from farmcover.export.writer import (
    FORMATS,
    MissionSet,
    build_missions,
    export_missions,
    parse_formats,
    render_files,
    summary_rows,
)

__all__ = [
    "FORMATS",
    "Mission",
    "MissionSet",
    "build_missions",
    "collapse_path",
    "export_missions",
    "mission_from_path",
    "parse_formats",
    "render_files",
    "summary_rows",
]
