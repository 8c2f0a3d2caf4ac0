"""A convex safety hull against a general harbour's edges: compiled kernels (docs/harbours.md).

A general harbour is a simple water polygon, possibly non-convex, with polygonal obstacles inside it
(piers, moored ships, buoys), and a speed zone that is a simple polygon too. Its edges are held as
segments ``(E, 4)`` = ``[x0, y0, x1, y1]`` [m], ring after ring, each ring's vertices in order, so that
every vertex of a ring starts exactly one segment. The land is everything outside the water and inside
an obstacle; the free water is bounded by all of these segments together, and a point lies in it
exactly when a ray from it crosses an odd number of them (even-odd rule: the obstacles are holes).

The hull is convex, given in the world frame by its vertices ``V_k`` and its side lines
``n_k . p <= b_k`` (unit outward normals). Against the edges of one harbour (rows ``lo:hi``):

* **contact** ``l``: some edge passes through the open hull (Liang-Barsky clipping of the segment to
  ``n_k . p < b_k`` leaves an interval of positive length), or the vessel origin, which lies inside the
  hull, is not in the free water. Without an edge through the hull its interior lies in one face of the
  harbour, which the origin names; a hull that only touches an edge is not in contact.
* **distance** ``d_obs``: the least Euclidean distance between the hull and the edges, both ways:
  ``min(|V_k - Q(V_k, e)|, |A_e - Q(A_e, side k)|)`` over hull vertices, edges ``e`` with start ``A_e``
  and hull sides, ``Q(p, s)`` the point of segment ``s`` closest to ``p``. Two disjoint segments are
  closest at an endpoint of one of them, so this is the exact distance when there is no contact; the
  obstacle point ``p_obs`` is the closest point on the edge (``Q(V_k, e)``, or the edge vertex ``A_e``).
* **inside the zone** ``h``: every hull vertex inside the zone polygon and no zone edge through the
  open hull (a convex hull with its vertices in a non-convex zone can still reach out of a notch).

Units: metres. Everything here is plain geometry of points and segments; the harbour data is
:mod:`asvdock.model.harbour`, the measurement of N vessels :mod:`asvdock.model.scene`.
"""

from __future__ import annotations

import numpy as np
from numba import njit


def ring_segments(vertices: np.ndarray) -> np.ndarray:
    """The closed ring of ``vertices`` ``(K, 2)`` as segments ``(K, 4)``: vertex k to vertex k + 1 [m]."""
    vertices = np.asarray(vertices, dtype=float)
    return np.hstack([vertices, np.roll(vertices, -1, axis=0)])


@njit(cache=True)
def point_segment(px, py, ax, ay, bx, by) -> tuple[float, float, float]:
    """Squared distance [m^2] from ``p`` to segment ``AB`` and the closest point ``Q`` of ``AB``.

    ``Q = A + t (B - A)`` with ``t = clip((p - A) . (B - A) / |B - A|^2, 0, 1)``.
    """
    ex, ey = bx - ax, by - ay
    length2 = ex * ex + ey * ey
    t = ((px - ax) * ex + (py - ay) * ey) / length2 if length2 > 0.0 else 0.0
    t = min(max(t, 0.0), 1.0)
    qx, qy = ax + t * ex, ay + t * ey
    return (px - qx) * (px - qx) + (py - qy) * (py - qy), qx, qy


@njit(cache=True)
def segment_enters(ax, ay, bx, by, line_x, line_y, line_b) -> bool:
    """True if segment ``AB`` meets the open convex polygon ``n_k . p < b_k`` in more than one point.

    Liang-Barsky: ``n_k . (A + t (B - A)) < b_k`` is ``t den_k < num_k``; the open parameter interval
    left of ``[0, 1]`` must have positive length. A segment along a side (``den = num = 0``) stays out.
    """
    low, high = 0.0, 1.0
    ex, ey = bx - ax, by - ay
    for k in range(line_x.shape[0]):
        num = line_b[k] - (line_x[k] * ax + line_y[k] * ay)
        den = line_x[k] * ex + line_y[k] * ey
        if den == 0.0:
            if num <= 0.0:
                return False
        elif den > 0.0:
            high = min(high, num / den)
        else:
            low = max(low, num / den)
        if high <= low:
            return False
    return True


@njit(cache=True)
def crosses_ray(px, py, ax, ay, bx, by) -> bool:
    """True if segment ``AB`` crosses the ray from ``p`` towards +x (one step of the even-odd rule)."""
    if (ay > py) == (by > py):
        return False
    return px < ax + (py - ay) * (bx - ax) / (by - ay)


