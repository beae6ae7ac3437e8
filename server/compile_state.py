"""What a queued or running run or job is waiting for, for the API's ``note`` (and the studio)."""

from __future__ import annotations

from planner.jit import COMPILE_NOTE, kernels_compiled
from server.store import ACTIVE_STATUSES

__all__ = ["waiting_note"]


def waiting_note(status: str) -> str | None:
    """The compiler's note while the closed loop's kernels are not yet cached, else None."""
    if status in ACTIVE_STATUSES and not kernels_compiled():
        return COMPILE_NOTE
    return None
