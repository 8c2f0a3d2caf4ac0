"""Collision-free paths for the safety hull: shortest paths on a visibility graph of the free space.

The *free space* is where the vessel's origin may go with its safety hull clear of land whatever its
heading: the water less the obstacles (``Harbour.free_water``), eroded by the planner's ``radius``, the
safety hull's reach from the origin (:func:`hull_reach`, 42.6 m for the bundled vessel) plus a margin
(``ControllerGains.path_margin``). The erosion is shapely's negative buffer with mitred corners (never
closer to land than the radius; a corner sharper than the mitre limit is bevelled farther out).

The visibility graph (Lozano-Perez and Wesley 1979; LaValle 2006, section 6.2.4) has the free space's
outline vertices as nodes and an edge, weighted by its length [m], between every two that see each other
(the segment lies in the free space). It is built once per planner, i.e. once per harbour; a query adds
its two end points and runs Dijkstra's shortest path (networkx). In a convex free space (a convex harbour
without obstacles) every shortest path is the straight segment and the graph is never searched.
"""

from __future__ import annotations

import networkx as nx
import numpy as np
import shapely

from asvdock.model.harbour import Harbour
from asvdock.model.vessel import VesselParams

MITRE_LIMIT = 2.0
"""A mitred corner reaches at most this many radii from the land's vertex (shapely's ``mitre_limit``)."""
TOLERANCE = 1e-3
"""[m] A segment within this distance of the free space counts as inside it (rounding of the boundary)."""


def hull_reach(vessel: VesselParams) -> float:
    """The farthest safety-hull vertex from the vessel's origin [m] (the disc that holds the hull at any heading)."""
    return float(np.max(np.linalg.norm(vessel.safety_hull, axis=1)))


class PathPlanner:
    """Shortest collision-free paths in one harbour for a vessel origin kept ``radius`` [m] from land."""

    def __init__(self, harbour: Harbour, radius: float) -> None:
        self.radius = radius
        self.free = harbour.free_water().buffer(-radius, join_style="mitre", mitre_limit=MITRE_LIMIT)
        """The free space (a shapely (Multi)Polygon; empty where the harbour is too tight for the hull)."""
        self._inside = self.free.buffer(TOLERANCE)
        shapely.prepare(self._inside)
        self.corners = _outline_vertices(self.free)
        """(K, 2): the free space's outline vertices [m], the graph's nodes ``0 .. K-1``."""
        self.graph = self._visibility_graph()

    def _visibility_graph(self) -> nx.Graph:
        graph = nx.Graph()
        graph.add_nodes_from(range(len(self.corners)))
        i, j = np.triu_indices(len(self.corners), k=1)
        visible = self.sees(self.corners[i], self.corners[j])
        lengths = np.linalg.norm(self.corners[i] - self.corners[j], axis=1)
        edges = zip(i[visible].tolist(), j[visible].tolist(), lengths[visible].tolist(), strict=True)
        graph.add_weighted_edges_from(edges)
        return graph

    def sees(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``(N,)`` True where the segment from ``a`` to ``b`` (each ``(N, 2)`` [m]) lies in the free space."""
        return shapely.covers(self._inside, shapely.linestrings(np.stack([a, b], axis=1)))

    def entry(self, points: np.ndarray) -> np.ndarray:
        """``(N, 2)``: each point [m] itself if it is in the free space, else the free space's nearest point."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        inside = shapely.covers(self._inside, shapely.points(points))
        entries = points.copy()
        for k in np.flatnonzero(~inside):
            entries[k] = shapely.get_coordinates(shapely.shortest_line(self.free, shapely.Point(points[k])))[0]
        return entries

    def path(self, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """The shortest free path ``(K, 2)`` [m] from ``start``'s entry to ``goal``'s entry (:meth:`entry`),
        both included: two points where they see each other. ``ValueError`` where no free path joins them
        (the free space is empty, or they lie in parts of it that a narrow passage separates)."""
        a, b = self.entry(np.array([start, goal]))
        if self.sees(a[None], b[None])[0]:
            return np.array([a, b])
        graph = self.graph.copy()
        for node, point in (("start", a), ("goal", b)):
            seen = np.flatnonzero(self.sees(np.broadcast_to(point, self.corners.shape), self.corners))
            lengths = np.linalg.norm(self.corners[seen] - point, axis=1)
            graph.add_weighted_edges_from((node, int(k), float(d)) for k, d in zip(seen, lengths, strict=True))
        try:
            nodes = nx.shortest_path(graph, "start", "goal", weight="weight")
        except (nx.NetworkXNoPath, nx.NodeNotFound) as error:
            raise ValueError(
                f"no free path for the safety hull ({self.radius:.1f} m from land) from ({start[0]:.1f}, "
                f"{start[1]:.1f}) to ({goal[0]:.1f}, {goal[1]:.1f})"
            ) from error
        return np.array([a, *(self.corners[k] for k in nodes[1:-1]), b])

    def waypoints(self, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """The turning points ``(k, 2)`` [m] of the shortest free path from ``start`` to ``goal``: its vertices
        less the two ends (none, ``(0, 2)``, where the straight leg is free or no free path joins them)."""
        try:
            return self.path(start, goal)[1:-1]
        except ValueError:
            return np.zeros((0, 2))


def _outline_vertices(region: shapely.Geometry) -> np.ndarray:
    """``(K, 2)``: the vertices [m] of every ring of a (Multi)Polygon, each once."""
    rings = [ring for polygon in getattr(region, "geoms", [region]) for ring in _rings(polygon)]
    if not rings:
        return np.zeros((0, 2))
    return np.vstack([np.asarray(ring.coords)[:-1] for ring in rings])


def _rings(polygon: shapely.Polygon) -> list[shapely.LinearRing]:
    return [] if polygon.is_empty else [polygon.exterior, *polygon.interiors]
