"""Distances from floor-plane points to polygons.

One function, shared by the goal cells of the navigable grid and the success test of the
metrics, so that "within 1 m of the object's footprint" means exactly the same thing in both.
"""

from __future__ import annotations

import numpy as np


def distance_to_edges(points, polygon) -> np.ndarray:
    """Euclidean distance from each point (N x 2) to the nearest edge of a polygon (M x 2),
    inside or out: how far a point is from the polygon's boundary (a wall, for a room)."""
    return _edge_distance_and_inside(points, polygon)[0]


def distance_to_polygon(points, polygon) -> np.ndarray:
    """Euclidean distance from each point (N x 2) to a simple polygon (M x 2), 0 inside.

    The polygon is the closed ring through its vertices in order (either orientation). A
    single point (shape (2,)) gives a 0-d array.
    """
    dist, inside = _edge_distance_and_inside(points, polygon)
    return np.where(inside, 0.0, dist)


def _edge_distance_and_inside(points, polygon) -> tuple[np.ndarray, np.ndarray]:
    pts = np.asarray(points, dtype=np.float64)
    poly = np.asarray(polygon, dtype=np.float64)
    if poly.ndim != 2 or poly.shape[1] != 2 or len(poly) == 0:
        raise ValueError(f"polygon must be M x 2 with M >= 1, got shape {poly.shape}")
    flat = pts.reshape(-1, 2)
    a = poly[None, :, :]
    b = np.roll(poly, -1, axis=0)[None, :, :]
    p = flat[:, None, :]
    ab = b - a
    length2 = np.einsum("...i,...i->...", ab, ab)
    t = np.einsum("...i,...i->...", p - a, ab) / np.where(length2 > 0, length2, 1.0)
    closest = a + np.clip(t, 0.0, 1.0)[..., None] * ab
    dist = np.linalg.norm(p - closest, axis=-1).min(axis=1)
    # Even-odd rule: count the edges a ray towards +x crosses.
    ay, by = a[..., 1], b[..., 1]
    straddles = (ay > p[..., 1]) != (by > p[..., 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = a[..., 0] + (p[..., 1] - ay) * ab[..., 0] / (by - ay)
    inside = (straddles & (p[..., 0] < x_cross)).sum(axis=1) % 2 == 1
    shape = pts.shape[:-1]
    return dist.reshape(shape), inside.reshape(shape)
