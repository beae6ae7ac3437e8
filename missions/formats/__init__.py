"""Missions in and out of the formats operators already use, on the globe (``missions.geodetic``).

Import: GeoJSON, QGroundControl ``.plan`` and ``QGC WPL 110`` waypoint lists become an
``auv-mission/1`` document (optionally laid over a base mission). Export: GeoJSON, ``.plan``,
``QGC WPL 110``, and the MOOS-IvP behaviour file and ``.moos`` origin block. Currents come in from
CF-NetCDF (:mod:`missions.formats.netcdf_current`). Every importer names the place in the source
file that it cannot represent; every warning (a command skipped, a layer chosen) is returned, never
printed.
"""

from __future__ import annotations

from missions.formats.registry import (
    EXPORT_FORMATS,
    IMPORT_FORMATS,
    Exported,
    Imported,
    export_mission,
    import_mission,
)

__all__ = ["IMPORT_FORMATS", "EXPORT_FORMATS", "Imported", "Exported", "import_mission", "export_mission"]
