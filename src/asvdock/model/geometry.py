"""Batched planar geometry of convex polygons (docs/model.md sections 3-4).

A convex polygon is held two ways: as vertices ``(K, 2)`` in counter-clockwise
order of the (x, y) plane, and as half-spaces ``A p <= b`` with unit outward
normals (row ``i`` of ``A``) so that ``b - A p`` is the signed distance of ``p``
to edge line ``i`` (positive inside). All functions broadcast over leading
batch axes: ``points`` of shape ``(N, K, 2)`` are N vessels of K vertices.
"""

from __future__ import annotations

import numpy as np
from numba import njit

_EDGE_TOLERANCE = 1e-10  # [m] points this close to an edge line count as on it


def polygon_area(vertices: np.ndarray) -> np.ndarray:
    """Signed shoelace area [m^2] of polygons ``(..., K, 2)``; positive if counter-clockwise."""
    x, y = vertices[..., 0], vertices[..., 1]
    return 0.5 * np.sum(x * np.roll(y, -1, axis=-1) - np.roll(x, -1, axis=-1) * y, axis=-1)


def counter_clockwise(vertices: np.ndarray) -> np.ndarray:
    """The same polygon ``(K, 2)`` with its vertices in counter-clockwise order."""
    vertices = np.asarray(vertices, dtype=float)
    return vertices if polygon_area(vertices) > 0 else vertices[::-1].copy()


def is_strictly_convex(vertices: np.ndarray) -> bool:
    """True if the polygon ``(K, 2)`` turns left at every vertex and winds exactly once."""
    vertices = counter_clockwise(vertices)
    edges = np.roll(vertices, -1, axis=0) - vertices
    following = np.roll(edges, -1, axis=0)
    cross = edges[:, 0] * following[:, 1] - edges[:, 1] * following[:, 0]
    turning = np.sum(np.arctan2(cross, np.sum(edges * following, axis=1)))
    return bool(len(vertices) >= 3 and np.all(cross > 0) and np.isclose(turning, 2 * np.pi))


