"""BEM boundaries of particle shapes: the dilated polygon and its elements (paper
sections 2.3.1-2.3.2).

:func:`boundary_of` turns a shape template (:class:`pybsem.shapes.Shape`, as read from a
shape file or a dump) into one of the two BEM shape classes:

- :class:`Spheropolygon`: a convex core polygon (vertices counter-clockwise, local
  frame, metres) dilated by a sphero-radius ``a``. Its BEM boundary is the *dilated
  polygon*: every core edge is offset outward by ``a``; the new vertices ``V*`` are the
  intersections of adjacent offset lines. Dilated edge ``e`` corresponds to core edge
  ``e`` (from vertex ``e`` to vertex ``(e + 1) mod n``).
- :class:`Disk`: a disk of radius ``R`` centred at the origin. Its BEM boundary is an
  inscribed polygon (not dilated) whose nodes lie on the circle.

Both produce a :class:`Boundary`: a closed polygon split into straight elements, numbered
edge by edge (paper eq. 29: global index = relative index on the edge + number of elements
on the edges before it), counter-clockwise. Element ``k`` goes from ``nodes[k]`` to
``nodes[(k + 1) % N]``.

Conventions (``docs/contact-model.md`` section 1): the local frame has the spheropolygon's
centroid at the origin. The classes do not shift the vertices: points and forces given to
the solver must be in the same frame as the vertices.
"""

from __future__ import annotations

import math

import numpy as np

from ..shapes import Shape, signed_area, spheropolygon_properties

__all__ = ["Boundary", "Spheropolygon", "Disk", "boundary_of"]


def _as_points(points, name="points"):
    p = np.ascontiguousarray(np.asarray(points, dtype=float))
    if p.size == 0:
        return np.zeros((0, 2))
    if p.ndim == 1 and p.shape[0] == 2:
        p = p.reshape(1, 2)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"{name} must have shape (m, 2), got {np.shape(points)}")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{name} contains non-finite values")
    return p


class Boundary:
    """A closed polygonal BEM boundary split into straight elements.

    Attributes
    ----------
    nodes : (N, 2) ndarray
        Element end points, m. Element ``k`` goes from ``nodes[k]`` to ``nodes[(k+1) % N]``.
    starts, ends, midpoints : (N, 2) ndarray
        Element start points, end points and midpoints, m.
    tangents, normals : (N, 2) ndarray
        Unit tangent (counter-clockwise) and unit *outward* normal of each element.
    lengths : (N,) ndarray
        Element lengths, m.
    element_edge : (N,) ndarray of int
        The (dilated) edge of each element; -1 for a disk.
    element_rank : (N,) ndarray of int
        Relative index of the element on its edge (paper's ``I_r``).
    edge_offsets : (n_edges + 1,) ndarray of int
        ``edge_offsets[e]`` is the global index of the first element of edge ``e``
        (paper eq. 29); ``edge_offsets[-1] == N``. A disk has ``[0, N]``.
    edge_starts, edge_ends : (n_edges, 2) ndarray
        The dilated vertices bounding each dilated edge (polygons only).
    shape : Spheropolygon or Disk
        The shape this boundary was built for.
    """

    def __init__(self, nodes, element_edge, element_rank, edge_offsets, shape,
                 edge_starts=None, edge_ends=None):
        self.nodes = np.ascontiguousarray(nodes, dtype=float)
        n = self.nodes.shape[0]
        self.starts = self.nodes
        self.ends = np.ascontiguousarray(np.roll(self.nodes, -1, axis=0))
        d = self.ends - self.starts
        self.lengths = np.hypot(d[:, 0], d[:, 1])
        if np.any(self.lengths <= 0):
            raise ValueError("zero-length boundary element")
        self.tangents = d / self.lengths[:, None]
        self.normals = np.ascontiguousarray(
            np.column_stack([self.tangents[:, 1], -self.tangents[:, 0]]))
        self.midpoints = 0.5 * (self.starts + self.ends)
        self.element_edge = np.asarray(element_edge, dtype=np.int64)
        self.element_rank = np.asarray(element_rank, dtype=np.int64)
        self.edge_offsets = np.asarray(edge_offsets, dtype=np.int64)
        self.edge_starts = edge_starts
        self.edge_ends = edge_ends
        self.shape = shape
        self.n_elements = n
        #: the circle of each element (:func:`pybsem.bem.arcs.element_arcs`, computed there)
        self.arcs = None
        # a length scale for tolerances and conditioning
        self.size = float(np.max(np.hypot(self.nodes[:, 0], self.nodes[:, 1])))

    @property
    def n_edges(self):
        return len(self.edge_offsets) - 1

    def signed_distance(self, points):
        """Signed distance of points to the (convex) boundary polygon, m.

        Negative inside, positive outside. The boundary is convex for every shape this
        module builds, so the distance is ``max_k (p - A_k) . n_k`` outside the corner
        regions; inside it is exact (minus the distance to the closest element line).
        """
        p = _as_points(points)
        h = p @ self.normals.T - (self.starts * self.normals).sum(1)[None, :]
        return h.max(axis=1)

    def contains(self, points, margin=0.0):
        """Bool mask: strictly inside the boundary polygon, at least ``margin`` (m) from it."""
        return self.signed_distance(points) < -margin


