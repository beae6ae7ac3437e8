"""2-D geometry kernels on [north, east] coordinates: ray casting, distances, a segment index.

The segment index is a uniform grid of square buckets; bucket ``(i, j)`` lists every segment whose
bounding box comes within ``reach_m`` of the bucket, so a query point inside the bucket finds all
segments within ``reach_m`` of it in one lookup (compressed rows: ``starts (n_buckets + 1,)``,
``items (M,)``). Points outside the indexed box fall back to scanning all segments.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.jit import jit

__all__ = ["SegmentIndex", "build_segment_index", "ray_segment", "ray_segment_hit", "ray_circle",
           "point_segment_distance", "candidate_range", "point_segment_distances"]

NO_HIT = math.inf


@dataclass(frozen=True, eq=False)
class SegmentIndex:
    """Bucket index over segments (see module docstring); ``meta = [north0, east0, bucket_m, n_i, n_j]``."""

    meta: NDArray[np.float64]
    starts: NDArray[np.int64]
    items: NDArray[np.int64]


def build_segment_index(segments: NDArray[np.float64], reach_m: float, bucket_m: float | None = None,
                        pad_m: float = 0.0) -> SegmentIndex:
    """Index ``segments (S, 4)`` for queries that need every segment within ``reach_m``."""
    segs = np.asarray(segments, dtype=np.float64).reshape(-1, 4)
    bucket = float(bucket_m if bucket_m is not None else max(reach_m, 5.0))
    if segs.shape[0] == 0:
        return SegmentIndex(np.array([0.0, 0.0, bucket, 1.0, 1.0]), np.zeros(2, np.int64),
                            np.zeros(0, np.int64))
    lo_n = min(segs[:, 0].min(), segs[:, 2].min()) - reach_m - pad_m
    lo_e = min(segs[:, 1].min(), segs[:, 3].min()) - reach_m - pad_m
    hi_n = max(segs[:, 0].max(), segs[:, 2].max()) + reach_m + pad_m
    hi_e = max(segs[:, 1].max(), segs[:, 3].max()) + reach_m + pad_m
    n_i = max(1, int(math.ceil((hi_n - lo_n) / bucket)))
    n_j = max(1, int(math.ceil((hi_e - lo_e) / bucket)))
    seg_lo_n = np.minimum(segs[:, 0], segs[:, 2]) - reach_m
    seg_hi_n = np.maximum(segs[:, 0], segs[:, 2]) + reach_m
    seg_lo_e = np.minimum(segs[:, 1], segs[:, 3]) - reach_m
    seg_hi_e = np.maximum(segs[:, 1], segs[:, 3]) + reach_m
    i0 = np.clip(np.floor((seg_lo_n - lo_n) / bucket).astype(np.int64), 0, n_i - 1)
    i1 = np.clip(np.floor((seg_hi_n - lo_n) / bucket).astype(np.int64), 0, n_i - 1)
    j0 = np.clip(np.floor((seg_lo_e - lo_e) / bucket).astype(np.int64), 0, n_j - 1)
    j1 = np.clip(np.floor((seg_hi_e - lo_e) / bucket).astype(np.int64), 0, n_j - 1)
    lists: list[list[int]] = [[] for _ in range(n_i * n_j)]
    for s in range(segs.shape[0]):
        for i in range(i0[s], i1[s] + 1):
            for j in range(j0[s], j1[s] + 1):
                lists[i * n_j + j].append(s)
    starts = np.zeros(n_i * n_j + 1, dtype=np.int64)
    starts[1:] = np.cumsum([len(x) for x in lists])
    items = np.array([s for x in lists for s in x], dtype=np.int64)
    return SegmentIndex(np.array([lo_n, lo_e, bucket, n_i, n_j], dtype=np.float64), starts, items)


@jit
def candidate_range(meta, starts, n_segments, north_m, east_m):
    """``(first, last, use_items)``: the slice of ``items`` to scan for a query point, or all
    segments (``use_items = False``) when the point lies outside the index."""
    i = int(math.floor((north_m - meta[0]) / meta[2]))
    j = int(math.floor((east_m - meta[1]) / meta[2]))
    n_i = int(meta[3])
    n_j = int(meta[4])
    if i < 0 or j < 0 or i >= n_i or j >= n_j:
        return 0, n_segments, False
    b = i * n_j + j
    return starts[b], starts[b + 1], True


@jit
def ray_segment(origin_n, origin_e, dir_n, dir_e, n0, e0, n1, e1):
    """Distance along a unit ray to a segment, or ``inf`` if it misses."""
    seg_n = n1 - n0
    seg_e = e1 - e0
    rel_n = n0 - origin_n
    rel_e = e0 - origin_e
    return ray_segment_hit(dir_n, dir_e, seg_n, seg_e, rel_n, rel_e, rel_n * seg_e - rel_e * seg_n)


@jit
def ray_segment_hit(dir_n, dir_e, seg_n, seg_e, rel_n, rel_e, num_t):
    """``ray_segment`` from the segment's direction ``seg`` (end minus start), its start relative to
    the ray's origin ``rel`` and ``num_t = rel x seg``, which all rays from one origin share."""
    denom = dir_n * seg_e - dir_e * seg_n
    if abs(denom) < 1e-12:
        return NO_HIT
    num_u = rel_n * dir_e - rel_e * dir_n
    # most segments are missed: decide that on the numerators, without dividing
    if denom > 0.0:
        if num_t < 0.0 or num_u < 0.0 or num_u > denom:
            return NO_HIT
    elif num_t > 0.0 or num_u > 0.0 or num_u < denom:
        return NO_HIT
    t = num_t / denom
    u = num_u / denom
    if t < 0.0 or u < 0.0 or u > 1.0:
        return NO_HIT
    return t