@njit(cache=True)
def inside_rings(segments, lo, hi, px, py) -> bool:
    """True if ``p`` is inside the rings of ``segments[lo:hi]`` by the even-odd rule (the free water)."""
    crossings = 0
    for e in range(lo, hi):
        if crosses_ray(px, py, segments[e, 0], segments[e, 1], segments[e, 2], segments[e, 3]):
            crossings += 1
    return crossings % 2 == 1


@njit(cache=True)
def world_hull(x, y, c, s, hull, vx, vy, lx, ly, lb) -> None:
    """Fill the world hull of a vessel at ``(x, y)`` with ``cos psi, sin psi = c, s``: vertices ``vx, vy``
    and side lines ``lx, ly`` (unit outward normals), ``lb`` (``n . p <= b`` inside).

    ``hull = (hull_x, hull_y, normals (K, 2), offsets (K,), radius)`` in the body frame (``radius`` [m]:
    the largest vertex distance from the origin); a world point is ``p + R(psi) h`` and a world line
    ``(R n) . q <= b + (R n) . p``.
    """
    hull_x, hull_y, normals, offsets, _ = hull
    for k in range(hull_x.shape[0]):
        vx[k] = x + c * hull_x[k] - s * hull_y[k]
        vy[k] = y + s * hull_x[k] + c * hull_y[k]
        lx[k] = c * normals[k, 0] - s * normals[k, 1]
        ly[k] = s * normals[k, 0] + c * normals[k, 1]
        lb[k] = offsets[k] + lx[k] * x + ly[k] * y


@njit(cache=True)
def _near(x, y, radius, ax, ay, bx, by) -> float:
    """A lower bound [m] of the distance between segment ``AB`` and a hull within ``radius`` of ``(x, y)``:
    the segment's distance from the vessel origin less the radius, less 1 um of slack for rounding
    (at most 0: the segment may reach the hull)."""
    d2, _, _ = point_segment(x, y, ax, ay, bx, by)
    return np.sqrt(d2) - radius - 1e-6


@njit(cache=True)
def land_contact(segments, lo, hi, x, y, radius, lx, ly, lb) -> bool:
    """``l`` of a hull with side lines ``lx, ly, lb``, origin ``(x, y)`` and vertices within ``radius`` [m]
    of it, against ``segments[lo:hi]`` (only a segment within the radius can pass through the hull)."""
    crossings = 0
    for e in range(lo, hi):
        ax, ay, bx, by = segments[e, 0], segments[e, 1], segments[e, 2], segments[e, 3]
        if crosses_ray(x, y, ax, ay, bx, by):
            crossings += 1
        if _near(x, y, radius, ax, ay, bx, by) <= 0.0 and segment_enters(ax, ay, bx, by, lx, ly, lb):
            return True
    return crossings % 2 == 0


@njit(cache=True)
def closest_land(segments, lo, hi, x, y, radius, vx, vy) -> tuple[float, float, float, float, float]:
    """Least squared distance [m^2] between the hull ``vx, vy`` (origin ``(x, y)``, vertices within
    ``radius``) and ``segments[lo:hi]`` (both ways, see the module doc), the obstacle point on the edge
    and the hull point it is closest to: ``(d^2, obstacle x, obstacle y, hull x, hull y)``. Ties go to
    the first pair found; a segment whose lower bound (:func:`_near`) is no closer than the best so far
    is skipped, which changes no result."""
    best, ox, oy, hx, hy = np.inf, 0.0, 0.0, 0.0, 0.0
    count = vx.shape[0]
    for e in range(lo, hi):
        ax, ay, bx, by = segments[e, 0], segments[e, 1], segments[e, 2], segments[e, 3]
        bound = _near(x, y, radius, ax, ay, bx, by)
        if bound > 0.0 and bound * bound > best:
            continue
        for k in range(count):
            d2, qx, qy = point_segment(vx[k], vy[k], ax, ay, bx, by)
            if d2 < best:
                best, ox, oy, hx, hy = d2, qx, qy, vx[k], vy[k]
        for k in range(count):
            after = k + 1 if k + 1 < count else 0
            d2, qx, qy = point_segment(ax, ay, vx[k], vy[k], vx[after], vy[after])
            if d2 < best:
                best, ox, oy, hx, hy = d2, ax, ay, qx, qy
    return best, ox, oy, hx, hy


@njit(cache=True)
def penetration(segments, lo, hi, vx, vy) -> float:
    """Depth [m] of the deepest hull vertex on land: its distance to the nearest edge (0 if none is)."""
    depth = 0.0
    for k in range(vx.shape[0]):
        if not inside_rings(segments, lo, hi, vx[k], vy[k]):
            least = np.inf
            for e in range(lo, hi):
                d2, _, _ = point_segment(vx[k], vy[k], segments[e, 0], segments[e, 1], segments[e, 2], segments[e, 3])
                least = min(least, d2)
            depth = max(depth, np.sqrt(least))
    return depth