class RoundedBoundary(Boundary):
    """The BEM boundary of a true spheropolygon (offset edges and vertex arcs, built by
    :func:`pybsem.bem.loads.rounded_boundary`): a :class:`Boundary` whose membership is
    the true particle's.

    The arcs' inner nodes lie on the radius of equal area, so the chord polygon pokes
    out of the true surface around them by up to ``a dphi^2/12`` and dips under it at
    the chords' middles; which of the points on (or within that of) the true surface
    lie strictly inside the polygon would change with the element length. A set of
    points chosen with :meth:`contains` is therefore the same at every element length
    (points between an arc and its chords are evaluated on the BEM boundary by the
    solver).
    """

    def contains(self, points, margin=0.0):
        """Bool mask: strictly inside the true spheropolygon, at least ``margin`` (m)
        from its surface (``distance to the core polygon < a - margin``)."""
        p = _as_points(points)
        return self.shape.distance_to_core(p) < self.shape.sphero_radius - margin


class Spheropolygon:
    """A convex spheropolygon: core polygon dilated by a disk of radius ``sphero_radius``.

    Parameters
    ----------
    vertices : (n, 2) array_like
        Core vertices in the particle's local frame, counter-clockwise, m. ``n >= 3``.
        The frame convention is that the spheropolygon's centroid is the origin (see
        :attr:`centroid`); the vertices are used as given, not shifted.
    sphero_radius : float
        The sphero-radius ``a`` > 0, m.

    Raises
    ------
    ValueError
        Fewer than 3 vertices (one vertex: use :class:`Disk`; two vertices, rounded
        segments, are not supported by the BEM), a non-positive sphero-radius, a clockwise
        or degenerate core, or a non-convex core.
    """

    kind = "polygon"

    def __init__(self, vertices, sphero_radius):
        v = np.asarray(vertices, dtype=float)
        if v.ndim != 2 or v.shape[1] != 2:
            raise ValueError(f"vertices must have shape (n, 2), got {v.shape}")
        if not np.all(np.isfinite(v)):
            raise ValueError("vertices contain non-finite values")
        a = float(sphero_radius)
        if not (a > 0 and math.isfinite(a)):
            raise ValueError(f"sphero_radius must be > 0, got {sphero_radius!r}")
        n = v.shape[0]
        if n == 1:
            raise ValueError("a one-vertex shape is a disk: use pybsem.Disk(radius) "
                             "(or pybsem.bem.boundary_of(shape))")
        if n == 2:
            raise ValueError(
                "two-vertex shapes (rounded segments) are not supported by the BEM: the "
                "offset lines of their two edges are parallel, so there is no dilated "
                "polygon, and an active contact at a vertex cannot be decomposed on two "
                "antiparallel normals")
        area = signed_area(v)
        scale = float(np.max(np.hypot(*(v - v.mean(0)).T)))
        if not area > 1e-12 * scale ** 2:
            raise ValueError("core polygon is clockwise or degenerate (signed area "
                             f"{area:.3e} m^2); vertices must be counter-clockwise")
        e = np.roll(v, -1, axis=0) - v
        cross = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
        L = np.hypot(e[:, 0], e[:, 1])
        if np.any(L <= 1e-12 * scale):
            raise ValueError("core polygon has a zero-length edge")
        bad = np.nonzero(cross <= 1e-12 * L * np.roll(L, -1))[0]
        if bad.size:
            raise ValueError(f"core polygon is not convex at vertex {(bad[0] + 1) % n}")
        self.vertices = np.ascontiguousarray(v)
        self.sphero_radius = a
        self.n_vertices = n
        self.edge_lengths = L
        self.edge_tangents = e / L[:, None]
        #: outward unit normals of the core edges (edge e: vertex e -> e+1)
        self.edge_normals = np.column_stack([self.edge_tangents[:, 1],
                                             -self.edge_tangents[:, 0]])
        self.core_area = area

    def __repr__(self):
        return (f"Spheropolygon(n_vertices={self.n_vertices}, "
                f"sphero_radius={self.sphero_radius:g})")

    # -- geometry -------------------------------------------------------------------------
    @property
    def area(self):
        """Spheropolygon area A0 + B0 a + pi a^2, m^2 (:func:`pybsem.shapes.spheropolygon_properties`)."""
        return spheropolygon_properties(self.vertices, self.sphero_radius)["area"]

    @property
    def centroid(self):
        """Centroid of the spheropolygon (core + edge rectangles + vertex sectors), m.

        Zero (to rounding) when the vertices follow the local-frame convention.
        """
        return spheropolygon_properties(self.vertices, self.sphero_radius)["centroid"]

    def dilated_vertices(self):
        """The dilated polygon's vertices ``V*``, (n, 2), m.

        ``V*_v`` is the intersection of the outward offsets (by ``a``) of edges ``v-1``
        and ``v``: ``V*_v = V_v + a (n_{v-1} + n_v) / (1 + n_{v-1} . n_v)``.
        """
        n1 = np.roll(self.edge_normals, 1, axis=0)
        n2 = self.edge_normals
        w = (n1 + n2) / (1.0 + (n1 * n2).sum(1))[:, None]
        return self.vertices + self.sphero_radius * w

    def boundary(self, element_length=None):
        """The BEM boundary: each dilated edge split into equal constant elements.

        Parameters
        ----------
        element_length : float, optional
            Target element length, m. Default: the paper's rule, the sphero-radius.
            Dilated edge ``e`` of length ``L*_e`` gets ``max(1, round(L*_e / length))``
            equal elements.

        Returns
        -------
        Boundary
        """
        h = self.sphero_radius if element_length is None else float(element_length)
        if not h > 0:
            raise ValueError("element_length must be > 0")
        vs = self.dilated_vertices()
        ve = np.roll(vs, -1, axis=0)
        Ls = np.hypot(*(ve - vs).T)
        counts = np.maximum(1, np.rint(Ls / h).astype(np.int64))
        offsets = np.concatenate([[0], np.cumsum(counts)])
        nodes, edge, rank = [], [], []
        for e in range(self.n_vertices):
            k = counts[e]
            t = np.arange(k) / k
            nodes.append(vs[e][None, :] + t[:, None] * (ve[e] - vs[e])[None, :])
            edge.append(np.full(k, e))
            rank.append(np.arange(k))
        return Boundary(np.concatenate(nodes), np.concatenate(edge), np.concatenate(rank),
                        offsets, self, edge_starts=vs, edge_ends=ve)

    # -- queries --------------------------------------------------------------------------
    def closest_edge(self, points):
        """Index of the core edge closest to each point (ties: the lower index).

        Uses the clamped projection of ``contact-model.md`` section 2.
        """
        return np.argmin(self.edge_distances(_as_points(points)), axis=1)

    def edge_distances(self, p):
        """(m, n) distances of points p (m, 2) to the core edges (the clamped projection
        of ``contact-model.md`` section 2)."""
        A = self.vertices
        d = self.edge_tangents * self.edge_lengths[:, None]
        rel = p[:, None, :] - A[None, :, :]
        t = np.clip((rel * d[None]).sum(-1) / (self.edge_lengths ** 2)[None], 0.0, 1.0)
        Y = A[None] + t[..., None] * d[None]
        return np.hypot(*(p[:, None, :] - Y).transpose(2, 0, 1))

    def in_core(self, points):
        """Bool mask: inside the core polygon (or on its boundary)."""
        p = _as_points(points)
        h = ((p[:, None, :] - self.vertices[None]) * self.edge_normals[None]).sum(-1)
        tol = 1e-12 * float(np.max(self.edge_lengths))
        return np.all(h <= tol, axis=1)

    def distance_to_core(self, points):
        """Distance of points to the core polygon, m (0 inside it): the spheropolygon is
        where it is at most the sphero-radius."""
        p = _as_points(points)
        return np.where(self.in_core(p), 0.0, self.edge_distances(p).min(axis=1))