@jit
def ray_circle(origin_n, origin_e, dir_n, dir_e, center_n, center_e, radius_m):
    """Distance along a unit ray to a circle (0 when the origin is inside), or ``inf``."""
    rel_n = center_n - origin_n
    rel_e = center_e - origin_e
    along = rel_n * dir_n + rel_e * dir_e
    dist2 = rel_n * rel_n + rel_e * rel_e
    r2 = radius_m * radius_m
    if dist2 <= r2:
        return 0.0
    if along <= 0.0:
        return NO_HIT
    perp2 = dist2 - along * along
    if perp2 > r2:
        return NO_HIT
    return along - math.sqrt(r2 - perp2)


@jit
def point_segment_distance(p_n, p_e, n0, e0, n1, e1):
    """Euclidean distance from a point to a segment."""
    seg_n = n1 - n0
    seg_e = e1 - e0
    len2 = seg_n * seg_n + seg_e * seg_e
    if len2 <= 0.0:
        u = 0.0
    else:
        u = ((p_n - n0) * seg_n + (p_e - e0) * seg_e) / len2
        u = min(max(u, 0.0), 1.0)
    d_n = p_n - (n0 + u * seg_n)
    d_e = p_e - (e0 + u * seg_e)
    return math.sqrt(d_n * d_n + d_e * d_e)


def point_segment_distances(points_m: NDArray[np.float64],
                            segments: NDArray[np.float64]) -> NDArray[np.float64]:
    """Distances ``(P, S)`` from points ``(P, 2)`` to segments ``(S, 4)`` (vectorised numpy)."""
    p = np.asarray(points_m, dtype=np.float64).reshape(-1, 1, 2)
    s = np.asarray(segments, dtype=np.float64).reshape(1, -1, 4)
    a = s[..., 0:2]
    ab = s[..., 2:4] - a
    len2 = np.sum(ab * ab, axis=-1)
    u = np.clip(np.sum((p - a) * ab, axis=-1) / np.where(len2 > 0, len2, 1.0), 0.0, 1.0)
    closest = a + u[..., None] * ab
    return np.linalg.norm(p - closest, axis=-1)
