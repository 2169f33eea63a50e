"""Triangulation of simple floor polygons (convex or not) by ear clipping.

Room floors are small simple polygons (rectangles, L-shapes, ProcTHOR outlines of a few dozen
corners), so the O(n^2) ear-clipping algorithm is plenty and needs no extra dependency.
"""

from __future__ import annotations

import numpy as np

_EPS = 1e-9


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def signed_area(polygon: np.ndarray) -> float:
    """Shoelace area of an N x 2 polygon: positive when its corners run counter-clockwise."""
    p = np.asarray(polygon, dtype=np.float64)
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def clean_polygon(polygon: np.ndarray) -> np.ndarray:
    """Counter-clockwise copy with the repeated closing corner, duplicates and collinear corners
    removed (they would otherwise produce zero-area triangles)."""
    p = np.asarray(polygon, dtype=np.float64).reshape(-1, 2)
    if len(p) > 1 and np.allclose(p[0], p[-1]):
        p = p[:-1]
    if signed_area(p) < 0:
        p = p[::-1]
    changed = True
    while changed and len(p) >= 3:
        changed = False
        for i in range(len(p)):
            prev, cur, nxt = p[i - 1], p[i], p[(i + 1) % len(p)]
            if np.allclose(prev, cur) or abs(_cross(prev, cur, nxt)) <= _EPS:
                p = np.delete(p, i, axis=0)
                changed = True
                break
    return p


def _inside_triangle(pt, a, b, c) -> bool:
    """True when ``pt`` lies inside or on the counter-clockwise triangle (a, b, c)."""
    return _cross(a, b, pt) >= -_EPS and _cross(b, c, pt) >= -_EPS and _cross(c, a, pt) >= -_EPS


def triangulate_polygon(polygon: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split a simple polygon into triangles.

    Returns ``(vertices, triangles)``: the cleaned counter-clockwise corners (K x 2) and
    (K - 2) x 3 vertex indices, each triangle counter-clockwise (so its normal points up when
    laid on the floor). Raises ValueError for fewer than three distinct corners or a polygon
    that is not simple (no ear can be found).
    """
    verts = clean_polygon(polygon)
    if len(verts) < 3:
        raise ValueError(f"a floor polygon needs at least 3 distinct corners, got {len(verts)}")
    remaining = list(range(len(verts)))
    triangles: list[tuple[int, int, int]] = []
    while len(remaining) > 3:
        n = len(remaining)
        for k in range(n):
            i, j, m = remaining[k - 1], remaining[k], remaining[(k + 1) % n]
            a, b, c = verts[i], verts[j], verts[m]
            if _cross(a, b, c) <= _EPS:
                continue  # reflex (or flat) corner: not an ear
            others = (q for q in remaining if q not in (i, j, m))
            if any(_inside_triangle(verts[q], a, b, c) for q in others):
                continue
            triangles.append((i, j, m))
            del remaining[k]
            break
        else:
            raise ValueError("floor polygon is not simple: ear clipping found no ear")
    triangles.append((remaining[0], remaining[1], remaining[2]))
    return verts, np.asarray(triangles, dtype=np.int64)
