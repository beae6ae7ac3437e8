"""Sample files for the format tests, written by hand after each format's published description."""

from __future__ import annotations

from pathlib import Path

SAMPLES = Path(__file__).resolve().parent / "samples"
EXAMPLES = Path(__file__).resolve().parents[3] / "missions" / "examples"
