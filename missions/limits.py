"""Bounds and names the formats set on documents, import-free (the command line's help names them)."""

__all__ = ["MAX_TRAINING_MISSIONS", "MAX_CLEARANCE_MARGIN_M", "IMPORT_FORMATS", "EXPORT_FORMATS"]

# missions one rule set may be trained on (``auv-rules/1`` provenance, ``optimize``)
MAX_TRAINING_MISSIONS = 8
# the largest margin of the optimisers' clearance term (``planner.fitness``), m
MAX_CLEARANCE_MARGIN_M = 20.0

# the file formats of ``missions.formats`` (``auv-studio import/export --format``, the API's ``format``)
IMPORT_FORMATS = ("geojson", "qgc-plan", "qgc-wpl")
EXPORT_FORMATS = ("geojson", "qgc-plan", "qgc-wpl", "moos", "moos-config")
