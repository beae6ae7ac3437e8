"""AUV planner core: pure numpy/scipy/numba, batch-first.

Knows nothing of pydantic, HTTP or viewers. Every state array has a leading batch axis (one row per
vehicle or candidate); a single run is a batch of one.
"""

__all__: list[str] = []