def halfspaces_from_vertices(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Half-spaces ``(A, b)`` with unit outward normals of a convex polygon ``(K, 2)``.

    Row ``i`` is the edge from vertex ``i`` to vertex ``i + 1``.
    """
    vertices = counter_clockwise(vertices)
    edges = np.roll(vertices, -1, axis=0) - vertices
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return normals, np.sum(normals * vertices, axis=1)


def normalise_halfspaces(A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Scale each row of ``A p <= b`` so that the normal has unit length."""
    norms = np.linalg.norm(A, axis=1)
    return A / norms[:, None], b / norms


def vertices_from_halfspaces(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Counter-clockwise vertices of the bounded set ``A p <= b`` (rows need not be ordered).

    Every pairwise intersection of edge lines that satisfies all rows is a
    vertex; duplicates (from redundant rows or three lines through a point) are
    merged. Raises ``ValueError`` if the set is empty, degenerate or unbounded.
    """
    A, b = normalise_halfspaces(np.asarray(A, float), np.asarray(b, float))
    if not is_bounded(A):
        raise ValueError("the half-spaces do not bound a finite region")
    i, j = np.triu_indices(len(A), k=1)
    determinant = A[i, 0] * A[j, 1] - A[i, 1] * A[j, 0]
    keep = np.abs(determinant) > 1e-12
    i, j, determinant = i[keep], j[keep], determinant[keep]
    x = (b[i] * A[j, 1] - b[j] * A[i, 1]) / determinant
    y = (A[i, 0] * b[j] - A[j, 0] * b[i]) / determinant
    points = np.stack([x, y], axis=1)
    scale = max(1.0, float(np.max(np.abs(b))))
    feasible = np.all(points @ A.T <= b + 1e-9 * scale, axis=1)
    points = points[feasible]
    unique: list[np.ndarray] = []
    for point in points:
        if all(np.linalg.norm(point - other) > 1e-7 * scale for other in unique):
            unique.append(point)
    if len(unique) < 3:
        raise ValueError("the half-spaces enclose no area (empty or degenerate set)")
    vertices = np.array(unique)
    centre = vertices.mean(axis=0)
    order = np.argsort(np.arctan2(vertices[:, 1] - centre[1], vertices[:, 0] - centre[0]))
    return vertices[order]


def is_bounded(A: np.ndarray) -> bool:
    """True if the outward normals ``A`` positively span the plane (gaps between them < pi)."""
    angles = np.sort(np.arctan2(A[:, 1], A[:, 0]))
    gaps = np.diff(np.concatenate([angles, angles[:1] + 2 * np.pi]))
    return bool(len(A) >= 3 and np.max(gaps) < np.pi - 1e-12)


def rotation_2d(psi: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 2, 2)`` from body to NED for headings ``psi`` [rad]."""
    c, s = np.cos(psi), np.sin(psi)
    return np.stack([np.stack([c, -s], axis=-1), np.stack([s, c], axis=-1)], axis=-2)


def ned_to_body(vector: np.ndarray, c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """``R(psi)^T`` applied to NED pose vectors ``(N, 3)`` [x, y, psi], with ``c, s = cos, sin(psi)``."""
    out = np.empty_like(vector)
    out[:, 0] = c * vector[:, 0] + s * vector[:, 1]
    out[:, 1] = -s * vector[:, 0] + c * vector[:, 1]
    out[:, 2] = vector[:, 2]
    return out


def body_to_world(local: np.ndarray, eta: np.ndarray) -> np.ndarray:
    """Body-frame points ``(K, 2)`` placed at poses ``eta`` ``(N, 3)``: world points ``(N, K, 2)``."""
    c, s = np.cos(eta[:, 2])[:, None], np.sin(eta[:, 2])[:, None]
    x = eta[:, 0:1] + c * local[:, 0] - s * local[:, 1]
    y = eta[:, 1:2] + s * local[:, 0] + c * local[:, 1]
    return np.stack([x, y], axis=-1)


def signed_distances(points: np.ndarray, A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Signed distances ``b - A p`` [m] of points ``(..., 2)`` to each edge line: ``(..., m)``.

    Positive inside. ``A`` must have unit rows (see :func:`normalise_halfspaces`).
    """
    return b - (points[..., 0, None] * A[:, 0] + points[..., 1, None] * A[:, 1])


def all_inside(points: np.ndarray, A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """True where every point of ``(..., K, 2)`` satisfies ``A p <= b`` (boundary counts as inside)."""
    return np.all(signed_distances(points, A, b) >= 0.0, axis=(-2, -1))


def closest_obstacle(
    vertices: np.ndarray, A: np.ndarray, b: np.ndarray, distances: np.ndarray | None = None
) -> np.ndarray:
    """The closest point of the area boundary to any hull vertex, thesis eqs. 3.14-3.15.

    ``vertices`` ``(N, K, 2)`` are the world hull vertices, ``A p <= b`` the
    docking area. Over all K x m vertex/edge pairs the one with the smallest
    point-to-line distance is chosen (a vertex outside the area counts as
    distance 0, eq. 3.14b; ties go to the first pair), and the obstacle point is
    the orthogonal projection of that vertex on that edge's line. ``distances``
    may pass precomputed :func:`signed_distances`. Returns ``(N, 2)``.
    """
    if distances is None:
        distances = signed_distances(vertices, A, b)
    signed_all = distances
    distances = np.maximum(distances, 0.0)
    n, k, m = distances.shape
    flat = np.argmin(distances.transpose(0, 2, 1).reshape(n, m * k), axis=1)
    edge, vertex = np.divmod(flat, k)
    rows = np.arange(n)
    return vertices[rows, vertex] + signed_all[rows, vertex, edge][:, None] * A[edge]


def ray_to_boundary(A: np.ndarray, b: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Distance [m] from the origin to the boundary of ``A p <= b`` along unit ``direction`` ``(N, 2)``.

    The polygon must contain the origin (``b > 0``), as a hull does in its body frame.
    This is the intersection search of thesis eq. 3.17 in closed form.
    """
    along = direction @ A.T
    with np.errstate(divide="ignore", over="ignore"):
        hits = np.where(along > 1e-15, b / along, np.inf)
    return np.min(hits, axis=1)


def convex_intersection_area(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Area [m^2] of the intersection of convex polygons ``(N, K, 2)`` and ``(N, M, 2)``.

    Both must be counter-clockwise. The boundary of the intersection is the part
    of each polygon's edges that lies inside the other polygon (one segment per
    edge, found by Cyrus-Beck clipping), and Green's theorem sums ``x dy - y dx``
    over these segments: exact, like Sutherland-Hodgman followed by the shoelace
    formula, but with fixed array shapes so that N pairs run as one numpy pass.
    Edges lying on the same line as an edge of the other polygon with the same
    outward normal are counted once (from ``first``).
    """
    origin = first.mean(axis=-2, keepdims=True)
    first, second = first - origin, second - origin
    twice_area = _clipped_boundary_sum(first, second, shared_edges_count=True)
    twice_area += _clipped_boundary_sum(second, first, shared_edges_count=False)
    return np.maximum(0.5 * twice_area, 0.0)


def _clipped_boundary_sum(polygon: np.ndarray, clipper: np.ndarray, shared_edges_count: bool) -> np.ndarray:
    """Sum of ``x0 y1 - x1 y0`` over the parts of ``polygon``'s edges inside ``clipper``."""
    start = polygon
    delta = np.roll(polygon, -1, axis=-2) - polygon  # (N, K, 2)
    clip_edges = np.roll(clipper, -1, axis=-2) - clipper  # (N, M, 2)
    normals = np.stack([clip_edges[..., 1], -clip_edges[..., 0]], axis=-1)
    normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
    offsets = np.sum(normals * clipper, axis=-1)  # (N, M)
    # Inside clip line j: n_j . (start + t delta) <= offset_j  <=>  t * den <= num.
    den = np.einsum("nkd,nmd->nkm", delta, normals)
    num = offsets[:, None, :] - np.einsum("nkd,nmd->nkm", start, normals)
    edge_normals = np.stack([delta[..., 1], -delta[..., 0]], axis=-1)
    same_side = np.einsum("nkd,nmd->nkm", edge_normals, normals) > 0
    tolerance = np.where(same_side & (not shared_edges_count), -_EDGE_TOLERANCE, _EDGE_TOLERANCE)
    parallel = np.abs(den) <= 1e-12 * np.linalg.norm(delta, axis=-1)[..., None]
    with np.errstate(divide="ignore", invalid="ignore"):
        limit = num / den
    upper = np.where(~parallel & (den > 0), limit, np.inf).min(axis=-1)
    lower = np.where(~parallel & (den < 0), limit, -np.inf).max(axis=-1)
    # Only an edge parallel to a clip line needs the tolerance: it decides whether a collinear
    # edge counts (once, from ``first``); a crossing edge is clipped exactly.
    outside_parallel = np.any(parallel & (num + tolerance < 0), axis=-1)
    t0, t1 = np.maximum(lower, 0.0), np.minimum(upper, 1.0)
    valid = (t1 > t0) & ~outside_parallel
    p0 = start + t0[..., None] * delta
    p1 = start + t1[..., None] * delta
    cross = p0[..., 0] * p1[..., 1] - p1[..., 0] * p0[..., 1]
    return np.sum(np.where(valid, cross, 0.0), axis=-1)


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Wrap angles [rad] to (-pi, pi] (``angle - 2 pi floor((angle + pi) / 2 pi)``, cheaper than remainder)."""
    angle = np.asarray(angle, dtype=float)
    turns = angle + np.pi
    turns *= 1.0 / (2 * np.pi)
    wrapped = angle - (2 * np.pi) * np.floor(turns)
    if wrapped.ndim == 0:
        return np.float64(np.pi) if wrapped <= -np.pi else np.float64(min(wrapped, np.pi))
    wrapped[wrapped <= -np.pi] = np.pi
    return np.minimum(wrapped, np.pi, out=wrapped)


@njit(cache=True)
def wrap_scalar(angle: float) -> float:
    """:func:`wrap_angle` of one angle [rad], for compiled kernels (the same operations, the same result)."""
    wrapped = angle - (2 * np.pi) * np.floor((angle + np.pi) * (1.0 / (2 * np.pi)))
    if wrapped <= -np.pi:
        return np.pi
    return min(wrapped, np.pi)
