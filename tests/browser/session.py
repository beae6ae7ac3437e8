"""How the browser tests start Debian's chromium (flags from ../shared/STYLE.md) and where they keep
screenshots (``AUV_STUDIO_ARTIFACTS``, default ``test-artifacts/``)."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-unsafe-swiftshader",
]
ARTIFACTS = Path(
    os.environ.get("AUV_STUDIO_ARTIFACTS", Path(__file__).resolve().parents[2] / "test-artifacts")
)