class Disk:
    """A disk of radius ``R`` centred at the origin of its local frame.

    The BEM boundary is an inscribed polygon (not dilated, paper section 2.3.2) with
    ``n_elements`` nodes on the circle.

    Parameters
    ----------
    radius : float
        Disk radius R, m (the sphero-radius of a one-vertex shape).
    n_elements : int, optional
        Number of boundary elements (the paper: 300).
    rotation : float, optional
        Polar angle of the first node, rad (default 0). Without ``nodes_at`` the nodes are
        at ``rotation + 2 pi k / n_elements``.
    nodes_at : array_like of float, optional
        Polar angles (rad) that must be nodes, e.g. the ends of a loaded arc. The circle
        is cut at these angles and the elements are shared among the arcs in proportion
        to their length (largest remainder, at least one per arc), uniform within each
        arc. Overrides ``rotation``.
    """

    kind = "disk"

    def __init__(self, radius, n_elements=300, rotation=0.0, nodes_at=None):
        R = float(radius)
        if not (R > 0 and math.isfinite(R)):
            raise ValueError(f"radius must be > 0, got {radius!r}")
        n = int(n_elements)
        if n < 3 or n != n_elements:
            raise ValueError(f"n_elements must be an integer >= 3, got {n_elements!r}")
        self.radius = R
        self.sphero_radius = R
        self.n_vertices = 1
        self.vertices = np.zeros((1, 2))
        self.n_elements = n
        self.rotation = float(rotation)
        self.nodes_at = None if nodes_at is None else np.atleast_1d(
            np.asarray(nodes_at, dtype=float))
        self.node_angles = self._node_angles()

    def __repr__(self):
        return f"Disk(radius={self.radius:g}, n_elements={self.n_elements})"

    def _node_angles(self):
        n = self.n_elements
        two_pi = 2 * math.pi
        if self.nodes_at is None or self.nodes_at.size == 0:
            return self.rotation + two_pi * np.arange(n) / n
        a = np.unique(np.mod(self.nodes_at, two_pi))
        # merge angles closer than 1e-12 rad
        keep = np.concatenate([[True], np.diff(a) > 1e-12])
        a = a[keep]
        if a.size > 1 and a[-1] - a[0] > two_pi - 1e-12:
            a = a[:-1]
        k = a.size
        if k > n:
            raise ValueError(f"{k} prescribed node angles need n_elements >= {k}")
        arcs = np.diff(np.concatenate([a, [a[0] + two_pi]]))
        share = arcs / two_pi * n
        counts = np.maximum(1, np.floor(share).astype(np.int64))
        while counts.sum() < n:
            counts[np.argmax(share - counts)] += 1
        while counts.sum() > n:
            cand = np.where(counts > 1, counts - share, -np.inf)
            counts[np.argmax(cand)] -= 1
        out = [a[i] + arcs[i] * np.arange(counts[i]) / counts[i] for i in range(k)]
        return np.concatenate(out)

    @property
    def area(self):
        """Disk area pi R^2, m^2."""
        return math.pi * self.radius ** 2

    @property
    def centroid(self):
        return np.zeros(2)

    def with_elements(self, n_elements):
        """A copy with another number of elements (same rotation / prescribed nodes)."""
        return Disk(self.radius, n_elements, rotation=self.rotation, nodes_at=self.nodes_at)

    def boundary(self, element_length=None):
        """The inscribed polygon as a :class:`Boundary` (element_edge is -1).

        Parameters
        ----------
        element_length : float, optional
            If given, the number of elements becomes ``max(8, round(2 pi R / length))``
            instead of ``n_elements``.
        """
        if element_length is not None:
            h = float(element_length)
            if not h > 0:
                raise ValueError("element_length must be > 0")
            m = max(8, int(round(2 * math.pi * self.radius / h)))
            if m != self.n_elements:
                return self.with_elements(m).boundary()
        ang = self.node_angles
        nodes = self.radius * np.column_stack([np.cos(ang), np.sin(ang)])
        n = nodes.shape[0]
        return Boundary(nodes, np.full(n, -1), np.arange(n), np.array([0, n]), self)

    def closest_edge(self, points):
        raise ValueError("a disk has no edges")

    def in_core(self, points):
        """Bool mask: inside the circle of radius R (or on it)."""
        p = _as_points(points)
        return np.hypot(p[:, 0], p[:, 1]) <= self.radius


def boundary_of(shape, disk_elements=300):
    """The BEM shape of a shape template: a :class:`Disk` or a :class:`Spheropolygon`.

    Parameters
    ----------
    shape : pybsem.shapes.Shape
        The template (local frame; a shape file's or a dump's shapes are centred).
    disk_elements : int, optional
        Number of boundary elements of a disk (the paper: 300).

    Raises
    ------
    ValueError
        A disk whose vertex is not the origin of its local frame, or a shape the BEM does
        not support (two vertices: a rounded segment).
    """
    if not isinstance(shape, Shape):
        raise TypeError(f"shape must be a pybsem.shapes.Shape, got {type(shape).__name__}")
    a = shape.sphero_radius
    if shape.is_disk:
        if float(np.hypot(*shape.vertices[0])) > 1e-9 * a:
            raise ValueError(f"shape {shape.name!r}: a disk's vertex must be the origin of "
                             "its local frame")
        return Disk(a, n_elements=disk_elements)
    return Spheropolygon(shape.vertices, a)
