"""Bounds the formats set on documents, import-free (the command line's help names them)."""

__all__ = ["MAX_TRAINING_MISSIONS"]

# missions one rule set may be trained on (``auv-rules/1`` provenance, ``optimize``)
MAX_TRAINING_MISSIONS = 8