@njit(cache=True)
def zone_of(segments, lo, hi, x, y, radius, vx, vy, lx, ly, lb) -> tuple[bool, float]:
    """``(h, gap)`` of a hull (origin ``(x, y)``, vertices ``vx, vy`` within ``radius``, side lines) against
    the zone polygon ``segments[lo:hi]``: h as in the module doc, and the zone gap [m], the largest
    distance of a hull vertex outside the zone from the zone."""
    inside, gap = True, 0.0
    for k in range(vx.shape[0]):
        if not inside_rings(segments, lo, hi, vx[k], vy[k]):
            inside = False
            least = np.inf
            for e in range(lo, hi):
                d2, _, _ = point_segment(vx[k], vy[k], segments[e, 0], segments[e, 1], segments[e, 2], segments[e, 3])
                least = min(least, d2)
            gap = max(gap, np.sqrt(least))
    if inside:
        for e in range(lo, hi):
            ax, ay, bx, by = segments[e, 0], segments[e, 1], segments[e, 2], segments[e, 3]
            if _near(x, y, radius, ax, ay, bx, by) <= 0.0 and segment_enters(ax, ay, bx, by, lx, ly, lb):
                return False, 0.0
    return inside, gap


# ----------------------------------------------------------------------------- numpy entry points
def hull_tuple(hull: np.ndarray) -> tuple:
    """A convex CCW body-frame polygon ``(K, 2)`` as the kernels take it (:func:`world_hull`): vertex
    coordinates, unit outward side normals, offsets (``n . p <= b``) and the largest vertex radius [m]."""
    hull = np.asarray(hull, dtype=float)
    edges = np.roll(hull, -1, axis=0) - hull
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    radius = float(np.max(np.hypot(hull[:, 0], hull[:, 1])))
    return hull[:, 0].copy(), hull[:, 1].copy(), normals, np.sum(normals * hull, axis=1), radius


def hull_against_land(hull: np.ndarray, eta: np.ndarray, segments: np.ndarray) -> dict[str, np.ndarray]:
    """Contact, distance [m], obstacle point and closest hull point of the convex CCW body-frame hull
    ``(K, 2)`` at poses ``eta`` ``(N, 3)`` against land ``segments`` ``(E, 4)`` (module doc); for tests
    and tools (the simulator's measurement kernel computes the same per vessel)."""
    eta = np.atleast_2d(np.asarray(eta, dtype=float))
    out = np.empty((len(eta), 6))
    _hull_against_land(eta, hull_tuple(hull), segments, out)
    return {
        "contact": out[:, 0] > 0.5,
        "distance": np.where(out[:, 0] > 0.5, 0.0, np.sqrt(out[:, 1])),
        "obstacle": out[:, 2:4],
        "hull_point": out[:, 4:6],
    }


def hull_in_zone(hull: np.ndarray, eta: np.ndarray, segments: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``h`` ``(N,)`` and the zone gap [m] ``(N,)`` of the hull at poses ``eta`` against the zone polygon
    ``segments`` (module doc)."""
    eta = np.atleast_2d(np.asarray(eta, dtype=float))
    out = np.empty((len(eta), 2))
    _hull_in_zone(eta, hull_tuple(hull), segments, out)
    return out[:, 0] > 0.5, out[:, 1]


@njit(cache=True)
def _hull_against_land(eta, hull, segments, out) -> None:
    count = hull[0].shape[0]
    vx, vy, lx, ly, lb = np.empty(count), np.empty(count), np.empty(count), np.empty(count), np.empty(count)
    for i in range(eta.shape[0]):
        x, y = eta[i, 0], eta[i, 1]
        world_hull(x, y, np.cos(eta[i, 2]), np.sin(eta[i, 2]), hull, vx, vy, lx, ly, lb)
        contact = land_contact(segments, 0, segments.shape[0], x, y, hull[4], lx, ly, lb)
        out[i, 0] = 1.0 if contact else 0.0
        found = closest_land(segments, 0, segments.shape[0], x, y, hull[4], vx, vy)
        out[i, 1], out[i, 2], out[i, 3], out[i, 4], out[i, 5] = found


@njit(cache=True)
def _hull_in_zone(eta, hull, segments, out) -> None:
    count = hull[0].shape[0]
    vx, vy, lx, ly, lb = np.empty(count), np.empty(count), np.empty(count), np.empty(count), np.empty(count)
    for i in range(eta.shape[0]):
        x, y = eta[i, 0], eta[i, 1]
        world_hull(x, y, np.cos(eta[i, 2]), np.sin(eta[i, 2]), hull, vx, vy, lx, ly, lb)
        inside, gap = zone_of(segments, 0, segments.shape[0], x, y, hull[4], vx, vy, lx, ly, lb)
        out[i, 0], out[i, 1] = (1.0 if inside else 0.0), gap
